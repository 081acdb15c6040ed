"""The adaptive controller's local error estimate against the true local error, per
halving of the step, from one smooth state (time.adaptive's estimate,
:func:`fsi.simulation.stepper.local_error`).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/adaptive_estimate.py [rigid|svk|fibre ...]

For each case: run to t0 with fixed steps, keep the checkpoint, then from it take one step
of dt (the estimate) and, from the same checkpoint, the same interval in 16 steps of
dt/16 (the reference, whose own error is ~1/256 of the step's). The true local error is
the step's configuration against the reference's, in the estimate's own measure (a time
shift over the flow's time scale: gamma |dq| / |v_mid|, the largest over centre and
angle). A third-order local error falls 8x per halving; the estimate should track it by
a constant ratio.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

from mpi4py import MPI  # noqa: F401  (before dolfinx)

import numpy as np

import fsi
from fsi.simulation import scales

DEMOS = Path(__file__).resolve().parents[1] / "demos"
QUIET = ["output.progress=false", "output.every=0", "output.figures=false"]
SUBSTEPS = 16

CASES = {
    # the coarse Jeffery ellipse (rigid, unbounded channel), at t0 = 10 s
    "rigid": (DEMOS / "jeffery" / "coarse.toml", [], 10.0, (1.0, 0.5, 0.25)),
    # the same ellipse as a stiff svk solid (37 GPa default), strongly coupled
    "svk": (DEMOS / "jeffery" / "coarse.toml",
            ["particles.model=svk", "coupling.scheme=strong", "mesh.solid_size=0.0008",
             "particles.density=1.3e7"], 10.0, (1.0, 0.5, 0.25)),
    # the bending fibre (neo-Hookean, E = 370 Pa, motion split, kept maps), t0 = 4 s
    "fibre": (DEMOS / "flexible_fibre" / "bending.toml", ["coupling.impedance_every=1"],
              4.0, (0.4, 0.2, 0.1)),
}


def simulation(path: Path, sets: list[str], dt: float) -> fsi.Simulation:
    case = fsi.load(path, [*QUIET, *sets, f"time.dt={dt}"])
    sim = fsi.Simulation(replace(case, time=replace(case.time, adaptive=False)))
    if sim.integrator is not None:
        sim.integrator.estimating = True  # fixed steps, the adaptive estimate formed
    return sim


def configuration(sim: fsi.Simulation) -> list[tuple[np.ndarray, float, np.ndarray, float]]:
    lengths = [p.length for p in sim.case.particles]
    return [(np.array(p.center), float(p.angle), np.array(p.velocity), length)
            for p, length in zip(sim.state.particles, lengths, strict=True)]


def shift(a: list, b: list, mid: list, gamma: float) -> float:
    """gamma |q_a - q_b| / |v_mid| (the estimate's measure), largest over particles."""
    out = 0.0
    for (ca, tha, _, length), (cb, thb, _, _), v in zip(a, b, mid, strict=True):
        speed = max(float(np.abs(v[:2]).max()), 0.01 * gamma * length)
        rate = max(abs(float(v[2])), 0.01 * gamma)
        out = max(out, gamma * float(np.abs(ca - cb).max()) / speed,
                  gamma * abs(tha - thb) / rate)
    return out


def measure(name: str, quiet: bool = False) -> list[tuple[float, float, float]]:
    """(dt, estimate, true local error) per dt of the case ``name``, printed as a
    table unless ``quiet``."""
    path, sets, t0, dts = CASES[name]
    rows = []
    say = (lambda *a, **k: None) if quiet else print
    base = simulation(path, sets, dts[1])
    try:
        base.run(end=t0)
        state = base.checkpoint()
        gamma = scales.velocity_scale(base.case.flow) / (0.5 * base.case.channel.height)
    finally:
        base.close()
    say(f"\n{name}: from t0 = {t0:g} s ({path.name} {' '.join(sets)})")
    say("| dt [s] | estimate | true local error | estimate / true | estimate fall "
        "| true fall |")
    say("|---|---|---|---|---|---|")
    last: tuple[float, float] | None = None
    for dt in dts:
        step = simulation(path, sets, dt)
        fine = simulation(path, sets, dt / SUBSTEPS)
        try:
            step.restore(state)
            before = configuration(step)
            step.run(end=t0 + dt)
            after = configuration(step)
            estimate = step.local_error(before, dt)
            fine.restore(state)
            fine.run(end=t0 + dt)
            ref = configuration(fine)
        finally:
            step.close()
            fine.close()
        mid = [0.5 * (b[2] + a[2]) for b, a in zip(before, after, strict=True)]
        true = shift(after, ref, mid, gamma)
        falls = ("", "") if last is None else (f"{last[0] / estimate:.2f}",
                                                f"{last[1] / true:.2f}")
        say(f"| {dt:g} | {estimate:.3e} | {true:.3e} | {estimate / true:.3f} | "
            f"{falls[0]} | {falls[1]} |", flush=True)
        last = (estimate, true)
        rows.append((dt, estimate, true))
    return rows


def main() -> None:
    for name in sys.argv[1:] or list(CASES):
        measure(name)


if __name__ == "__main__":
    main()
