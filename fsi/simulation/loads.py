"""The fluid's loads of a step on its mesh (paper Fig. 3.2, step 3): a solve with the
walls moving, the rigid bodies held still (but for a surface velocity of their own) and
the deformable particles at their nodes' velocity (F0), one solve per rigid mode (the
resistance A), F_rigid(v) = F0 + A v, or, with many bodies, A from the factorisation's
Schur complement (:mod:`fsi.fluid.rigid_unknowns`); and each particle's fluid Dirichlet
data."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from fsi.coupling.rigid_modes import mode_problems
from fsi.fluid.stokes import StokesSolver
from fsi.geometry.kinematics import wrench
from fsi.particles.protocols import Particle


class FluidLoads(NamedTuple):
    """The fluid's loads at t_n on this step's mesh."""

    forces: list[np.ndarray]  # nodal forces on every particle at the current velocities
    F0: np.ndarray | None  # rigid bodies: wrench with them held still (3 per body)
    A: np.ndarray | None  # and the resistance, F = F0 + A v


def held(p: Particle, loop: np.ndarray) -> np.ndarray | None:
    """A particle's fluid Dirichlet data with the rigid bodies held still."""
    if p.coupling == "rigid":
        return p.surface_velocity(loop)  # type: ignore[attr-defined]
    return p.loop_velocity()


def moving(p: Particle, loop: np.ndarray) -> np.ndarray | None:
    """A rigid body's fluid Dirichlet data at its velocity; None for the others."""
    if p.coupling != "rigid":
        return None
    v = p.mode_velocity(p.v, loop)
    slip = p.surface_velocity(loop)  # type: ignore[attr-defined]
    return v if slip is None else v + slip


def dirichlet(p: Particle, loop: np.ndarray) -> np.ndarray:
    """A particle's fluid Dirichlet data at its current velocity (loop order)."""
    v = moving(p, loop)
    if v is not None:
        return v
    at_rest = held(p, loop)
    assert at_rest is not None
    return at_rest


def fluid_loads(fluid: StokesSolver, particles: Sequence[Particle], rigid_idx: list[int],
                loops: list[np.ndarray]) -> FluidLoads:
    """The solves on the fluid's current mesh (kept for the rigid velocities'
    combination): the nodal forces at the current velocities, the rigid bodies' F0, A."""
    vel = [held(p, lp) for p, lp in zip(particles, loops, strict=True)]
    if getattr(fluid, "rigid_u", None) is not None:  # a StokesSolver (tests pass fakes)
        # the resistance is the factorisation's Schur complement: one solve, the bodies
        # moved to their velocities by a second (fsi.fluid.rigid_unknowns)
        v = np.concatenate([particles[k].v for k in rigid_idx])  # type: ignore[attr-defined]
        [forces] = fluid.solve_many([(vel, True)], keep=True, targets=[v])
        F0_s, A_s = fluid.resistance()
        return FluidLoads(forces, F0_s, A_s)
    problems = [(vel, True), *mode_problems(((i, particles[i]) for i in rigid_idx), loops)]
    results = fluid.solve_many(problems, keep=True)
    forces = results[0]
    F0 = A = None
    if rigid_idx:
        idx = rigid_idx
        F0 = np.concatenate([wrench(forces[i], loops[i], particles[i].center) for i in idx])
        A = np.column_stack([np.concatenate([wrench(fm[k], loops[k], particles[k].center)
                                             for k in idx])
                             for fm in results[1:]])
        # nodal forces of the actual (current-velocity) flow, for the deformable ones
        vr = np.concatenate([particles[k].v for k in idx])
        for fm, w in zip(results[1:], vr, strict=True):
            for k in range(len(forces)):
                forces[k] = forces[k] + w * fm[k]
    return FluidLoads(forces, F0, A)
