"""Direct solves with MUMPS: factorise once, check KSP and INFOG(1) every time."""

from __future__ import annotations

from mpi4py import MPI

from petsc4py import PETSc


class SolverError(RuntimeError):
    """A linear or nonlinear solve failed."""


class SolverAborted(SolverError):
    """A solve stopped on request (a wall-clock limit, a signal), not a failure."""


def mumps_lu(comm: MPI.Comm, A: PETSc.Mat, prefix: str, what: str) -> PETSc.KSP:
    """A KSP (preonly + MUMPS LU, options under ``prefix``) with ``A`` factorised."""
    ksp = PETSc.KSP().create(comm)  # type: ignore[arg-type]  # petsc4py takes mpi4py comms
    ksp.setOptionsPrefix(prefix)
    ksp.setOperators(A)
    ksp.setType("preonly")
    pc = ksp.getPC()
    pc.setType("lu")
    pc.setFactorSolverType("mumps")
    ksp.setFromOptions()
    ksp.setUp()
    info = pc.getFactorMatrix().getMumpsInfog(1)
    if info < 0:
        ksp.destroy()
        raise SolverError(f"MUMPS factorisation ({what}) failed, INFOG(1) = {info}")
    return ksp


def check(ksp: PETSc.KSP, what: str) -> None:
    """Raise unless the last solve of ``ksp`` converged and MUMPS reported no error."""
    reason = ksp.getConvergedReason()
    info = ksp.getPC().getFactorMatrix().getMumpsInfog(1)
    if not ksp.is_converged or info < 0:
        raise SolverError(f"{what} failed: KSP reason {reason}, INFOG(1) = {info}")
