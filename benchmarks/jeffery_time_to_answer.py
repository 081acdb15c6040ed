"""Wall time to a Jeffery half turn (paper Table 4.1 ellipse, unbounded channel) at a
given accuracy, against the paper's settings (dt = 0.025 s, demos/jeffery/case.toml's
mesh) in the same code, in one run.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/jeffery_time_to_answer.py [--paper-steps N]

The paper's settings are timed over N steps (default 40) after a warm-up step and scaled
to the half turn's number of steps (the issue allows it: every step costs the same).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from mpi4py import MPI

import numpy as np

from fsi import case as case_mod
from fsi import theory
from fsi.coupler import Simulation
from fsi.runner import RunSummary, run_case
from fsi.timeseries import half_turn_time, read_timeseries

DEMO = Path(__file__).resolve().parents[1] / "demos" / "jeffery"
QUIET = ["output.fields=false", "output.figures=false"]


def half_turn(case_file: Path, sets: list[str], exact: float
              ) -> tuple[float, float, RunSummary, dict[str, np.ndarray]]:
    """Run ``case_file`` with the overrides (no fields, no figures): the half turn's
    error against ``exact`` [%] (the Hermite crossing), wall time [s], the run's summary
    and its time series."""
    case = case_mod.load(case_file, [*QUIET, *sets])
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        summary = run_case(case, out, MPI.COMM_WORLD, progress=False)
        wall = time.perf_counter() - t0
        ts = read_timeseries(Path(out) / "timeseries.csv")
    got = half_turn_time(ts["time"], ts["angle"], ts["angular_velocity"])
    return 100 * (got / exact - 1), wall, summary, ts


def paper_step_cost(steps: int) -> float:
    """Wall seconds per step of demos/jeffery/case.toml at dt = 0.025 s."""
    case = case_mod.load(DEMO / "case.toml", QUIET)
    sim = Simulation(case, MPI.COMM_WORLD)
    try:
        sim.run(end=case.time.dt)  # warm-up: forms, first factorisation
        t0 = time.perf_counter()
        sim.run(end=sim.t + steps * case.time.dt)
        return (time.perf_counter() - t0) / steps
    finally:
        sim.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--paper-steps", type=int, default=40)
    args = ap.parse_args()
    exact = theory.jeffery_half_period(3.0, 0.15)
    per_step = paper_step_cost(args.paper_steps)
    paper_steps = math.ceil(exact / 0.025)
    paper_wall = per_step * paper_steps
    print(f"paper's settings: {per_step:.3f} s a step x {paper_steps} steps = "
          f"{paper_wall:.0f} s to the half turn (timed over {args.paper_steps} steps)")
    print("| case | steps | wall [s] | half-turn error | x faster than the paper's settings |")
    print("|---|---|---|---|---|")
    for label, f, sets in (
            ("coarse.toml, dt = 0.5 s", DEMO / "coarse.toml", []),
            ("coarse.toml, dt = 1 s", DEMO / "coarse.toml", ["time.dt=1.0"]),
            ("case.toml's mesh, dt = 0.5 s", DEMO / "case.toml", ["time.dt=0.5"]),
            ("case.toml's mesh, dt = 0.25 s", DEMO / "case.toml", ["time.dt=0.25"])):
        err, wall, summary, _ = half_turn(f, sets, exact)
        print(f"| {label} | {summary.steps} | {wall:.1f} | {err:+.3f} % | "
              f"{paper_wall / wall:.0f} |", flush=True)


if __name__ == "__main__":
    main()
