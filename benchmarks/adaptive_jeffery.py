"""Adaptive against fixed time steps on the coarse Jeffery case (demos/jeffery/coarse.toml,
rigid, unbounded channel): steps, steps retaken, wall time and the half-turn error
against Jeffery's period, side by side in one run.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/adaptive_jeffery.py

The error includes the mesh's (about +0.24 % here: the fixed-step series extrapolated
to dt -> 0 at second order), so the time error is the difference to that.
"""

from __future__ import annotations

from jeffery_time_to_answer import DEMO, QUIET, half_turn  # type: ignore[import-not-found]

from fsi.config import case as case_mod
from fsi.physics import theory

CASE = DEMO / "coarse.toml"


def run(label: str, sets: list[str], exact: float) -> float:
    err, wall, summary, ts = half_turn(CASE, sets, exact)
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
