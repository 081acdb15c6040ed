"""Five short reference runs whose CSVs a refactor must leave byte-identical.

    .venv/bin/python tools/reference_runs.py OUT      # writes OUT/<name>/{timeseries,coupling}.csv
    diff -r OUT_before OUT_after                     # nothing: the results did not move

rigid (Poiseuille); svk with the explicit scheme, the load split and the motion split
(double Couette, double Couette, a soft E = 20 Pa ellipse in Poiseuille); and the bent,
damped neo-Hookean fibre (motion split, kept interface maps).
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

from mpi4py import MPI

try:
    from fsi import load, run_case
except ImportError:  # the earlier flat layout (fsi/runner.py, fsi/case.py)
    from fsi.case import load  # type: ignore[no-redef]
    from fsi.runner import run_case  # type: ignore[no-redef]

PAIR = """
[flow]
kind = "KIND"
viscosity = 17.0
wall_speed = 0.0015
max_speed = 0.003
[channel]
length = 0.04
height = 0.02
follow = true
[[particles]]
shape = "ellipse"
length = 0.009
aspect_ratio = 3.0
angle = 20.0
center = [0.0, 0.002]
density = DENSITY
model = "MODEL"
MATERIAL
[[particles]]
shape = "rectangle"
length = 0.004
aspect_ratio = 2.0
center = [0.004, -0.005]
density = 1.3e7
model = "rigid"
[coupling]
COUPLING
[time]
dt = 0.25
end = 2.0
[mesh]
size_near = 0.0004
size_far = 0.002
refine_distance = 0.01
solid_size = 0.0008
[output]
every = 0
figures = false
progress = false
"""

FIBRE = """
[flow]
kind = "poiseuille"
viscosity = 17.0
max_speed = 0.003
[channel]
length = 0.03
height = 0.02
follow = true
[[particles]]
shape = "rectangle"
length = 0.009
aspect_ratio = 18.0
center = [0.0, 0.004]
angle = 10.0
density = 1300.0
model = "svk"
law = "neo_hookean"
youngs_modulus = 370.0
poisson_ratio = 0.3
damping_ratio = 0.05
curvature = 5.0
[coupling]
scheme = "strong"
tolerance = 1e-6
split = "motion"
impedance_every = 4
[time]
dt = 0.2
end = 2.0
[mesh]
size_near = 0.00025
size_far = 0.002
refine_distance = 0.006
[output]
every = 0
figures = false
progress = false
"""


def pair(kind: str, model: str, coupling: str, density: str = "1.3e7",
         material: str = "") -> str:
    return (PAIR.replace("KIND", kind).replace("MODEL", model).replace("COUPLING", coupling)
            .replace("DENSITY", density).replace("MATERIAL", material))


CASES = {
    "rigid": pair("poiseuille", "rigid", 'scheme = "strong"'),
    "explicit": pair("double_couette", "svk", 'scheme = "explicit"'),
    "load": pair("double_couette", "svk", 'scheme = "strong"\nsplit = "load"'),
    "motion": pair("poiseuille", "svk", 'scheme = "strong"\nsplit = "motion"', "1300.0",
                   "youngs_modulus = 20.0\npoisson_ratio = 0.45"),
    "fibre": FIBRE,
}


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name, text in CASES.items():
        with tempfile.TemporaryDirectory() as tmp:
            f = Path(tmp) / "case.toml"
            f.write_text(text)
            res = Path(tmp) / "r"
            summary = run_case(load(f, []), res, MPI.COMM_WORLD, progress=False)
            if summary.stopped is not None:
                raise SystemExit(f"{name}: stopped: {summary.stopped}")
            (out / name).mkdir(exist_ok=True)
            for csv in ("timeseries.csv", "coupling.csv"):
                if (res / csv).exists():
                    shutil.copy(res / csv, out / name / csv)
        print(name, "done", flush=True)


if __name__ == "__main__":
    main(Path(sys.argv[1]))
