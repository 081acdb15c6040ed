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
        M = self._augmented(comm, K)
        M.zeroRowsColumns(bc_rows.astype(PETSc.IntType), 1.0)  # type: ignore[arg-type]  # stubs: sequences
        self.M = M
        schur = np.arange(n, n + self.m, dtype=PETSc.IntType)
        try:
            self.ksp, self.S = mumps_schur(comm, M, prefix, "Stokes with the rigid "
                                           "bodies' velocities", schur)
        except Exception:
            M.destroy()
            raise
        self.vec = M.createVecLeft()

    def _augmented(self, comm: MPI.Comm, K: PETSc.Mat) -> PETSc.Mat:
        """T^T K T, T = [I | R], as K bordered by R's rows and columns: K's rows and
        columns at the bodies' dofs, times R, summed by PETSc's COO assembly, added
        to K widened by m empty rows and columns (as PtAP gives it, at a third of
        its cost)."""
        n, m = self.n, self.m
        dofs = np.unique(self.R_rows)
        where = np.searchsorted(dofs, self.R_rows)  # each entry of R: its row in ``dofs``
        rows_is = PETSc.IS().createGeneral(dofs.astype(PETSc.IntType),  # type: ignore[arg-type]  # stubs: sequences
                                           comm=comm)  # type: ignore[arg-type]  # an mpi4py comm
        all_is = PETSc.IS().createStride(n, 0, 1, comm=comm)  # type: ignore[arg-type]  # an mpi4py comm
        K_rows = K.createSubMatrix(rows_is, all_is)
        K_cols = K.createSubMatrix(all_is, rows_is)
        K_colsT = K_cols.transpose()
        rows_is.destroy()
        all_is.destroy()

        def expand(csr: tuple[np.ndarray, np.ndarray, np.ndarray]
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            """(entry of R, column, value) of every nonzero of the rows ``where``."""
            ia, ja, a = csr
            lens = (ia[where + 1] - ia[where]).astype(np.int64)
            e = np.repeat(np.arange(len(where)), lens)
            k = np.repeat(ia[where].astype(np.int64) - np.cumsum(lens) + lens, lens)
            k += np.arange(len(e))
            return e, ja[k].astype(np.int64), a[k]

        # rows of V: R^T K (row d of K times R's entry at d); columns: K R
        e, col, a = expand(K_rows.getValuesCSR())
        v_rows = (n + self.R_cols[e], col, self.R_vals[e] * a)
        e2, row2, a2 = expand(K_colsT.getValuesCSR())
        v_cols = (row2, n + self.R_cols[e2], self.R_vals[e2] * a2)
        # the corner R^T K R: the rows of V at the bodies' dofs, times R there
        order = np.argsort(self.R_rows, kind="stable")
        by_dof = self.R_rows[order]
        lo = np.searchsorted(by_dof, col, side="left")
        hi = np.searchsorted(by_dof, col, side="right")
        cnt = hi - lo
        i = np.repeat(np.arange(len(col)), cnt)
        f = order[np.repeat(lo - np.cumsum(cnt) + cnt, cnt) + np.arange(len(i))]
        corner = (v_rows[0][i], n + self.R_cols[f], v_rows[2][i] * self.R_vals[f])
        r, c, v = (np.concatenate(x) for x in zip(v_rows, v_cols, corner, strict=True))
        for mat in (K_rows, K_cols, K_colsT):
            mat.destroy()
        size = ((n + m, n + m), (n + m, n + m))
        E = PETSc.Mat().createAIJ(size, comm=comm)  # type: ignore[arg-type]  # an mpi4py comm
        E.setPreallocationCOO(r.astype(PETSc.IntType), c.astype(PETSc.IntType))  # type: ignore[arg-type]  # stubs: sequences
        E.setValuesCOO(v, addv=PETSc.InsertMode.ADD_VALUES)  # type: ignore[arg-type]  # stubs: modes are int
        E.assemble()
        ia, ja, a = K.getValuesCSR()
        ia = np.concatenate([ia, np.full(m, ia[-1], dtype=ia.dtype)])
        M = PETSc.Mat().createAIJ(size, csr=(ia, ja, a),  # type: ignore[arg-type]  # stubs: sequences
                                  comm=comm)  # type: ignore[arg-type]  # an mpi4py comm
        M.assemble()
        M.axpy(1.0, E, structure=PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)  # type: ignore[arg-type]  # stubs: int
        E.destroy()
        return M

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
