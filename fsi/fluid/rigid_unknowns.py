"""The rigid bodies' velocities as unknowns of the Stokes system, and their resistance
as the Schur complement of its factorisation.

On a rigid body's interface the fluid moves with the body, x_I = c_I + R V (R: the
unit rigid modes (U, V, Omega) about its centre at its loop points, c_I a velocity of
its own surface, zero but for a slip). With T = [I | R] mapping z = (y, V) to the
fluid's dofs, the Galerkin system on those fields is

    T^T K T z = T^T (b - K g)      (Dirichlet rows, the interface ones included: z = g),

whose rows for V read R^T (K x - b)_I = 0: no net force or torque on any body. Its
Schur complement onto the 3N unknowns V is S = R^T K_II R - R^T K_If K_ff^-1 K_fI R,
the fluid's resistance to the bodies' unit modes with its sign turned: the wrench on
the bodies is F(V) = F0 - S V (:mod:`fsi.particles.rigid`'s A = -S). MUMPS forms S as
the last, dense front of the one factorisation (ICNTL(19)), so the resistance costs
no solve per mode, where the mode solves' cost grows as N x dofs.

A solve of the system returns the bodies' force-free velocities V* (so F0 = S V*);
a second solve with S (V_t - V*) in the rows of V alone moves them to any V_t (the
Dirichlet problem of bodies moving at V_t, :meth:`RigidUnknowns.target_rhs`).
PETSc's MUMPS interface forms Schur complements on one rank only.
"""

from __future__ import annotations

from mpi4py import MPI

import numpy as np
from petsc4py import PETSc

from fsi.fluid.interface import InterfaceDofs
from fsi.runtime.linalg import mumps_schur


class RigidUnknowns:
    """T, the factorised T^T K T (Dirichlet rows eliminated) and its Schur complement S
    onto the rigid bodies' velocities, on one mesh."""

    def __init__(self, comm: MPI.Comm, K: PETSc.Mat, bc_rows: np.ndarray,
                 interfaces: list[InterfaceDofs], loops: list[np.ndarray],
                 centers: list[np.ndarray], prefix: str) -> None:
        """``K`` (n x n, one rank): the Stokes matrix, periodic ones reduced; ``bc_rows``
        its Dirichlet rows (walls, pressure pin, every interface); ``interfaces``,
        ``loops``, ``centers``: the rigid bodies', in the order of V."""
        if comm.size > 1:
            raise ValueError("the rigid bodies' Schur complement is formed on one rank")
        n = K.getSize()[0]
        self.n = n
        self.m = 3 * len(interfaces)
        rows, cols, vals = [], [], []
        for j, (itf, loop, c0) in enumerate(zip(interfaces, loops, centers, strict=True)):
            for c in range(2):
                d = loop[itf.point[c]] - c0
                dofs = itf.dofs[c].astype(np.int64)
                # x velocity: U - Omega (y - yc); y velocity: V + Omega (x - xc)
                rows += [dofs, dofs]
                cols += [np.full(len(dofs), 3 * j + c), np.full(len(dofs), 3 * j + 2)]
                vals += [np.ones(len(dofs)), -d[:, 1] if c == 0 else d[:, 0]]
        self.R_rows = np.concatenate(rows) if rows else np.zeros(0, np.int64)
        self.R_cols = np.concatenate(cols) if cols else np.zeros(0, np.int64)
        self.R_vals = np.concatenate(vals) if vals else np.zeros(0)
        # T = [I | R], row by row
        per_row = np.bincount(self.R_rows, minlength=n) + 1
        indptr = np.concatenate([[0], np.cumsum(per_row)]).astype(PETSc.IntType)
        t_cols = np.empty(indptr[-1], dtype=PETSc.IntType)
        t_vals = np.empty(indptr[-1])
        t_cols[indptr[:-1]] = np.arange(n)
        t_vals[indptr[:-1]] = 1.0
        order = np.lexsort((self.R_cols, self.R_rows))
        r_sorted = self.R_rows[order]
        first = np.searchsorted(r_sorted, r_sorted, side="left")
        slot = indptr[r_sorted] + 1 + (np.arange(len(order)) - first)
        t_cols[slot] = n + self.R_cols[order]
        t_vals[slot] = self.R_vals[order]
        T = PETSc.Mat().createAIJ(((n, n), (n + self.m, n + self.m)),
                                  csr=(indptr, t_cols, t_vals),  # type: ignore[arg-type]  # stubs: sequences
                                  comm=comm)  # type: ignore[arg-type]  # an mpi4py comm
        T.assemble()
        M = K.PtAP(T)
        T.destroy()
        M.zeroRowsColumns(bc_rows.astype(PETSc.IntType), 1.0)  # type: ignore[arg-type]  # stubs: sequences
        self.M = M
        schur = np.arange(n, n + self.m, dtype=PETSc.IntType)
        self.ksp, self.S = mumps_schur(comm, M, prefix, "Stokes with the rigid bodies' "
                                       "velocities", schur)
        self.vec = M.createVecLeft()

    def wrench_rows(self, residual: np.ndarray) -> np.ndarray:
        """R^T r (m,): the rows of V of the right-hand side T^T r."""
        return np.bincount(self.R_cols, weights=self.R_vals * residual[self.R_rows],
                           minlength=self.m)

    def expand(self, z: np.ndarray) -> np.ndarray:
        """y = z_y + R V for solutions z (n + m, k columns) -> (n, k)."""
        y = z[:self.n].copy()
        np.add.at(y, self.R_rows, self.R_vals[:, None] * z[self.n + self.R_cols])
        return y

    def target_rhs(self, v_free: np.ndarray, v_target: np.ndarray) -> np.ndarray:
        """The rows of V of the second solve, S (V_t - V*): zero elsewhere, it moves a
        solution with force-free bodies (V*) to one with the bodies at V_t."""
        return self.S @ (v_target - v_free)

    def destroy(self) -> None:
        for obj in (self.ksp, self.M, self.vec):
            obj.destroy()
