"""Rigid particles in three dimensions: 6 degrees of freedom each (velocity V and
angular velocity omega, world frame), coupled implicitly through resistance.

On one fluid mesh the force and torque are affine in the velocities, F = F0 + A v
(:meth:`fsi.fluid.stokes3d.Stokes3D.resistance`), and Newton-Euler's M dv/dt = F0 + A v
(M: the mass and the inertia tensor R I R^T) is integrated with the Bathe two-substep
scheme as in 2D (:mod:`fsi.particles.rigid`): the trapezoidal rule over dt/2, then
the three-point backward Euler, the velocities implicit, one mesh a step. F0 and A at
the substep times are extrapolated by the quadratic through the last three meshes
(:func:`fsi.particles.rigid.extrapolated`; linear on the second step). The first step has no
history to extrapolate from, so it is predicted with F0 and A held, meshed where it
lands, and taken again with F0 and A interpolated between the two meshes
(:meth:`RigidIntegrator3D.first_step`): two meshes once, then one a step.

On a model resistance whose free motion is Jeffery's (r = 2, p0 = [0.2, 0.9, 0.4],
80 steps a period) the axis is 0.18 deg off the closed form over half a period; with
a linear extrapolation from the last two meshes and a first step held, 0.91 deg
(``benchmarks/jeffery_3d_orbit.py --model 80 --axis 0.2 0.9 0.4``). What remains is
the Bathe quadrature's own dt^3/24 a step: second order. The quadratic through
equally spaced meshes carries their noise (a mesh's discretisation error, different
on each mesh) to t + dt with weights 1, -3, 3 (against -1, 2), 2 x larger.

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
from fsi.particles.rigid import (
    extrapolated,
    extrapolation_change,
    solve_prescribed,
    start_velocity,
)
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

    # how many meshes the extrapolation of F0 and A uses (a quadratic)
    HISTORY = 3

    def __init__(self, bodies: list[RigidBody3D]) -> None:
        self.bodies = bodies
        # (time, F0, A) of the last meshes, oldest first
        self.history: list[tuple[float, np.ndarray, np.ndarray]] = []
        # the mesh before the history's (the cubic's fourth, for the error estimate)
        self.older: tuple[float, np.ndarray, np.ndarray] | None = None
        # the last step's error indicators (the quadrature's, the extrapolation's) and
        # mean velocity, each (6N,) (:func:`fsi.simulation.step3d.step_error`,
        # :meth:`step`); after the first step, its change against its prediction's
        # (:meth:`first_step`)
        self.last_change: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        # whether :meth:`step` forms :attr:`last_change` (adaptive steps; a fixed-step
        # run skips its solves)
        self.estimating = False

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
        self.history = []
        self.older = None

    def first_step(self, F0: np.ndarray, A: np.ndarray, dt: float, t: float,
                   resistance: Callable[[], tuple[np.ndarray, np.ndarray]]) -> None:
        """The first step, from the free velocities: predicted with F0 and A held,
        ``resistance()`` called where it lands (F0 and A on a mesh there), and taken
        again with F0 and A interpolated between the two. The history keeps the mesh
        at t only: the predicted configuration is not the one reached.

        Its velocities are linear in time (two meshes), so the Bathe step's estimate
        would not see their curvature: :attr:`last_change` is the change from the
        prediction instead (centre, and rotation vector of R_1 R_pred^T), about
        dt^2 v'/2: first order, an overestimate that keeps an adaptive first step
        short (the quadrature's indicator added, for prescribed velocities)."""
        self.start(F0, A, t)
        saved = [b.checkpoint() for b in self.bodies]
        self.forget_history()
        try:
            self.step(F0, A, dt, t)
            predicted = [(b.x.copy(), b.R.copy()) for b in self.bodies]
            ahead = resistance()
        finally:  # where the predicted configuration cannot be meshed: back at t
            for b, state in zip(self.bodies, saved, strict=True):
                b.restore_checkpoint(state)
            self.forget_history()
        self.step(F0, A, dt, t, ahead)
        if self.estimating:
            assert self.last_change is not None
            shift = np.concatenate([
                np.concatenate([b.x - x, rotation3d.log(b.R @ R.T)])
                for b, (x, R) in zip(self.bodies, predicted, strict=True)])
            # the quadrature's indicator beside it (a prescribed motion's)
            self.last_change = (shift, self.last_change[0], self.last_change[2])

    def checkpoint(self) -> dict[str, Any]:
        return {"history": [(t, F0.copy(), A.copy()) for t, F0, A in self.history],
                "older": [] if self.older is None else
                [(self.older[0], self.older[1].copy(), self.older[2].copy())]}

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        self.history = [(float(t), np.array(F0), np.array(A))
                        for t, F0, A in state.get("history", [])]
        older = [(float(t), np.array(F0), np.array(A)) for t, F0, A in state.get("older", [])]
        self.older = older[0] if older else None

    def step(self, F0: np.ndarray, A: np.ndarray, dt: float, t: float = 0.0,
             ahead: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Advance every body from t by dt given F(v) = F0 + A v on the current
        configuration (the mesh at time t, added to the history); ``ahead``: F0 and A
        at t + dt, if known (interpolated then, :meth:`first_step`).

        :attr:`last_change`: e = dt/3 (v_0 + v_h + v_1) - dt/2 (v_0' + v_1), the step's
        change against the trapezoidal rule's on the free velocities at both ends
        (v_0' = -A^-1 F0 on this mesh), and (v_0' + v_1) / 2. It is dt/6 (2 v_h' - v_0'
        - v_1), about dt^3/24 times the velocity's second derivative, v_h' = v_0 + v_h -
        v_0' being the free velocity at the substep: an inertia-free body's v_0 is the
        last step's extrapolated v_1, and v_h moves by as much as v_0 misses v_0' (the
        trapezoid of the forces over the first substep is zero), so 2 v_h - v_0 - v_1
        would carry 3 times the meshes' noise and the extrapolation's error, which the
        step's own change, through v_0 + v_h, does not. Also the extrapolation's
        error: dt/3 (dv_h + dv_1), dv the free velocities' change from the quadratic's
        F0 and A to the cubic's through a fourth mesh (:attr:`older`), the quadratic's
        leading error (:meth:`_indicators`). Only while :attr:`estimating`; the
        estimate assumes inertia-free bodies (m/R far below dt), whose v_0 + v_h is
        free of v_0's offset."""
        full = [*self.history, (t, F0.copy(), A.copy())]
        self.older = full[-self.HISTORY - 1] if len(full) > self.HISTORY else self.older
        self.history = full[-self.HISTORY:]
        if ahead is not None:
            self.history.append((t + dt, *ahead))
        F0h, Ah = extrapolated(self.history, t + 0.5 * dt)
        F01, A1 = extrapolated(self.history, t + dt)
        if ahead is not None:
            self.history.pop()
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
        if self.estimating:
            start = start_velocity(M, A, F0, v0, self._given(t), dt)
            self.last_change = (*self._indicators(t, dt, start, v0, vh, v1, (F0h, Ah),
                                                  (F01, A1), ahead is None),
                                0.5 * (start + v1))

    def _indicators(self, t: float, dt: float, start: np.ndarray, v0: np.ndarray,
                    vh: np.ndarray, v1: np.ndarray, at_h: tuple[np.ndarray, np.ndarray],
                    at_1: tuple[np.ndarray, np.ndarray], extrapolated: bool
                    ) -> tuple[np.ndarray, np.ndarray]:
        """The step's error indicators (:meth:`step`): the quadrature's, and the
        extrapolation's from the polynomial one degree higher through :attr:`older`
        (before there is one, from the polynomial one degree lower, through all but
        the oldest mesh: the lower one's error, larger). ``start``: the free velocities
        at t (:func:`fsi.particles.rigid.start_velocity`)."""
        quadrature = dt / 3.0 * (v0 + vh) - dt / 6.0 * (3.0 * start + v1)
        off = np.zeros_like(v0)
        if not extrapolated or len(self.history) < 2:
            return quadrature, off
        if self.older is not None and len(self.history) == self.HISTORY:
            other = [self.older, *self.history]
        else:
            other = self.history[1:]
        return quadrature, extrapolation_change(other, t, dt, at_h, at_1, self._given)
