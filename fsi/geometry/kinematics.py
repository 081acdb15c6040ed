"""Planar rigid-body kinematics, written once: the rotation matrix, the perpendicular,
the velocity field of a rigid motion, the rigid-mode matrix, rigid fits of a velocity
field (equal weights or an inner product such as the mass matrix's) and the Procrustes
turn between two point sets, and the resultant (force and torque) of nodal forces.

Points are (n, 2) arrays; an *interleaved* array holds x and y per node, (2n, ...).
A rigid motion is ``(U, V, Omega)``: a translation and an angular velocity about a
centre, with velocity ``(U - Omega d_y, V + Omega d_x)`` at offset ``d``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: an inner product of two (n, 2) fields, e.g. int rho f . g with the consistent mass
Inner = Callable[[np.ndarray, np.ndarray], float]
#: a weighted mean of an (n, 2) field, (2,)
Mean = Callable[[np.ndarray], np.ndarray]


def rotation(angle: float) -> np.ndarray:
    """R(angle) (2, 2), counter-clockwise: ``points @ rotation(a).T`` turns rows by a."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def perp(a: np.ndarray) -> np.ndarray:
    """J a: every row of ``a`` (n, 2) turned by +90 degrees, (-a_y, a_x)."""
    return np.column_stack([-a[:, 1], a[:, 0]])


def perp_interleaved(a: np.ndarray) -> np.ndarray:
    """J a for an interleaved array ``a`` (2n, ...): every node's vector turned by +90
    degrees, column by column."""
    out = np.empty_like(a)
    out[0::2], out[1::2] = -a[1::2], a[0::2]
    return out


def rigid_velocity(mode: np.ndarray, points: np.ndarray, center: np.ndarray) -> np.ndarray:
    """Velocity (n, 2) at ``points`` of the rigid motion (U, V, Omega) about ``center``."""
    d = points - center
    return np.column_stack([mode[0] - mode[2] * d[:, 1], mode[1] + mode[2] * d[:, 0]])


def rigid_modes(points: np.ndarray, center: np.ndarray) -> np.ndarray:
    """(2n, 3): the interleaved velocities at ``points`` of the unit rigid modes
    (U, V, Omega) about ``center`` (columns e_x, e_y, J (x - c))."""
    d = points - center
    phi = np.zeros((2 * len(points), 3))
    phi[0::2, 0] = 1.0
    phi[1::2, 1] = 1.0
    phi[0::2, 2] = -d[:, 1]
    phi[1::2, 2] = d[:, 0]
    return phi


def rigid_fit(d: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float]:
    """(U, Omega): the least-squares rigid velocity of ``v`` at offsets ``d`` from the
    points' centroid (equal weights)."""
    U = v.mean(axis=0)
    w = float(np.sum(d[:, 0] * v[:, 1] - d[:, 1] * v[:, 0]) / np.sum(d * d))
    return U, w


def weighted_rigid_fit(x: np.ndarray, v: np.ndarray, inner: Inner, mean: Mean
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The rigid fit of the field ``v`` on the body at ``x`` under a weighted inner
    product (``mean`` its mean): the centroid c, the offsets d = x - c, the
    translation U = mean(v) and Omega = <J d, v - U> / <d, d>."""
    c = mean(x)
    d = x - c
    U = mean(v)
    omega = inner(perp(d), v - U) / inner(d, d)
    return c, d, U, omega


def procrustes(d0: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, float]:
    """Centroid and turn of the best rigid fit (equal weights) of the points ``x`` to the
    offsets ``d0`` about their centroid."""
    c = x.mean(axis=0)
    d = x - c
    return c, float(np.arctan2(np.sum(d0[:, 0] * d[:, 1] - d0[:, 1] * d[:, 0]),
                               np.sum(d0 * d)))


def weighted_turn(d0: np.ndarray, d: np.ndarray, inner: Inner) -> float:
    """The Procrustes turn from offsets ``d0`` to offsets ``d`` (both about their
    centroids) under a weighted inner product: atan2(<J d0, d>, <d0, d>)."""
    return float(np.arctan2(inner(perp(d0), d), inner(d0, d)))


def turned_operator(Z: np.ndarray, angle: float) -> np.ndarray:
    """A loop operator (2n x 2n, x and y per node) of a body turned by ``angle``:
    R Z R^T with R the rotation on every node (an objective map turns with the body)."""
    if angle == 0.0:
        return Z
    c, s = np.cos(angle), np.sin(angle)
    n = Z.shape[0] // 2
    Zr = Z.reshape(n, 2, n, 2)
    R = np.array([[c, -s], [s, c]])
    return np.einsum("ia,manb,jb->minj", R, Zr, R).reshape(Z.shape)


def total_force_torque(forces: np.ndarray, points: np.ndarray, center: np.ndarray
                       ) -> tuple[np.ndarray, float]:
    """Net force (2,) and torque about ``center`` of nodal forces (n, 2) at ``points``."""
    d = points - center
    return forces.sum(axis=0), float(np.sum(d[:, 0] * forces[:, 1] - d[:, 1] * forces[:, 0]))


def wrench(forces: np.ndarray, points: np.ndarray, center: np.ndarray) -> np.ndarray:
    """(Fx, Fy, torque about ``center``) of nodal forces (n, 2) at ``points``."""
    F, T = total_force_torque(forces, points, center)
    return np.array([F[0], F[1], T])
