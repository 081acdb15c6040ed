"""A free solid's rigid modes and the mass damping relative to their fit (Eq. 3.14).

For a free solid the mass part of the Rayleigh damping acts on the velocity relative to
its rigid fit, ``alpha M (I - P) v`` with ``P = Phi (Phi^T M Phi)^-1 Phi^T M`` the
M-orthogonal projection onto the rigid modes Phi (two translations, the rotation about
the centroid) at the current configuration. The form holds alpha M v; this module
gives the nonlocal rest, -alpha M P v, and its derivative, rank 3 but for one local
term (``gyro``, in the Jacobian form).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
from petsc4py import PETSc

from fsi.geometry.kinematics import perp_interleaved, rigid_modes


@dataclass(frozen=True)
class RigidFit:
    """The rigid modes of a free solid at a configuration x = X + u: ``Phi`` (n, 3) the
    translations e_x, e_y and the rotation J (x - c) about the mass centroid c (J turns
    each node's vector by +90 degrees), ``MPhi`` = M Phi and ``G`` the diagonal of
    Phi^T M Phi (m, m, I: the modes are M-orthogonal about the centroid)."""

    Phi: np.ndarray
    MPhi: np.ndarray
    G: np.ndarray

    def rates(self, v: np.ndarray) -> np.ndarray:
        """(U, V, Omega) of the M-weighted rigid fit of the velocity v: G^-1 Phi^T M v."""
        return (self.MPhi.T @ v) / self.G


class RigidModes:
    """The consistent mass M of a solid on one process with its reference dof
    coordinates X (interleaved): products M a, the mass, and rigid fits."""

    def __init__(self, M: PETSc.Mat, X: np.ndarray) -> None:
        self.M = M
        self._Mx, self._Mb = cast(tuple[PETSc.Vec, PETSc.Vec], M.createVecs())
        self.X = X
        ones = np.zeros((2, X.size))
        ones[0, 0::2] = ones[1, 1::2] = 1.0
        self._Me = np.column_stack([self.mult(e) for e in ones])  # M e_x, M e_y
        self.mass = float(ones[0] @ self._Me[:, 0])

    def mult(self, a: np.ndarray) -> np.ndarray:
        """M a for a dof array (the solid on one process)."""
        self._Mb.array[:] = a
        self.M.mult(self._Mb, self._Mx)
        return self._Mx.array.copy()

    def fit(self, u: np.ndarray) -> RigidFit:
        """The rigid modes at the configuration X + u (:class:`RigidFit`)."""
        x = self.X + u
        Mx = self.mult(x)
        c = (self._Me.T @ x) / self.mass
        d = x.copy()
        d[0::2] -= c[0]
        d[1::2] -= c[1]
        Md = Mx - self._Me @ c
        Phi = rigid_modes(x.reshape(-1, 2), c)
        MPhi = np.column_stack([self._Me, perp_interleaved(Md)])
        return RigidFit(Phi, MPhi, np.array([self.mass, self.mass, float(d @ Md)]))

    def destroy(self) -> None:
        for obj in (self._Mx, self._Mb):
            obj.destroy()


@dataclass(frozen=True)
class FitDamping:
    """The nonlocal part of a free solid's mass damping at coefficient alpha."""

    modes: RigidModes
    alpha: float

    def force(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """-alpha M P v = -alpha M Phi G^-1 Phi^T M v (the form holds alpha M v): the
        damping of the rigid fit taken back out."""
        fit = self.modes.fit(u)
        return -self.alpha * (fit.MPhi @ fit.rates(v))

    def jacobian(self, u: np.ndarray, v: np.ndarray, dvdu: float
                 ) -> tuple[np.ndarray, np.ndarray, float]:
        """The derivative of -alpha M P(u) v(u), v = dvdu u + v_known, as -U V^T + gyro M J.

        With w = (I - P) v, Omega the fit's rotation rate and dPhi = (0, 0, J du) (the
        centroid drops out: span(Phi) does not depend on it),
        d(P v) = P dv + (I - P) dPhi G^-1 Phi^T M v + Phi G^-1 dPhi^T M w, so
        U = alpha M Phi, V^T = G^-1 (dvdu (M Phi)^T + Omega (J M Phi)^T - e_3 (J M w)^T)
        and gyro = -alpha Omega (the local term, in the Jacobian form)."""
        fit = self.modes.fit(u)
        alpha = self.alpha
        q = fit.rates(v)
        Mw = self.modes.mult(v) - fit.MPhi @ q
        Vt = dvdu * fit.MPhi.T + q[2] * perp_interleaved(fit.MPhi).T
        Vt[2] -= perp_interleaved(Mw)
        return alpha * fit.MPhi, Vt / fit.G[:, None], -alpha * float(q[2])
