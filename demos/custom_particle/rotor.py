"""A new particle model in one file: a rigid particle turning at a prescribed rate.

A :class:`fsi.particles.protocols.RigidBody` whose angular velocity is imposed (a micro-rotor
driven by a magnetic field, say) while its position stays free: the coupler solves
the force balance for (U, V) with Omega given, and the torque it takes is the
hydrodynamic torque in the time series. Used from Python::

    sim = Simulation(case, particles=[Rotor(shape, 1300.0, 64, q, omega=0.1)])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsi.particles.rigid import RigidParticle


@dataclass(eq=False)
class Rotor(RigidParticle):
    """A rigid particle with angular velocity ``omega`` [rad/s] prescribed."""

    omega: float = 0.0

    def prescribed_velocity(self, t: float) -> np.ndarray:
        return np.array([np.nan, np.nan, self.omega])
