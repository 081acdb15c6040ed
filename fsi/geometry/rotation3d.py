"""Rotations in three dimensions, numpy only: the rotation group SO(3) through its
exponential map (Rodrigues' formula) and logarithm, and the velocity of a rigid motion.

A rotation is a 3 x 3 orthogonal matrix R (det +1) taking body-frame vectors to the
world frame; a rotation vector theta (its direction the axis, its length the angle in
radians) is the exponential coordinate, R = exp(hat(theta)). An angular velocity omega
(world frame) turns R at dR/dt = hat(omega) R.
"""

from __future__ import annotations

import numpy as np


def hat(w: np.ndarray) -> np.ndarray:
    """The skew matrix of w (3,): hat(w) v = w x v."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def exp(theta: np.ndarray) -> np.ndarray:
    """exp(hat(theta)) (Rodrigues' formula), exact to round-off at every angle."""
    angle = float(np.linalg.norm(theta))
    K = hat(theta)
    if angle < 1e-6:  # the series, to angle^4
        return np.eye(3) + (1.0 - angle**2 / 6.0) * K + (0.5 - angle**2 / 24.0) * (K @ K)
    return (np.eye(3) + np.sin(angle) / angle * K
            + (1.0 - np.cos(angle)) / angle**2 * (K @ K))


def log(R: np.ndarray) -> np.ndarray:
    """The rotation vector theta (|theta| <= pi) with exp(hat(theta)) = R, accurate at
    every angle: the angle from atan2(|v| / 2, (tr R - 1) / 2), v the axial vector of R's
    antisymmetric part, and near a half turn the axis from its symmetric part."""
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = 0.5 * float(np.linalg.norm(v))
    c = 0.5 * (float(np.trace(R)) - 1.0)
    angle = float(np.arctan2(s, c))
    if angle < 1e-6:
        return 0.5 * (1.0 + angle**2 / 6.0) * v
    if np.pi - angle > 1e-3:
        return angle / (2.0 * s) * v
    # near a half turn: (R + R^T)/2 = cos I + (1 - cos) a a^T gives the axis, v its sign
    B = 0.5 * (R + R.T) - c * np.eye(3)
    k = int(np.argmax(np.diag(B)))
    a = B[:, k] / np.sqrt(max(B[k, k], 1e-300))
    a /= np.linalg.norm(a)
    if a @ v < 0.0:
        a = -a
    return angle * a


def orthonormalize(R: np.ndarray) -> np.ndarray:
    """The rotation nearest R (polar decomposition): removes round-off drift."""
    U, _, Vt = np.linalg.svd(R)
    Q = U @ Vt
    if np.linalg.det(Q) < 0.0:
        U[:, -1] *= -1.0
        Q = U @ Vt
    return Q


def aligning(axis: np.ndarray) -> np.ndarray:
    """The rotation taking +x to the unit vector ``axis`` by the shortest turn (about
    x cross axis; a half turn about z for -x)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    ex = np.array([1.0, 0.0, 0.0])
    s = np.cross(ex, a)
    sn, c = float(np.linalg.norm(s)), float(ex @ a)
    if sn < 1e-14:
        return np.eye(3) if c > 0.0 else exp(np.array([0.0, 0.0, np.pi]))
    return exp(s / sn * np.arctan2(sn, c))


def rigid_velocity(mode: np.ndarray, points: np.ndarray, center: np.ndarray) -> np.ndarray:
    """Velocity (n, 3) at ``points`` (n, 3) of the rigid motion ``mode`` = (V, omega)
    (6,) about ``center``: V + omega x (x - c)."""
    return mode[:3] + np.cross(mode[3:], points - center)
