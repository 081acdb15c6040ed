"""Two svk circles colliding in shear with the repulsive contact force, taken at each
Bathe substep's configuration (implicit in the strong coupling's iterations) and shared
by the loop nodes near the touch.

tests/test_contact.py's two equal circles (D = 4 mm) on approaching streamlines in
bounded Couette flow, made svk (E, strongly coupled), to t = 60 s, for each dt: the
smallest gap over the mesh size h, the final lateral positions, the point symmetry
(|x0 + x1|, |y0 + y1| over D) and the largest change of the trajectory against the
next smaller dt. ``--stiffness`` scales contact.stiffness (a stiffness scan).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/svk_collision.py [--dts 0.5 0.25]
        [--youngs 2000] [--stiffness 1 10] [--split motion] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from mpi4py import MPI

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

from test_contact import D, H, couette  # noqa: E402

from fsi.geometry import polygon  # noqa: E402
from fsi.simulation.simulation import Simulation  # noqa: E402

from conftest import load_case  # noqa: E402


def collide(dt: float, youngs: float, stiffness: float | None, split: str,
            extra: list[str] | None = None) -> tuple[np.ndarray, str | None]:
    """Rows (t, x0, y0, x1, y1, gap) per step, and the stop message (None: ran to the end)."""
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        sets = [f"particles.{k}.{key}" for k in (0, 1)
                for key in ("model=\"svk\"", f"youngs_modulus={youngs}")]
        sets += ["coupling.scheme=strong", f"coupling.split={split}", *(extra or [])]
        case = load_case(tmp, couette(tmp, "repulsive", 0.004, 0.001, 60.0, dt=dt), sets)
        sim = Simulation(case, MPI.COMM_WORLD)
        if stiffness is not None and sim.contact is not None:
            sim.contact.law = type(sim.contact.law)(sim.contact.law.range,
                                                    sim.contact.law.min_gap,
                                                    stiffness * sim.contact.law.stiffness)
        rows: list[list[float]] = []

        def on(rec: object, s: Simulation) -> None:
            lps = [p.loop_points() for p in s.particles]
            rows.append([s.t, *np.ravel([p.center for p in s.particles]),
                         polygon.distance(lps[0], lps[1])])

        stopped = None
        try:
            sim.run(on)
        except Exception as e:  # a stop: the rows so far are the measurement
            stopped = str(e).splitlines()[0]
        finally:
            sim.close()
        return np.array(rows), stopped


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dts", type=float, nargs="+", default=[0.5, 0.25])
    ap.add_argument("--youngs", type=float, default=2000.0)
    ap.add_argument("--stiffness", type=float, nargs="+", default=[1.0])
    ap.add_argument("--split", default="motion", choices=["motion", "load", "auto"])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a further case override (repeatable), e.g. channel.periodic=true")
    args = ap.parse_args()
    for k in args.stiffness:
        got = {}
        for dt in args.dts:
            r, stopped = collide(dt, args.youngs, k, args.split, args.set)
            got[dt] = r
            t, x0, y0, x1, y1, gap = r.T
            print(f"stiffness x {k:g}, dt {dt:g} s: t_end {t[-1]:g} s"
                  f"{' STOPPED: ' + stopped if stopped else ''}; min gap / h "
                  f"{gap.min() / H:.3f}; final y {y0[-1]:.6f}, {y1[-1]:.6f} m; symmetry "
                  f"{np.abs(x0 + x1).max() / D:.2e}, {np.abs(y0 + y1).max() / D:.2e}",
                  flush=True)
        dts = sorted(got, reverse=True)
        for a, b in zip(dts, dts[1:], strict=False):
            ra, rb = got[a], got[b]
            n = min(len(ra), (len(rb) - 1) // round(a / b) + 1)
            common = rb[::round(a / b)][:n]
            diff = np.abs(ra[:n, 1:5] - common[:, 1:5]).max() / D
            print(f"stiffness x {k:g}: trajectory change dt {a:g} -> {b:g}: {diff:.3e} D")


if __name__ == "__main__":
    main()
