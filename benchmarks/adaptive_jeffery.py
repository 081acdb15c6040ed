"""Adaptive against fixed time steps on the coarse Jeffery case (demos/jeffery/coarse.toml,
rigid, unbounded channel): steps, steps retaken, wall time and the half-turn error
against Jeffery's period, side by side in one run.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/adaptive_jeffery.py

The error includes the mesh's (about +0.24 % here: the fixed-step series extrapolated
to dt -> 0 at second order), so the time error is the difference to that.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from mpi4py import MPI

from fsi import case as case_mod
from fsi import theory
from fsi.runner import run_case
from fsi.timeseries import half_turn_time, read_timeseries

CASE = Path(__file__).resolve().parents[1] / "demos" / "jeffery" / "coarse.toml"
QUIET = ["output.fields=false", "output.figures=false"]


def run(label: str, sets: list[str], exact: float) -> float:
    case = case_mod.load(CASE, [*QUIET, *sets])
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        summary = run_case(case, out, MPI.COMM_WORLD, progress=False)
        wall = time.perf_counter() - t0
        ts = read_timeseries(Path(out) / "timeseries.csv")
    got = half_turn_time(ts["time"], ts["angle"], ts["angular_velocity"])
    err = 100 * (got / exact - 1)
    dts = ts["dt"][1:]
    print(f"| {label} | {summary.steps} | {summary.retaken} | {dts.min():.3g}-{dts.max():.3g} "
          f"| {wall:.1f} | {err:+.3f} % |", flush=True)
    return err


def main() -> None:
    base = case_mod.load(CASE, QUIET)
    shear = base.flow.wall_speed / (0.5 * base.channel.height)
    exact = theory.jeffery_half_period(base.particles[0].aspect_ratio, shear)
    print(f"Jeffery half period {exact:.4f} s")
    print("| steps | steps | retaken | dt [s] | wall [s] | half-turn error |")
    print("|---|---|---|---|---|---|")
    fixed = {dt: run(f"fixed dt = {dt:g} s", [f"time.dt={dt}"], exact)
             for dt in (1.0, 0.5, 0.25)}
    limit = fixed[0.25] - (fixed[0.5] - fixed[0.25]) / 3.0
    for tol in (1e-3, 3e-4, 1e-4):
        run(f"adaptive, tolerance {tol:g}", ["time.adaptive=true", f"time.tolerance={tol}"],
            exact)
    print(f"fixed steps extrapolated to dt -> 0 (second order): {limit:+.3f} % (the mesh's)")


if __name__ == "__main__":
    main()
