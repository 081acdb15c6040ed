"""Force-free velocities of rigid particles held in a configuration, without time
stepping: one mesh, one factorisation and 1 + 3N solves each.

A rigid particle of negligible inertia moves at the velocity that makes the fluid's
force and torque on it vanish, v = -A^-1 F0 (:mod:`fsi.particles.rigid`'s resistance form). The
half turn of a single ellipse in shear, T = int_0^pi d theta / |omega(theta)|, then
follows from omega at a few angles: the mesh's share of the half-turn error, free of
the time step's (``docs/performance.md``, "Mesh defaults").
"""

from __future__ import annotations

import time

from mpi4py import MPI

import numpy as np

from fsi.config.case import Case
from fsi.physics import theory
from fsi.simulation.simulation import Simulation


def free_velocities(sim: Simulation) -> np.ndarray:
    """(vx, vy, omega) of each rigid particle (3N,) where the simulation's particles are
    now, force- and torque-free: -A^-1 F0 on a fresh mesh."""
    loads = sim.prepare()
    if loads.A is None or loads.F0 is None:
        raise ValueError("free_velocities: the case has no rigid particle")
    return -np.linalg.solve(loads.A, loads.F0)


def half_turn_error(case: Case, n: int = 8, comm: MPI.Intracomm = MPI.COMM_WORLD
                    ) -> tuple[float, int, float]:
    """The mesh's error of a single rigid ellipse's half turn in Couette flow against
    Jeffery [%]: omega at the n angles (k + 1/2) pi / (2n), k < n (a quarter turn
    suffices by symmetry), the midpoint rule on 1/|omega| for the mesh and for Jeffery.
    Also the fluid dofs of the last mesh and the seconds per configuration."""
    p = case.particles[0]
    if len(case.particles) != 1 or p.model != "rigid" or p.shape != "ellipse":
        raise ValueError("half_turn_error: one rigid ellipse")
    if case.flow.kind != "double_couette":
        raise ValueError("half_turn_error: Jeffery's orbit needs simple shear "
                         "(flow.kind = \"double_couette\")")
    angles = (np.arange(n) + 0.5) * (0.5 * np.pi / n)
    sim = Simulation(case, comm)
    omega = np.empty(n)
    try:
        t0 = time.perf_counter()
        body = sim.rigid[0]
        for i, th in enumerate(angles):
            body.q = np.array([body.q[0], body.q[1], th])
            omega[i] = free_velocities(sim)[2]
        seconds = (time.perf_counter() - t0) / n
        dofs = int(sim.fluid.W.dofmap.index_map.size_global)
    finally:
        sim.close()
    exact = theory.jeffery_angular_velocity(angles, p.aspect_ratio, case.shear_rate)
    return 100.0 * (np.sum(1 / np.abs(omega)) / np.sum(1 / np.abs(exact)) - 1.0), dofs, seconds
