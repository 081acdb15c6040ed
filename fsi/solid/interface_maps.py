"""The free solid's linear answer to loads on a set of dofs: its interface maps.

:func:`response` condenses (M + tau^2 K)^-1 onto the dofs; :func:`substep_impedances`
gives the Bathe step's Dirichlet-to-Neumann maps there (Eq. 3.15). Both solve for the
unit columns of the dofs with MUMPS (options ``mass_``) and leave the forms' constants
as they found them but for the unknown, set to the current displacement.
"""

from __future__ import annotations

from mpi4py import MPI

import dolfinx
import dolfinx.fem.petsc
import numpy as np
from petsc4py import PETSc

from fsi.runtime.linalg import check, mumps_lu
from fsi.solid import bathe
from fsi.solid.forms import SolidForms


def units(comm: MPI.Comm, n: int, dofs: np.ndarray) -> PETSc.Mat:
    """E (dense, n x len(dofs)): the unit columns of ``dofs``."""
    E = PETSc.Mat().createDense((n, len(dofs)), comm=comm)  # type: ignore[arg-type]  # an mpi4py comm
    E.setUp()
    E.getDenseArray()[dofs, np.arange(len(dofs))] = 1.0
    E.assemble()
    return E


def solve_units(comm: MPI.Comm, A: PETSc.Mat, dofs: np.ndarray, prefix: str, what: str
                ) -> PETSc.Mat:
    """A^-1 E (dense, n x len(dofs)), E the unit columns of ``dofs``."""
    ksp = mumps_lu(comm, A, prefix + "mass_", what)
    E = units(comm, A.getSize()[0], dofs)
    Z = E.duplicate()
    ksp.matSolve(E, Z)
    check(ksp, what + " solve")
    for obj in (ksp, E):
        obj.destroy()
    return Z


def response(forms: SolidForms, M: PETSc.Mat, u: np.ndarray, dofs: np.ndarray, tau: float,
             comm: MPI.Comm, prefix: str) -> tuple[np.ndarray, np.ndarray]:
    """How the free solid at displacement ``u`` answers unit loads on ``dofs`` held over
    a time ~tau: Z = (M + tau^2 K)^-1 E (E the unit columns of ``dofs``, K the
    material's tangent at u, no damping); returns the mass and stiffness of those
    fields, Z^T M Z and Z^T K Z (dense, symmetric). Their sum Z^T M Z + tau^2 Z^T K Z is
    the block of (M + tau^2 K)^-1 on ``dofs``: the inverse of M + tau^2 K condensed onto
    them. tau = 0: the mass the dofs move at once; tau = dt/4: Bathe's first substep
    operator 16/dt^2 M + K over 16/dt^2."""
    forms.uk.x.array[:] = u
    K = dolfinx.fem.petsc.assemble_matrix(forms.K)  # a free solid: no clamp
    K.assemble()
    A = K.duplicate(copy=True)
    A.scale(tau**2)
    A.axpy(1.0, M)
    Z = solve_units(comm, A, dofs, prefix, "solid response")
    z = Z.getDenseArray().copy()
    out = []
    for op in (M, K):
        W = op.matMult(Z)
        w = z.T @ W.getDenseArray()
        W.destroy()
        out.append(0.5 * (w + w.T))
    for obj in (K, A, Z):
        obj.destroy()
    return out[0], out[1]


def substep_impedances(forms: SolidForms, u: np.ndarray, v: np.ndarray, dofs: np.ndarray,
                       dt: float, comm: MPI.Comm, prefix: str
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Bathe step's Dirichlet-to-Neumann maps on ``dofs`` (the rest of the solid
    free), linearised at the state (u, v): the substep reactions' answer to the substep
    velocities there, dr_h = Z_hh dv_h, dr_1 = Z_1h dv_h + Z_11 dv_1 (Eq. 3.15; the
    rigid-fit damping's rank-3 part left out). With J_i = A_i M + B_i C + K the
    substeps' Jacobians, S_i their Schur complements on ``dofs``, P_i = J_i^-1 E:
    Z_hh = (dt/4) S_h, Z_11 = (dt/3) S_1 (du_1 = dt/3 (dv_1 + dv_h) there), and
    Z_1h = Z_11 + S_1 (J_1^-1 D T_h)_dofs, T_h = (dt/4) P_h S_h the half-step field of
    a unit dv_h, D = -28/dt^2 M - 4/dt C the second substep's residual's derivative
    in u_h through its known fields. Dense; the forms' constants and work fields are
    restored."""
    f = forms
    kept = (f.A0.value.copy(), f.B0.value.copy(), f.inertia_on.value.copy(),
            f.uk.x.array.copy(), f.v_known.x.array.copy())
    f.inertia_on.value = np.asarray(1.0)
    f.uk.x.array[:] = u

    def jacobian(A0: float, B0: float) -> PETSc.Mat:
        # the form's velocity B0 u + v_known is v_n at u = u_n
        f.A0.value, f.B0.value = np.asarray(A0), np.asarray(B0)
        f.v_known.x.array[:] = v - B0 * u
        J = dolfinx.fem.petsc.assemble_matrix(f.J)  # a free solid: no clamp
        J.assemble()
        return J

    Jh, J1 = jacobian(*bathe.first_constants(dt)), jacobian(*bathe.second_constants(dt))
    # J is affine in (A0, B0), so D = -28/dt^2 M - 4/dt C = 4 (J_1 - J_h)
    D = J1.duplicate(copy=True)
    D.axpy(-1.0, Jh)
    D.scale(4.0)
    f.A0.value, f.B0.value, f.inertia_on.value = kept[:3]
    f.uk.x.array[:], f.v_known.x.array[:] = kept[3], kept[4]
    Ph = solve_units(comm, Jh, dofs, prefix, "solid impedance")
    Sh = np.linalg.inv(Ph.getDenseArray()[dofs])
    Th = Ph.copy()
    Th.getDenseArray()[:] = 0.25 * dt * (Ph.getDenseArray() @ Sh)
    DT = D.matMult(Th)
    ksp = mumps_lu(comm, J1, prefix + "mass_", "solid impedance")
    P1, Q = DT.duplicate(), DT.duplicate()
    E = units(comm, J1.getSize()[0], dofs)
    ksp.matSolve(E, P1)
    ksp.matSolve(DT, Q)
    check(ksp, "solid impedance solve")
    S1 = np.linalg.inv(P1.getDenseArray()[dofs])
    Z11 = dt / 3.0 * S1
    Z1h = Z11 + S1 @ Q.getDenseArray()[dofs]
    for obj in (ksp, Jh, J1, D, Ph, Th, DT, P1, Q, E):
        obj.destroy()
    return 0.25 * dt * Sh, Z1h, Z11
