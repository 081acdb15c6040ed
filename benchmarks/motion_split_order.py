"""Time order of the strong coupling's motion split on a soft svk ellipse, against the
load split at the same steps.

The bounded double Couette ellipse of tests/conftest.py (BOUNDED_COUETTE) made soft:
E = 2 kPa, aspect ratio 2.5, coupling tolerance 1e-8. Prints, per split, the angle at
``--end`` per dt, the successive differences, the observed orders and the mean coupling
iterations; ``--outlet`` runs the same ellipse in a Poiseuille channel (an outlet: the
free-interface solve's pressure level is then fixed by the outlet, not by the particle's
area). Run: ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/motion_split_order.py
[--dts 0.4 0.2 0.1] [--splits motion load] [--outlet] [--density 1.3e7]
[--set KEY=VALUE ...]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from mpi4py import MPI

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

from fsi.app.runner import run_case  # noqa: E402
from fsi.io.output import read_timeseries  # noqa: E402

from conftest import BOUNDED_COUETTE, load_case  # noqa: E402

SOFT = ["particles.0.youngs_modulus=2000", "particles.0.aspect_ratio=2.5",
        "coupling.scheme=strong", "coupling.tolerance=1e-8", "output.every=0"]


def run(split: str, dt: float, args: argparse.Namespace
        ) -> tuple[float, float, float, float]:
    """(angle at ``args.end``, its change from ``args.since``, mean coupling
    iterations, wall seconds)."""
    extra = [f"particles.0.density={args.density}", f"coupling.split={split}",
             f"time.dt={dt}", f"time.end={args.end}",
             f"coupling.tolerance={args.tolerance}", *args.set]
    if args.outlet:
        extra += ["flow.kind=poiseuille", "flow.max_speed=0.0015", "channel.follow=true",
                  "particles.0.center=[0.0, 0.005]"]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        case = load_case(tmp, BOUNDED_COUETTE, [*SOFT, *extra])
        t0 = time.perf_counter()
        summary = run_case(case, tmp / "out", MPI.COMM_WORLD, progress=False)
        wall = time.perf_counter() - t0
        if summary.stopped is not None:
            raise SystemExit(f"{split} dt {dt}: {summary.stopped}")
        ts = read_timeseries(tmp / "out" / "timeseries.csv")
        log = np.loadtxt(tmp / "out" / "coupling.csv", delimiter=",", skiprows=1, ndmin=2)
        since = int(np.argmin(np.abs(ts["time"] - args.since)))
        assert abs(ts["time"][since] - args.since) < 1e-9, "--since must be a step time"
        th = ts["angle"]
        return float(th[-1]), float(th[-1] - th[since]), float(log[:, 1].mean()), wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dts", type=float, nargs="+", default=[0.4, 0.2, 0.1])
    ap.add_argument("--splits", nargs="+", default=["motion", "load"])
    ap.add_argument("--end", type=float, default=12.0)
    ap.add_argument("--density", type=float, default=1.3e7)
    ap.add_argument("--tolerance", type=float, default=1e-8)
    ap.add_argument("--since", type=float, default=4.0,
                    help="also the angle's change from this time (past the start-up)")
    ap.add_argument("--outlet", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a further case override (repeatable)")
    args = ap.parse_args()
    for split in args.splits:
        got = [run(split, dt, args) for dt in args.dts]
        for what, col in ((f"angles at {args.end:g} s", 0),
                          (f"angle changes from {args.since:g} s", 1)):
            th = np.array([g[col] for g in got])
            d = np.diff(th)
            orders = np.log2(np.abs(d[:-1] / d[1:])) if len(d) > 1 else np.array([])
            print(f"{split}: {what}", " ".join(f"{a:.7f}" for a in th))
            print(f"{split}:   differences", " ".join(f"{x:.3e}" for x in d),
                  "observed orders", " ".join(f"{o:.2f}" for o in orders))
        print(f"{split}: mean coupling iterations", " ".join(f"{g[2]:.2f}" for g in got),
              "wall s", " ".join(f"{g[3]:.1f}" for g in got), flush=True)


if __name__ == "__main__":
    main()
