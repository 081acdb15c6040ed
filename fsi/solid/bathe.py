"""The Bathe (2007) two-substep integrator (paper Eq. 3.15), independent of the FEM.

Each substep solves its equation of motion for the displacement u at the substep's end
with velocity ``B0 u + v_known`` and acceleration ``A0 u + a_known``:

  substep 1 (trapezoidal, dt/2): v_h = 4 (u_h - u_n)/dt - v_n, a_h = 4 (v_h - v_n)/dt - a_n
  substep 2 (3-point backward):  v_1 = (u_n - 4 u_h + 3 u_1)/dt, a_1 = (v_n - 4 v_h + 3 v_1)/dt

The functions take and return numpy arrays (or floats), so a one-degree-of-freedom
oscillator (T = float) and the solid's dof vectors step through the same arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Substep:
    """One substep's constants and known fields: its velocity is B0 u + v_known and its
    acceleration A0 u + a_known in the unknown end displacement u."""

    A0: float
    B0: float
    v_known: np.ndarray
    a_known: np.ndarray


def first_constants(dt: float) -> tuple[float, float]:
    """(A0, B0) of the first substep (trapezoidal over dt/2): 16/dt^2, 4/dt."""
    return 16.0 / dt**2, 4.0 / dt


def second_constants(dt: float) -> tuple[float, float]:
    """(A0, B0) of the second substep (three-point backward Euler): 9/dt^2, 3/dt."""
    return 9.0 / dt**2, 3.0 / dt


def first_substep[T: (float, np.ndarray)](dt: float, un: T, vn: T, an: T) -> Substep:
    """Substep 1 from the step's start state (u_n, v_n, a_n)."""
    A0, B0 = first_constants(dt)
    v_known = -4.0 / dt * un - vn
    a_known = -16.0 / dt**2 * un - 8.0 / dt * vn - an
    return Substep(A0, B0, np.asarray(v_known), np.asarray(a_known))


def half_velocity[T: (float, np.ndarray)](dt: float, un: T, vn: T, uh: T) -> T:
    """v_h at t + dt/2 from the first substep's solution u_h."""
    return 4.0 / dt * (uh - un) - vn


def second_substep[T: (float, np.ndarray)](dt: float, un: T, vn: T, uh: T, vh: T
                                       ) -> Substep:
    """Substep 2 from the step's start (u_n, v_n) and the half step (u_h, v_h)."""
    A0, B0 = second_constants(dt)
    v_known = (un - 4.0 * uh) / dt
    a_known = (vn - 4.0 * vh) / dt + 3.0 / dt * v_known
    return Substep(A0, B0, np.asarray(v_known), np.asarray(a_known))


def end_rates[T: (float, np.ndarray)](dt: float, un: T, vn: T, uh: T, vh: T, u1: T
                                  ) -> tuple[T, T]:
    """(v_1, a_1) at t + dt from the second substep's solution u_1."""
    v1 = (un - 4.0 * uh + 3.0 * u1) / dt
    a1 = (vn - 4.0 * vh + 3.0 * v1) / dt
    return v1, a1
