"""Wall time to a Jeffery half turn (paper Table 4.1 ellipse, unbounded channel) at a
given accuracy, against the paper's settings (dt = 0.025 s, demos/jeffery/case.toml's
mesh) in the same code, in one run.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/jeffery_time_to_answer.py [--paper-steps N]
        [--bounded-dt DT]

The paper's settings are timed over N steps (default 40) after a warm-up step and scaled
to the half turn's number of steps (every step costs the same); so is the paper's dt on
each row's own mesh (the last column: the speed-up of the time step alone).
Then the held-out cases: an ellipse of aspect ratio 2 from 30 degrees (against Jeffery)
and the bounded channel (against a dt = 0.025 s reference, ~4000 steps).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from mpi4py import MPI

import numpy as np

from fsi.app.runner import RunSummary, run_case
from fsi.config import case as case_mod
from fsi.io.timeseries import half_turn_time, read_timeseries
from fsi.physics import theory
from fsi.simulation.simulation import Simulation

DEMO = Path(__file__).resolve().parents[1] / "demos" / "jeffery"
QUIET = ["output.fields=false", "output.figures=false"]


def timed_half_turn(case_file: Path, sets: list[str]
                    ) -> tuple[float, float, RunSummary, dict[str, np.ndarray]]:
    """Run ``case_file`` with the overrides (no fields, no figures): the half-turn time
    [s] (the Hermite crossing), wall time [s], the run's summary and its time series."""
    case = case_mod.load(case_file, [*QUIET, *sets])
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        summary = run_case(case, out, MPI.COMM_WORLD, progress=False)
        wall = time.perf_counter() - t0
        ts = read_timeseries(Path(out) / "timeseries.csv")
    return half_turn_time(ts["time"], ts["angle"], ts["angular_velocity"]), wall, summary, ts


def half_turn(case_file: Path, sets: list[str], exact: float
              ) -> tuple[float, float, RunSummary, dict[str, np.ndarray]]:
    """:func:`timed_half_turn` with the half turn's error against ``exact`` [%]."""
    got, wall, summary, ts = timed_half_turn(case_file, sets)
    return 100 * (got / exact - 1), wall, summary, ts


def paper_step_cost(steps: int, case_file: Path = DEMO / "case.toml",
                    sets: tuple[str, ...] = ()) -> float:
    """Wall seconds per step of ``case_file`` (default demos/jeffery/case.toml) at the
    paper's dt = 0.025 s."""
    case = case_mod.load(case_file, [*QUIET, *sets, "time.dt=0.025"])
    sim = Simulation(case, MPI.COMM_WORLD)
    try:
        sim.run(end=case.time.dt)  # warm-up: forms, first factorisation
        t0 = time.perf_counter()
        sim.run(end=sim.t + steps * case.time.dt)
        return (time.perf_counter() - t0) / steps
    finally:
        sim.close()


def bounded(dt_ref: float) -> None:
    """The held-out bounded channel (demos/jeffery/bounded.toml, no Jeffery there): its
    half turn at the case's dt against a dt_ref run on the same automatic mesh, and a
    run with the mesh sizes halved (the mesh's share)."""
    f = DEMO / "bounded.toml"

    def turn(sets: list[str]) -> tuple[float, float, int]:
        got, wall, summary, _ = timed_half_turn(f, sets)
        return got, wall, summary.steps

    ref, wall_ref, steps_ref = turn([f"time.dt={dt_ref!r}"])
    m = case_mod.load(f, QUIET).mesh
    print(f"\nbounded 2h = 0.02 m: reference dt = {dt_ref:g} s on the same mesh, "
          f"{steps_ref} steps, {wall_ref:.0f} s: half turn {ref:.5f} s")
    print("| case | steps | wall [s] | half turn [s] | against the reference |")
    print("|---|---|---|---|---|")
    for label, sets in (
            ("bounded.toml, dt = 0.5 s", []),
            ("bounded.toml, dt = 0.5 s, mesh sizes / 2",
             [f"mesh.size_near={m.size_near / 2!r}", f"mesh.size_far={m.size_far / 2!r}"])):
        got, wall, steps = turn(sets)
        print(f"| {label} | {steps} | {wall:.1f} | {got:.5f} | {100 * (got / ref - 1):+.3f} % |",
              flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--paper-steps", type=int, default=40)
    ap.add_argument("--bounded-dt", type=float, default=0.025,
                    help="the bounded reference's time step (0: skip the bounded rows)")
    args = ap.parse_args()
    exact = theory.jeffery_half_period(3.0, 0.15)
    per_step = paper_step_cost(args.paper_steps)
    paper_steps = math.ceil(exact / 0.025)
    paper_wall = per_step * paper_steps
    print(f"paper's settings: {per_step:.3f} s a step x {paper_steps} steps = "
          f"{paper_wall:.0f} s to the half turn (timed over {args.paper_steps} steps)")
    print("| case | steps | wall [s] | half-turn error | x faster than the paper's settings "
          "| x faster than dt = 0.025 s on the same mesh |")
    print("|---|---|---|---|---|---|")
    for label, f, sets, r in (
            ("unbounded.toml (1.44 m, automatic mesh), dt = 0.5 s", DEMO / "unbounded.toml",
             [], 3.0),
            ("held_out_r2.toml (aspect ratio 2 from 30 deg), dt = 0.5 s",
             DEMO / "held_out_r2.toml", [], 2.0),
            ("coarse.toml, dt = 0.5 s", DEMO / "coarse.toml", [], 3.0),
            ("coarse.toml, dt = 1 s", DEMO / "coarse.toml", ["time.dt=1.0"], 3.0),
            ("case.toml's mesh, dt = 0.5 s", DEMO / "case.toml", ["time.dt=0.5"], 3.0),
            ("case.toml's mesh, dt = 0.25 s", DEMO / "case.toml", ["time.dt=0.25"], 3.0)):
        period = theory.jeffery_half_period(r, 0.15)
        err, wall, summary, _ = half_turn(f, sets, period)
        # the paper's dt on this row's own mesh, timed and scaled as the paper's settings
        same = paper_step_cost(args.paper_steps, f,
                               tuple(x for x in sets if not x.startswith("time.dt")))
        same_wall = same * math.ceil(period / 0.025)
        print(f"| {label} | {summary.steps} | {wall:.1f} | {err:+.3f} % | "
              f"{paper_wall / wall:.0f} | {same_wall / wall:.0f} |", flush=True)
    if args.bounded_dt > 0:
        bounded(args.bounded_dt)


if __name__ == "__main__":
    main()
