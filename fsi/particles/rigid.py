"""Rigid particles: 3 degrees of freedom each, coupled implicitly through resistance.

On one fluid mesh the hydrodynamic force and torque on the rigid particles are
affine in their velocities, ``F(v) = F0 + A v`` (Stokes is linear): ``F0`` from
one solve with the particles held still, the columns of ``A`` from one solve
per unit rigid mode, all on one factorisation. Newton's law ``M dv/dt = F0 + A v``
is integrated with the Bathe two-substep scheme (trapezoidal half step, then the
three-point backward Euler), the velocity implicit, so the scheme is stable at
any density and time step. ``F0`` and ``A`` depend on the configuration; at the
substep times they are extrapolated linearly from the last two meshes, which
keeps the scheme second order with one mesh per step.

A contact wrench Fc(q) (:mod:`fsi.particles.contact`, a function of the configuration, with its
Jacobian K = dFc/dq) is implicit too: linearised at the start of each substep,
Fc(q) ~ Fc(q_s) + K (q - q_s), and q at the substep's end is linear in its velocity
(q_h = q0 + dt/4 (v0 + v_h); q1 = (dt v1 - q0 + 4 q_h) / 3), so each substep stays one
linear solve.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import geometries
from fsi.geometry.kinematics import rigid_velocity, rotation
from fsi.particles.protocols import ParticleRow, RigidBody


@dataclass(eq=False)
class RigidParticle:
    """A rigid particle (the case's ``model = "rigid"``): body-frame interface loop plus
    state (x, y, angle); free, force- and torque-balanced by the fluid."""

    shape: geometries.Shape
    density: float
    n_vertices: int
    q: np.ndarray  # (x, y, angle) [m, m, rad]
    v: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (vx, vy, omega)
    a: np.ndarray = field(default_factory=lambda: np.zeros(3))

    coupling = "rigid"

    def __post_init__(self) -> None:
        verts, mids = self.shape.sample(self.n_vertices)
        loop = np.empty((2 * len(verts), 2))
        loop[0::2], loop[1::2] = verts, mids
        self.body_loop = loop
        self.mass = self.density * self.shape.area()
        self.inertia = self.density * self.shape.polar_moment()
        self.M = np.diag([self.mass, self.mass, self.inertia])

    @property
    def center(self) -> np.ndarray:
        return self.q[:2].copy()

    @property
    def angle(self) -> float:
        return float(self.q[2])

    def loop_points(self) -> np.ndarray:
        """Current interface nodes (2n, 2), alternating vertex / edge midpoint."""
        return self.body_loop @ rotation(self.q[2]).T + self.q[:2]

    def mode_velocity(self, mode: np.ndarray, points: np.ndarray | None = None) -> np.ndarray:
        """Velocity (2n, 2) of the rigid motion (U, V, Omega) at ``points`` (default: loop)."""
        return rigid_velocity(mode, self.loop_points() if points is None else points,
                              self.q[:2])

    def loop_velocity(self) -> np.ndarray:
        return self.mode_velocity(self.v)

    def surface_velocity(self, points: np.ndarray) -> np.ndarray | None:
        return None

    def prescribed_velocity(self, t: float) -> np.ndarray:
        return np.full(3, np.nan)

    def end_to_end(self) -> np.ndarray:
        """Tip-to-tip vector of the long axis [m]."""
        return self.shape.length * np.array([np.cos(self.q[2]), np.sin(self.q[2])])

    def row(self) -> ParticleRow:
        kinetic = 0.5 * float(self.v @ self.M @ self.v)
        return ParticleRow(self.center, self.angle, self.v.copy(), self.a.copy(), 0.0,
                           self.end_to_end(), 0.0, kinetic)

    def turn_angle(self) -> float:
        return self.angle

    def displacement(self) -> None:
        return None

    def solver_work(self) -> tuple[int, int]:
        return 0, 0

    def checkpoint(self) -> dict[str, Any]:
        return {"q": self.q.copy(), "v": self.v.copy(), "a": self.a.copy()}

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        self.q, self.v, self.a = (np.array(state[k], dtype=float) for k in "qva")

    def translate(self, d: np.ndarray) -> None:
        self.q[:2] += d

    def close(self) -> None:
        pass


# the contact wrench on all bodies at their dofs q (3N,): (Fc, dFc/dq), None when zero
Contact = Callable[[np.ndarray], "tuple[np.ndarray, np.ndarray] | None"]


class RigidIntegrator:
    """Bathe two-substep integration of all rigid bodies, jointly (3N dofs); a body's
    prescribed velocities (:meth:`RigidBody.prescribed_velocity`) replace its equations
    for those dofs, the others see them through the resistance A."""

    def __init__(self, particles: list[RigidBody]) -> None:
        self.particles = particles
        n = 3 * len(particles)
        self.M = np.zeros((n, n))
        for i, p in enumerate(particles):
            self.M[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] = p.M
        self.previous: tuple[np.ndarray, np.ndarray] | None = None
        self.fallbacks = 0  # steps whose extrapolated resistance was not dissipative

    def _gather(self, name: str) -> np.ndarray:
        return np.concatenate([getattr(p, name) for p in self.particles])

    def _scatter(self, name: str, values: np.ndarray) -> None:
        for i, p in enumerate(self.particles):
            setattr(p, name, values[3 * i : 3 * i + 3].copy())

    def _prescribed(self, t: float) -> np.ndarray:
        return np.concatenate([p.prescribed_velocity(t) for p in self.particles])

    def impose(self, t: float) -> None:
        """Set the prescribed velocities at time t (before the first fluid solve)."""
        v, given = self._gather("v"), self._prescribed(t)
        fixed = ~np.isnan(given)
        if fixed.any():
            v[fixed] = given[fixed]
            self._scatter("v", v)

    def initial_acceleration(self, F0: np.ndarray, A: np.ndarray, t: float = 0.0,
                             contact: Contact | None = None) -> None:
        """a(0) = M^-1 (F0 + A v + Fc) for the free dofs (prescribed ones: 0)."""
        v = self._gather("v")
        fixed = ~np.isnan(self._prescribed(t))
        a = np.zeros_like(v)
        free = ~fixed
        c = None if contact is None else contact(self._gather("q"))
        F = F0 + A @ v if c is None else F0 + A @ v + c[0]
        if free.any():
            a[free] = np.linalg.solve(self.M[np.ix_(free, free)], F[free])
        self._scatter("a", a)

    def forget_history(self) -> None:
        """Drop the last mesh's F0, A: the next step holds the current ones (first order
        once) instead of extrapolating across a change of the flow itself."""
        self.previous = None

    def checkpoint(self) -> dict[str, Any]:
        """The extrapolation history (the last mesh's F0, A)."""
        return {} if self.previous is None else {"F0": self.previous[0].copy(),
                                                 "A": self.previous[1].copy()}

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        self.previous = (np.array(state["F0"]), np.array(state["A"])) if state else None

    def step(self, F0: np.ndarray, A: np.ndarray, dt: float, t: float = 0.0,
             ratio: float = 1.0, contact: Contact | None = None) -> None:
        """Advance q, v, a from t by dt given F(v) = F0 + A v on the current configuration;
        ``ratio`` = dt / (the previous step), for the extrapolation of F0 and A; the
        ``contact`` wrench (implicit; None, or None from it: no contact)."""
        if self.previous is None:
            F0h, Ah, F01, A1 = F0, A, F0, A
        elif ratio == 1.0:
            F0p, Ap = self.previous
            F0h, Ah = 1.5 * F0 - 0.5 * F0p, 1.5 * A - 0.5 * Ap
            F01, A1 = 2.0 * F0 - F0p, 2.0 * A - Ap
        else:  # a shorter last step: linear extrapolation over the unequal steps
            F0p, Ap = self.previous
            F0h, Ah = F0 + 0.5 * ratio * (F0 - F0p), A + 0.5 * ratio * (A - Ap)
            F01, A1 = F0 + ratio * (F0 - F0p), A + ratio * (A - Ap)
        if self.previous is not None and not (_dissipative(Ah) and _dissipative(A1)):
            # the resistance fell fast (a body leaving a wall, say) and its linear
            # extrapolation would feed energy in: this step uses the current F0, A
            # (first order once) rather than an extrapolated A that is not dissipative
            F0h, Ah, F01, A1 = F0, A, F0, A
            self.fallbacks += 1
        self.previous = (F0.copy(), A.copy())
        M = self.M
        q0, v0 = self._gather("q"), self._gather("v")
        c0 = None if contact is None else contact(q0)
        # substep 1: trapezoidal rule over dt/2
        if c0 is None:
            vh = solve_prescribed(M - 0.25 * dt * Ah, M @ v0 + 0.25 * dt * (F0 + A @ v0 + F0h),
                        self._prescribed(t + 0.5 * dt))
        else:  # Fc(q_h) ~ Fc0 + K dt/4 (v0 + v_h)
            Fc, K = c0
            e = 0.25 * dt
            vh = solve_prescribed(M - e * Ah - e * e * K,
                        M @ v0 + e * (F0 + A @ v0 + F0h + 2.0 * Fc) + e * e * K @ v0,
                        self._prescribed(t + 0.5 * dt))
        qh = q0 + 0.25 * dt * (v0 + vh)
        # substep 2: three-point backward Euler over the whole step
        ch = None if contact is None else contact(qh)
        if ch is None:
            v1 = solve_prescribed(3.0 * M / dt - A1, F01 - M @ (v0 - 4.0 * vh) / dt,
                        self._prescribed(t + dt))
        else:  # Fc(q1) ~ Fc(q_h) + K (q1 - q_h), q1 - q_h = dt/3 v1 + (q_h - q0)/3
            Fc, K = ch
            v1 = solve_prescribed(3.0 * M / dt - A1 - dt / 3.0 * K,
                        F01 + Fc + K @ (qh - q0) / 3.0 - M @ (v0 - 4.0 * vh) / dt,
                        self._prescribed(t + dt))
        q1 = (dt * v1 - q0 + 4.0 * qh) / 3.0
        a1 = (v0 - 4.0 * vh + 3.0 * v1) / dt
        self._scatter("q", q1)
        self._scatter("v", v1)
        self._scatter("a", a1)


def _dissipative(A: np.ndarray) -> bool:
    """Whether the resistance A (F = F0 + A v) takes energy out for every velocity: its
    symmetric part negative semi-definite, to round-off."""
    lam = np.linalg.eigvalsh(0.5 * (A + A.T))
    return bool(lam.max() <= 1e-12 * max(np.abs(lam).max(), 1e-300))


def solve_prescribed(K: np.ndarray, b: np.ndarray, prescribed: np.ndarray) -> np.ndarray:
    """K v = b for the free dofs, v = prescribed where that is not NaN."""
    fixed = ~np.isnan(prescribed)
    if not fixed.any():
        return np.linalg.solve(K, b)
    v = np.where(fixed, prescribed, 0.0)
    free = ~fixed
    if free.any():
        v[free] = np.linalg.solve(K[np.ix_(free, free)],
                                  b[free] - K[np.ix_(free, fixed)] @ v[fixed])
    return v
