"""What a driven run looks like now (:attr:`fsi.simulation.simulation.Simulation.state`):
a frozen copy of the clock and of each particle's row, safe to keep while the run goes on."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fsi.particles.protocols import ParticleRow


@dataclass(frozen=True)
class ParticleState:
    """One particle at the state's time (SI; angle in radians, counter-clockwise)."""

    center: tuple[float, float]
    angle: float
    velocity: tuple[float, float, float]  # (vx, vy, omega)
    # (fx, fy, torque) of the fluid on it at this time, per unit depth; None before the
    # first step's fluid solve at this time
    force: tuple[float, float, float] | None
    deformation: float  # RMS Green strain (0 for a rigid particle)


@dataclass(frozen=True)
class SimulationState:
    """The run at time ``t`` after ``step`` steps."""

    t: float
    step: int
    particles: tuple[ParticleState, ...]


def _floats(v: np.ndarray) -> tuple[float, ...]:
    return tuple(float(x) for x in np.ravel(v))


def take(t: float, step: int, rows: Sequence[ParticleRow],
         forces: Sequence[np.ndarray] | None) -> SimulationState:
    """A snapshot of ``rows`` (each particle's ``row()``) with the fluid's ``forces`` at
    ``t`` (None: not solved at ``t``)."""
    parts = []
    for k, r in enumerate(rows):
        cx, cy = _floats(r.center)[:2]
        vx, vy, om = _floats(r.velocity)[:3]
        f = None
        if forces is not None:
            fx, fy, tq = _floats(forces[k])[:3]
            f = (fx, fy, tq)
        parts.append(ParticleState((cx, cy), float(r.angle), (vx, vy, om), f,
                                   float(r.deformation)))
    return SimulationState(float(t), int(step), tuple(parts))
