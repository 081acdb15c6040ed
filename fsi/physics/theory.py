"""Analytic references used by demos, figures and tests."""

from __future__ import annotations

import numpy as np


def jeffery_rate(aspect_ratio: float, shear_rate: float) -> float:
    """Jeffery frequency gamma / (r + 1/r): the orbit turns by pi in pi / rate."""
    r = aspect_ratio
    return shear_rate / (r + 1.0 / r)


def jeffery_half_period(aspect_ratio: float, shear_rate: float) -> float:
    """Time for an ellipse in simple shear to turn by pi: pi (r + 1/r) / gamma."""
    return np.pi / jeffery_rate(aspect_ratio, shear_rate)


def jeffery_angle(
    t: np.ndarray, aspect_ratio: float, shear_rate: float, angle0: float = 0.0
) -> np.ndarray:
    """Unwrapped long-axis angle of an ellipse in u = (shear_rate y, 0) (paper Eq. 1.1).

    The orbit is theta(t) = -atan(tan(w t + chi0) / r) with w = gamma / (r + 1/r),
    clockwise for gamma > 0; theta(0) = angle0 (radians, from +x, counter-clockwise).
    """
    r = aspect_ratio
    w = jeffery_rate(r, shear_rate)
    chi0 = np.arctan2(-r * np.sin(angle0), np.cos(angle0))
    chi = w * np.asarray(t, dtype=float) + chi0
    return _continued(chi, r) - _continued(np.asarray(chi0), r) + angle0


def _continued(chi: np.ndarray, r: float) -> np.ndarray:
    """-atan(tan(chi) / r), continued through its branch cuts (follows -chi)."""
    base = -np.arctan2(np.sin(chi), r * np.cos(chi))
    return base - np.pi * np.round((base + chi) / np.pi)


def circle_rate(shear_rate: float) -> float:
    """Angular velocity of a circle in simple shear u = (gamma y, 0): -gamma / 2."""
    return -0.5 * shear_rate


def jeffery_angular_velocity(angle: np.ndarray | float, aspect_ratio: float,
                             shear_rate: float) -> np.ndarray:
    """d theta / dt of an ellipse at long-axis angle ``angle`` [rad] in u = (shear_rate
    y, 0): -shear_rate (r^2 sin^2 + cos^2) / (r^2 + 1) (paper Eq. 1.1 differentiated)."""
    r, th = aspect_ratio, np.asarray(angle, dtype=float)
    return -shear_rate * (r**2 * np.sin(th) ** 2 + np.cos(th) ** 2) / (r**2 + 1.0)


def jeffery_period(aspect_ratio: float, shear_rate: float) -> float:
    """Period of Jeffery's orbits of a spheroid (or of an ellipse's double turn) in
    simple shear: 2 pi (r + 1/r) / gamma."""
    return 2.0 * np.pi / jeffery_rate(aspect_ratio, shear_rate)


def _jeffery_matrix(aspect_ratio: float, shear_rate: float) -> np.ndarray:
    """B = Omega + lambda E of u = (gamma y, 0, 0), lambda = (r^2 - 1) / (r^2 + 1):
    Jeffery's equation is dp/dt = B p - (p . B p) p."""
    r = aspect_ratio
    lam = (r * r - 1.0) / (r * r + 1.0)
    g = 0.5 * shear_rate
    return np.array([[0.0, g * (1.0 + lam), 0.0], [-g * (1.0 - lam), 0.0, 0.0],
                     [0.0, 0.0, 0.0]])


def jeffery_axis_rate(p: np.ndarray, aspect_ratio: float, shear_rate: float) -> np.ndarray:
    """dp/dt of a spheroid's unit symmetry axis p (3,) in u = (gamma y, 0, 0) (Jeffery
    1922): B p - (p . B p) p."""
    B = _jeffery_matrix(aspect_ratio, shear_rate)
    Bp = B @ p
    return Bp - float(p @ Bp) * p


def jeffery_spin(p: np.ndarray, aspect_ratio: float, shear_rate: float) -> np.ndarray:
    """Angular velocity (3,) of a spheroid with axis p in u = (gamma y, 0, 0): half the
    vorticity, (0, 0, -gamma/2), plus lambda p x (E p)."""
    r = aspect_ratio
    lam = (r * r - 1.0) / (r * r + 1.0)
    E = 0.5 * shear_rate * np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    return np.array([0.0, 0.0, -0.5 * shear_rate]) + lam * np.cross(p, E @ p)


def jeffery_axis(t: np.ndarray, p0: np.ndarray, aspect_ratio: float,
                 shear_rate: float) -> np.ndarray:
    """The axis p(t) (len(t), 3) on Jeffery's orbit through p0: q / |q| where q solves
    the linear dq/dt = B q (whose normalised solutions solve Jeffery's equation), in
    closed form: (q_x, q_y) turn on an ellipse at w = gamma / (r + 1/r), q_z fixed."""
    B = _jeffery_matrix(aspect_ratio, shear_rate)
    a, b = B[0, 1], -B[1, 0]
    w = np.sqrt(a * b)
    t = np.asarray(t, dtype=float)
    c, s = np.cos(w * t), np.sin(w * t)
    p0 = np.asarray(p0, dtype=float) / np.linalg.norm(p0)
    q = np.column_stack([p0[0] * c + a / w * p0[1] * s, p0[1] * c - b / w * p0[0] * s,
                         np.full_like(t, p0[2])])
    return q / np.linalg.norm(q, axis=1)[:, None]


def orbit_constant(p: np.ndarray, aspect_ratio: float) -> np.ndarray:
    """Jeffery's orbit constant C of axes p (n, 3) in u = (gamma y, 0, 0) (vorticity
    along z): tan(theta) = C r / sqrt(r^2 cos^2 phi + sin^2 phi) with theta from the
    vorticity axis and phi from the gradient axis, i.e. C = sqrt(p_x^2 / r^2 + p_y^2)
    / |p_z|: 0 when log-rolling, infinite when tumbling in the flow-gradient plane."""
    p = np.atleast_2d(np.asarray(p, dtype=float))
    r = aspect_ratio
    with np.errstate(divide="ignore"):
        return np.sqrt(p[:, 0] ** 2 / r**2 + p[:, 1] ** 2) / np.abs(p[:, 2])
