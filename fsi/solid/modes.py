"""The free solid's elastic natural modes at its reference state (SLEPc)."""

from __future__ import annotations

from collections.abc import Callable

from mpi4py import MPI

import dolfinx
import dolfinx.fem.petsc
import numpy as np
from petsc4py import PETSc

from fsi.solid.forms import SolidForms


def natural_modes(forms: SolidForms, M: PETSc.Mat, mult: Callable[[np.ndarray], np.ndarray],
                  scale: float, prefix: str) -> list[tuple[float, np.ndarray]]:
    """The lowest elastic natural frequencies [rad/s] with their mode shapes (dof
    arrays, M-normalised by ``mult``, M a) at the reference state, lowest first
    (SLEPc shift-invert, options ``eps_``, ``st_`` under ``prefix``; eigenvalues
    below 1e-6 ``scale`` [1/s^2], the rigid modes, skipped). The forms are left
    static (inertia off, A0 = B0 = 0) at u = 0."""
    from slepc4py import SLEPc

    forms.inertia_on.value = np.asarray(0.0)
    forms.A0.value = forms.B0.value = np.asarray(0.0)
    forms.uk.x.array[:] = 0.0
    K = dolfinx.fem.petsc.assemble_matrix(forms.J)
    K.assemble()
    eps = SLEPc.EPS().create(MPI.COMM_SELF)
    eps.setOptionsPrefix(prefix)
    eps.setOperators(K, M)
    eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
    eps.setTarget(-1e-3 * scale)
    eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_MAGNITUDE)
    eps.setFromOptions()
    eps.solve()
    vec = K.createVecRight()
    pairs = []
    for i in range(eps.getConverged()):
        lam = eps.getEigenpair(i, vec).real
        if lam > 1e-6 * scale:
            phi = vec.array.copy()
            pairs.append((float(np.sqrt(lam)), phi / np.sqrt(phi @ mult(phi))))
    for obj in (vec, K, eps):
        obj.destroy()
    return sorted(pairs, key=lambda pair: pair[0])
