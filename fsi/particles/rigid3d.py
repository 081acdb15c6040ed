"""Rigid particles in three dimensions: 6 degrees of freedom each (velocity V and
angular velocity omega, world frame), coupled implicitly through resistance.

On one fluid mesh the force and torque are affine in the velocities, F = F0 + A v
(:meth:`fsi.fluid.stokes3d.Stokes3D.resistance`), and Newton-Euler's M dv/dt = F0 + A v
(M: the mass and the inertia tensor R I R^T) is integrated with the Bathe two-substep
scheme as in 2D (:mod:`fsi.particles.rigid`): the trapezoidal rule over dt/2, then
the three-point backward Euler, the velocities implicit, F0 and A extrapolated
linearly from the last two meshes to the substep times (one mesh per step, second
order).

The orientation R lives on the rotation group and moves by exponentials of rotation
vectors, never by adding to a matrix:

- substep 1: R_h = exp(dt/4 (omega_0 + omega_h)) R_0;
- substep 2: R_1 = exp(log(R_h R_0^T) / 3 + dt/3 omega_1) R_h,

the group forms of q_h = q_0 + dt/4 (v_0 + v_h) and q_1 = q_h + (q_h - q_0)/3 +
dt/3 v_1 (log(R_h R_0^T) is the first update's rotation vector). Both are exact for a
steady rotation and second order for any (their commutator terms are O(dt^3);
``tests/test_three.py`` measures the order on an exact rotation and on Jeffery's
orbit).

The particle's inertia is first order: M and the gyroscopic torque -omega x (I omega)
are taken at the step's start (a torque-free spinning top drifts at O(dt)). Stokes-flow
particles barely have inertia (their velocity relaxes in m/R, microseconds for the
demos), so the motion is the force-free one to second order.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fsi.geometry import rotation3d
from fsi.mesh.box import Placed
from fsi.particles.rigid import solve_prescribed
from geometries.body import Body


@dataclass(eq=False)
class RigidBody3D:
    """A rigid body: centre x (3,), orientation R (body to world), v = (V, omega)."""

    body: Body
    density: float
    x: np.ndarray
    R: np.ndarray = field(default_factory=lambda: np.eye(3))
    v: np.ndarray = field(default_factory=lambda: np.zeros(6))
    a: np.ndarray = field(default_factory=lambda: np.zeros(6))
    # prescribed (V, omega) at time t, NaN where free; None: free
    prescribed: Callable[[float], np.ndarray] | None = None

    def __post_init__(self) -> None:
        self.x = np.asarray(self.x, dtype=float).copy()
        self.R = np.asarray(self.R, dtype=float).copy()
        self.mass = self.density * self.body.volume()
        self.inertia_body = self.density * self.body.inertia()

    @property
    def axis(self) -> np.ndarray:
        """The symmetry axis, world frame (unit)."""
        return self.R[:, 0].copy()

    def inertia(self) -> np.ndarray:
        """The inertia tensor, world frame (3, 3)."""
        return self.R @ np.diag(self.inertia_body) @ self.R.T

    def M(self) -> np.ndarray:
        """Mass and inertia (6, 6) in the current orientation."""
        out = np.zeros((6, 6))
        out[:3, :3] = self.mass * np.eye(3)
        out[3:, 3:] = self.inertia()
        return out

    def placed(self) -> Placed:
        return Placed(self.body, self.x.copy(), self.R.copy())

    def given(self, t: float) -> np.ndarray:
        return np.full(6, np.nan) if self.prescribed is None else self.prescribed(t)

    def checkpoint(self) -> dict[str, Any]:
        return {"x": self.x.copy(), "R": self.R.copy(), "v": self.v.copy(),
                "a": self.a.copy()}

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        self.x, self.R, self.v, self.a = (np.array(state[k], dtype=float)
                                          for k in ("x", "R", "v", "a"))


class RigidIntegrator3D:
    """Bathe two-substep integration of all rigid bodies jointly (6N dofs); prescribed
    velocities replace their equations, the others see them through A. Unlike the 2D
    integrator it has no fallback for a resistance whose extrapolation is not
    dissipative (bodies leaving a wall fast): 3D has no contact yet."""

    def __init__(self, bodies: list[RigidBody3D]) -> None:
        self.bodies = bodies
        self.previous: tuple[np.ndarray, np.ndarray] | None = None

    def _v(self) -> np.ndarray:
        return np.concatenate([b.v for b in self.bodies])

    def _given(self, t: float) -> np.ndarray:
        return np.concatenate([b.given(t) for b in self.bodies])

    def _M(self) -> np.ndarray:
        n = 6 * len(self.bodies)
        M = np.zeros((n, n))
        for i, b in enumerate(self.bodies):
            M[6 * i:6 * i + 6, 6 * i:6 * i + 6] = b.M()
        return M

    def _gyroscopic(self) -> np.ndarray:
        out = np.zeros(6 * len(self.bodies))
        for i, b in enumerate(self.bodies):
            w = b.v[3:]
            out[6 * i + 3:6 * i + 6] = -np.cross(w, b.inertia() @ w)
        return out

    def impose(self, t: float) -> None:
        """Set the prescribed velocities at time t."""
        for b in self.bodies:
            g = b.given(t)
            b.v = np.where(np.isnan(g), b.v, g)

    def start(self, F0: np.ndarray, A: np.ndarray, t: float = 0.0) -> None:
        """The free bodies at their force- and torque-free velocities, F0 + A v = 0 (the
        prescribed ones at theirs), no acceleration: where a Stokes-flow particle's
        velocity is after its relaxation time m/R, far below a step (2 rho a^2 / (9 mu)
        = 7 microseconds for a 1 mm sphere of density 1300 in a 10 Pa s fluid)."""
        v = solve_prescribed(-A, F0, self._given(t))
        for i, b in enumerate(self.bodies):
            b.v = v[6 * i:6 * i + 6].copy()
            b.a = np.zeros(6)

    def forget_history(self) -> None:
        self.previous = None

    def checkpoint(self) -> dict[str, Any]:
        return {} if self.previous is None else {"F0": self.previous[0].copy(),
                                                 "A": self.previous[1].copy()}

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        self.previous = (np.array(state["F0"]), np.array(state["A"])) if state else None

    def step(self, F0: np.ndarray, A: np.ndarray, dt: float, t: float = 0.0,
             ratio: float = 1.0) -> None:
        """Advance every body from t by dt given F(v) = F0 + A v on the current
        configuration; ``ratio`` = dt / (the previous step), for the extrapolation."""
        if self.previous is None:
            F0h, Ah, F01, A1 = F0, A, F0, A
        else:
            F0p, Ap = self.previous
            F0h, Ah = F0 + 0.5 * ratio * (F0 - F0p), A + 0.5 * ratio * (A - Ap)
            F01, A1 = F0 + ratio * (F0 - F0p), A + ratio * (A - Ap)
        self.previous = (F0.copy(), A.copy())
        M = self._M()
        gyro = self._gyroscopic()
        v0 = self._v()
        x0 = [b.x.copy() for b in self.bodies]
        R0 = [b.R.copy() for b in self.bodies]
        e = 0.25 * dt
        vh = solve_prescribed(M - e * Ah, M @ v0 + e * (F0 + A @ v0 + F0h + 2.0 * gyro),
                    self._given(t + 0.5 * dt))
        xh, Rh, turned = [], [], []
        for i in range(len(self.bodies)):
            s = slice(6 * i, 6 * i + 6)
            xh.append(x0[i] + e * (v0[s][:3] + vh[s][:3]))
            turned.append(e * (v0[s][3:] + vh[s][3:]))  # R_h R_0^T's rotation vector
            Rh.append(rotation3d.exp(turned[i]) @ R0[i])
        v1 = solve_prescribed(3.0 * M / dt - A1, F01 + gyro - M @ (v0 - 4.0 * vh) / dt,
                    self._given(t + dt))
        for i, b in enumerate(self.bodies):
            s = slice(6 * i, 6 * i + 6)
            b.x = (dt * v1[s][:3] - x0[i] + 4.0 * xh[i]) / 3.0
            turn = turned[i] / 3.0 + dt / 3.0 * v1[s][3:]
            b.R = rotation3d.orthonormalize(rotation3d.exp(turn) @ Rh[i])
            b.v = v1[s].copy()
            b.a = (v0[s] - 4.0 * vh[s] + 3.0 * v1[s]) / dt

