"""A new particle model in one file: a 2D squirmer (a swimming micro-organism model).

A circular rigid body whose surface moves tangentially relative to the body,
u_s = B1 sin(theta) e_theta, theta measured from the swimming direction
e = (cos angle, sin angle) (Blake 1971; Lighthill 1952). Force- and torque-free, it
swims at U = B1 / 2 along e in unbounded Stokes flow (the 2D result; 2 B1 / 3 for a
sphere). All it adds to a rigid particle is :meth:`surface_velocity`, which the fluid
takes on the boundary on top of the rigid motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsi.particles.rigid import RigidParticle


@dataclass(eq=False)
class Squirmer(RigidParticle):
    """Slip amplitude ``b1`` [m/s]: swims at b1 / 2 when unbounded."""

    b1: float = 0.0

    def surface_velocity(self, points: np.ndarray) -> np.ndarray:
        d = points - self.q[:2]
        e = np.array([np.cos(self.q[2]), np.sin(self.q[2])])
        theta = np.arctan2(e[0] * d[:, 1] - e[1] * d[:, 0], d @ e)  # from e, anticlockwise
        r = np.linalg.norm(d, axis=1)
        tangent = np.column_stack([-d[:, 1], d[:, 0]]) / r[:, None]  # e_theta
        return self.b1 * np.sin(theta)[:, None] * tangent
