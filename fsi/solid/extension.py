"""A boundary move carried into the body: the Newton start of a prescribed-motion substep."""

from __future__ import annotations

from mpi4py import MPI

import dolfinx
import dolfinx.fem.petsc
import numpy as np
from petsc4py import PETSc

from fsi.runtime.linalg import check, mumps_lu
from fsi.solid.forms import SolidForms


class Extension:
    """Fields with given values at some nodes, extended into the body by the material's
    tangent stiffness (linear elasticity) at a displacement u. The stiffness and its
    factorisation serve all calls for the same nodes until :meth:`renew` (a new step:
    all coupling iterations and both substeps of a step share them)."""

    def __init__(self, forms: SolidForms, bcs: list, comm: MPI.Comm, prefix: str) -> None:
        self.forms = forms
        self.bcs = bcs  # the solid's own (clamp) conditions
        self.comm = comm
        self.prefix = prefix
        self._g = dolfinx.fem.Function(forms.uk.function_space)  # boundary values
        self._K = dolfinx.fem.petsc.create_matrix(forms.K)
        self._ksp: PETSc.KSP | None = None
        self._nodes: np.ndarray | None = None  # _K is for these nodes, this step
        self._bcs: list = []

    def renew(self) -> None:
        """Assemble and factorise the stiffness anew at the next call."""
        self._nodes = None

    def __call__(self, u: np.ndarray, nodes: np.ndarray, values: np.ndarray) -> np.ndarray:
        """The field with ``values`` (n, 2) at ``nodes``, extended by the stiffness at u
        (touches nothing of the forms but the unknown, which every solve sets first)."""
        self.forms.uk.x.array[:] = u
        g = self._g
        g.x.array[:] = 0.0
        g.x.array.reshape(-1, 2)[nodes] = values
        A = self._K
        if self._nodes is None or not np.array_equal(self._nodes, nodes):
            self._bcs = self.bcs + [dolfinx.fem.dirichletbc(g, nodes.astype(np.int32))]
            A.zeroEntries()
            # the stubs see only the singledispatch base signature assemble_matrix(form, bcs)
            dolfinx.fem.petsc.assemble_matrix(A, self.forms.K, bcs=self._bcs)  # type: ignore[misc, arg-type]
            A.assemble()
            self._nodes = nodes.copy()
        bcs = self._bcs
        b = A.createVecLeft()
        dolfinx.fem.petsc.apply_lifting(b, [self.forms.K], [bcs])
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type]  # stubs: modes are int
        dolfinx.fem.petsc.set_bc(b, bcs)
        x = A.createVecRight()
        if self._ksp is None:
            self._ksp = mumps_lu(self.comm, A, self.prefix + "extend_", "solid extension")
        self._ksp.solve(b, x)  # refactorises only if A was reassembled
        check(self._ksp, "solid extension solve")
        out = x.array.copy()
        for obj in (b, x):
            obj.destroy()
        return out

    def destroy(self) -> None:
        for obj in (self._K, self._ksp):
            if obj is not None:
                obj.destroy()
