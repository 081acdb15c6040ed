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
