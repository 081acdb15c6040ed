"""Convergence of the boundary-effect study (demos/boundary_effect) in the window length.

The bounded case (2h = 0.02 m) run with channel.length = 0.04, 0.06 (the study's),
0.12, 0.24 m, and the unbounded case (2h = 0.36 m, the study's second case) once: the
half-turn times, their change with the window, and the ratio bounded / unbounded with
its window error (the change from the study's window to the longest).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/window_length.py [--lengths ...]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from mpi4py import MPI

from fsi.app.runner import run_case
from fsi.config import case as case_mod
from fsi.io.timeseries import half_turn_time, read_timeseries

CASE = Path(__file__).resolve().parents[1] / "demos" / "boundary_effect" / "case.toml"
QUIET = ["output.fields=false", "output.figures=false", "output.every=0"]
# the study's second case (demos/boundary_effect/study.toml)
UNBOUNDED = ["channel.height=0.36", "flow.wall_speed=0.027", "channel.length=0.36",
             "mesh.size_far=0.015", "mesh.refine_distance=0.05"]


def half_turn(sets: list[str]) -> tuple[float, float, int]:
    """(half-turn time [s], wall [s], steps) of the boundary-effect case with ``sets``."""
    case = case_mod.load(CASE, [*QUIET, *sets])
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        summary = run_case(case, out, MPI.COMM_WORLD, progress=False)
        wall = time.perf_counter() - t0
        if summary.stopped is not None:
            raise SystemExit(f"{sets}: {summary.stopped}")
        ts = read_timeseries(Path(out) / "timeseries.csv")
    return half_turn_time(ts["time"], ts["angle"], ts["angular_velocity"]), wall, summary.steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--lengths", type=float, nargs="+", default=[0.04, 0.06, 0.12, 0.24])
    ap.add_argument("--study-length", type=float, default=0.06)
    args = ap.parse_args()
    print("| window length [m] | steps | wall [s] | half turn [s] | change from the previous |")
    print("|---|---|---|---|---|")
    got: dict[float, float] = {}
    for length in args.lengths:
        t, wall, steps = half_turn([f"channel.length={length!r}"])
        prev = got[max(got)] if got else None
        got[length] = t
        change = "" if prev is None else f"{100 * (t / prev - 1):+.3f} %"
        print(f"| {length:g} | {steps} | {wall:.1f} | {t:.4f} | {change} |", flush=True)
    unb, wall, steps = half_turn(UNBOUNDED)
    print(f"unbounded (2h = 0.36 m, 0.36 m window): {unb:.4f} s ({steps} steps, {wall:.1f} s)")
    study, longest = got[args.study_length], got[max(got)]
    print(f"ratio bounded / unbounded: {study / unb:.4f} in the study's {args.study_length:g} m "
          f"window, {longest / unb:.4f} in {max(got):g} m (window error "
          f"{100 * (study / longest - 1):+.3f} %)")


if __name__ == "__main__":
    main()
