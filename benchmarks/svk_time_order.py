"""Time convergence of the strongly coupled stiff svk ellipse against the rigid model.

Bounded double Couette (tests/conftest.py's BOUNDED_COUETTE at density 1300), the
same interface vertices for both models (solid_size = size_near = 0.4 mm); prints the
angle at t = 50 s per dt, the successive differences and the observed orders, and the
mean coupling iterations. Run: ``OMP_NUM_THREADS=1 .venv/bin/python
benchmarks/svk_time_order.py [--dts 0.5 0.25 0.125 0.0625]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from mpi4py import MPI

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

from fsi.app.runner import run_case  # noqa: E402
from fsi.io.output import read_timeseries  # noqa: E402

from conftest import BOUNDED_COUETTE, load_case  # noqa: E402


def angle(model: str, dt: float, end: float) -> tuple[float, float]:
    """(angle at ``end``, mean coupling iterations; NaN for rigid)."""
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        case = load_case(tmp, BOUNDED_COUETTE, [
            "particles.0.density=1300.0", "coupling.scheme=strong", f"time.dt={dt}",
            f"particles.0.model={model}", "mesh.solid_size=0.0004", f"time.end={end}"])
        summary = run_case(case, tmp / "out", MPI.COMM_WORLD, progress=False)
        if summary.stopped is not None:
            raise SystemExit(f"{model} dt {dt}: {summary.stopped}")
        ts = read_timeseries(tmp / "out" / "timeseries.csv")
        its = float("nan")
        if model == "svk":
            log = np.loadtxt(tmp / "out" / "coupling.csv", delimiter=",", skiprows=1)
            its = float(log[:, 1].mean())
        return float(ts["angle"][-1]), its


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dts", type=float, nargs="+", default=[0.5, 0.25, 0.125, 0.0625])
    ap.add_argument("--end", type=float, default=50.0)
    args = ap.parse_args()
    for model in ("rigid", "svk"):
        got = [angle(model, dt, args.end) for dt in args.dts]
        th = np.array([g[0] for g in got])
        d = -np.diff(th)
        orders = np.log2(d[:-1] / d[1:]) if len(d) > 1 else np.array([])
        print(f"{model}: angles at {args.end:g} s", " ".join(f"{a:.6f}" for a in th))
        print(f"{model}: differences", " ".join(f"{x:.3e}" for x in d),
              "observed orders", " ".join(f"{o:.2f}" for o in orders))
        if model == "svk":
            print("svk: mean coupling iterations", " ".join(f"{g[1]:.2f}" for g in got))


if __name__ == "__main__":
    main()
