"""The solid's Newton solve (PETSc SNES) of one Bathe substep or of the statics.

The SNES callbacks read the compiled forms, the solid's load field and one frozen
:class:`SubstepProblem` (boundary conditions, implicit low-rank load, rigid-fit damping,
lifting check); whether a Jacobian is kept is :class:`JacobianReuse`'s decision, and a
failed solve is retried by the next of :data:`ATTEMPTS`. The two nonlocal rank-3 terms
(the implicit fluid load and the rigid fit of the damping) enter the residual outside
the form and its Jacobian as a Woodbury correction of the form's LU
(:class:`_Woodbury`), so Newton stays exact.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import cast

import dolfinx
import dolfinx.fem.petsc
import numpy as np
from petsc4py import PETSc

from fsi.runtime.linalg import SolverAborted, SolverError
from fsi.solid.forms import SolidForms
from fsi.solid.rigid_fit import FitDamping


@dataclass(frozen=True)
class SubstepProblem:
    """What the Newton callbacks of one solve see: substep ``index`` (0, 1: its own
    Jacobian and LU), the active Dirichlet conditions ``bcs``, the rigid-fit damping
    when it acts, the implicit load (F, Q, v_ref) ``lowrank``, the prescribed dofs
    ``fixed`` (no low-rank correction in their rows), ``lift_check`` (dofs, values) of
    Dirichlet data the residual need not lift where the iterate holds it, and whether
    the Jacobian may be kept across iterations (modified Newton)."""

    index: int
    bcs: list
    fit: FitDamping | None = None
    lowrank: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    fixed: np.ndarray | None = None
    lift_check: tuple[np.ndarray, np.ndarray] | None = None
    may_keep: bool = False


@dataclass
class JacobianReuse:
    """Substep i's Jacobian and LU serve up to ``lag`` Newton iterations (counted across
    a step's coupling iterations, which solve nearly the same problem), then are built
    anew; ``kept`` says whether the last iteration used a kept one."""

    lag: int
    age: list[int] = field(default_factory=list)
    kept: bool = False

    def __post_init__(self) -> None:
        self.renew()

    def renew(self) -> None:
        """Build both Jacobians at their next use (a new step)."""
        self.age = [self.lag, self.lag]

    def keep(self, i: int, allowed: bool) -> bool:
        """Whether substep i's iteration keeps its Jacobian (counted), else a new one."""
        self.kept = allowed and self.age[i] < self.lag
        if self.kept:
            self.age[i] += 1
        else:
            self.age[i] = 1
        return self.kept

    def expire(self, i: int) -> None:
        """Substep i's Jacobian is built anew at its next use."""
        self.age[i] = self.lag


@dataclass(frozen=True)
class Attempt:
    """One way of solving: ``exact`` rebuilds the Jacobian at every iteration, with the
    line search ``line_search`` (None: as configured) and at least ``max_it``
    iterations; ``after_kept`` only if the attempt before ended on a kept Jacobian;
    ``retry`` counts it in Newton.retries."""

    exact: bool
    line_search: str | None = None
    max_it: int = 0
    after_kept: bool = False
    retry: bool = False


# tried in order until one converges, each from the same start: as configured (keeping
# Jacobians where allowed), exact Newton when a kept Jacobian did not do, then a
# backtracking line search (large strains: plain Newton can overshoot into compressed,
# unstable SVK states)
ATTEMPTS = (Attempt(exact=False), Attempt(exact=True, after_kept=True),
            Attempt(exact=True, line_search="bt", max_it=100, retry=True))


class Newton:
    """SNES on the forms' residual with one Jacobian and LU per Bathe substep."""

    def __init__(self, forms: SolidForms, f_ext: dolfinx.fem.Function, lag: int, prefix: str,
                 force_scale: float, length_scale: float,
                 should_stop: Callable[[], bool] | None) -> None:
        """``force_scale`` * ``length_scale`` (E L) sets the round-off floor of the
        residual, ``length_scale`` that of the Newton step."""
        self.forms = forms
        self.f_ext = f_ext  # nodal external loads of the substep
        self.force_scale = force_scale
        self.length_scale = length_scale
        self._should_stop = should_stop
        self._aborted = False
        self.reuse = JacobianReuse(lag)
        self.problem = SubstepProblem(0, [])
        self.attempt = ATTEMPTS[0]
        self.iterations = 0  # Newton iterations so far (all solves)
        self.retries = 0  # Newton solves that needed the line-search retry
        V = forms.uk.function_space
        comm = V.mesh.comm
        self.Js = [dolfinx.fem.petsc.create_matrix(forms.J) for _ in range(2)]
        self.J = self.Js[0]
        # the rigid-fit damping's Jacobian factors (U, V^T) Js[i] was built with (kept
        # with it), or None
        self.fit_lr: list[tuple[np.ndarray, np.ndarray] | None] = [None, None]
        self.b = dolfinx.fem.petsc.create_vector(V)
        snes = PETSc.SNES().create(comm)
        snes.setOptionsPrefix(prefix)
        snes.setFunction(self._residual, self.b)
        snes.setJacobian(self._jacobian, self.J)
        snes.setConvergenceTest(self._converged)  # type: ignore[arg-type]  # stubs: reasons are int
        ksp = snes.getKSP()
        ksp.setType("preonly")
        # LU of the solid Jacobian, corrected by Woodbury for the low-rank terms
        self.lus = []
        for _ in range(2):
            lu = PETSc.KSP().create(comm)
            lu.setOptionsPrefix(prefix + "lu_")
            lu.setFromOptions()
            self.lus.append(lu)
        pc = ksp.getPC()
        pc.setType("python")
        pc.setPythonContext(_Woodbury(self))
        snes.setFromOptions()
        self._max_it = snes.getTolerances()[3]
        self.snes = snes
        self._f0 = 0.0

    def use(self, problem: SubstepProblem) -> None:
        """The problem the callbacks see, with its substep's Jacobian."""
        self.problem = problem
        self.J = self.Js[problem.index]
        self.snes.setJacobian(self._jacobian, self.J)

    def solve(self, problem: SubstepProblem, guess: np.ndarray, what: str) -> None:
        """Solve ``problem`` from ``guess`` into forms.uk, by the first of ATTEMPTS
        that converges; SolverError if none does."""
        self.use(problem)
        x = self.J.createVecRight()
        self._aborted = False
        reason: object = None
        try:
            for attempt in ATTEMPTS:
                if attempt.after_kept and not self.reuse.kept:
                    continue
                reason = self._attempt(attempt, x, guess, what)
                if self.snes.is_converged:
                    if not attempt.exact and self.snes.getIterationNumber() > 6:
                        self.reuse.expire(problem.index)  # slow with a kept Jacobian
                    break
            else:
                raise SolverError(
                    f"SVK Newton did not converge in the {what} (SNES reason {reason})")
            x.copy(self.forms.uk.x.petsc_vec)
            self.forms.uk.x.scatter_forward()
        finally:
            x.destroy()

    def _attempt(self, attempt: Attempt, x: PETSc.Vec, guess: np.ndarray, what: str
                 ) -> object:
        """One SNES solve from ``guess`` the attempt's way; its converged reason."""
        if attempt.retry:
            self.retries += 1
        ls = self.snes.getLineSearch()
        kind = ls.getType()
        if attempt.line_search is not None:
            ls.setType(attempt.line_search)
        if attempt.max_it:
            self.snes.setTolerances(max_it=max(attempt.max_it, self._max_it))
        x.array[:] = guess[: x.getLocalSize()]
        self.attempt = attempt
        try:
            self.snes.solve(None, x)
            reason = self.snes.getConvergedReason()
            self.iterations += self.snes.getIterationNumber()
        finally:
            self.attempt = ATTEMPTS[0]
            if attempt.line_search is not None:
                ls.setType(kind)
            if attempt.max_it:
                self.snes.setTolerances(max_it=self._max_it)
        if self._aborted:
            raise SolverAborted(f"the {what}'s Newton solve was stopped")
        return reason

    def _residual(self, snes: PETSc.SNES, x: PETSc.Vec, b: PETSc.Vec) -> None:
        f, pb = self.forms, self.problem
        x.copy(f.uk.x.petsc_vec)
        f.uk.x.scatter_forward()
        with b.localForm() as bl:
            bl.set(0.0)
        # the stubs see only the singledispatch base signature assemble_vector(form)
        dolfinx.fem.petsc.assemble_vector(b, f.R)  # type: ignore[arg-type]
        b.axpy(-1.0, self.f_ext.x.petsc_vec)
        if pb.lowrank is not None:
            # implicit part of the fluid load: F (Q (v(u) - v_ref)), v(u) = B0 u + v_known
            F, Q, vref = pb.lowrank
            vel = f.velocity(f.uk.x.array)
            b.array[:] -= (F @ (Q @ (vel - vref)))[: b.getLocalSize()]
        if pb.fit is not None:
            u = f.uk.x.array
            b.array[:] += pb.fit.force(u, f.velocity(u))
        chk = pb.lift_check
        if chk is None or not np.array_equal(x.array_r[chk[0]], chk[1]):
            # b -= J (g - x) on the Dirichlet dofs' columns; zero where x holds g, as
            # every Newton iterate of a prescribed-motion substep does (its start is
            # the imposed extension, and the updates vanish in the identity rows)
            dolfinx.fem.petsc.apply_lifting(b, [f.J], [pb.bcs], x0=[x], alpha=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type]  # stubs: modes are int
        dolfinx.fem.petsc.set_bc(b, pb.bcs, x, -1.0)

    def _jacobian(self, snes: PETSc.SNES, x: PETSc.Vec, J: PETSc.Mat, P: PETSc.Mat) -> None:
        """A kept Jacobian where the problem and the attempt allow it (JacobianReuse),
        else the exact one at x with the fit's low-rank factors."""
        f, pb = self.forms, self.problem
        i = pb.index
        if self.reuse.keep(i, pb.may_keep and not self.attempt.exact):
            return  # J unchanged: the LU is reused
        self.fit_lr[i] = None
        f.gyro.value = np.asarray(0.0)
        if pb.fit is not None:
            u = f.uk.x.array  # x, set by the residual just evaluated there
            U, Vt, gyro = pb.fit.jacobian(u, f.velocity(u), float(f.B0.value))
            if pb.fixed is not None:  # no correction in Dirichlet rows
                U = U.copy()
                U[pb.fixed] = 0.0
            self.fit_lr[i] = (U, Vt)
            f.gyro.value = np.asarray(gyro)
        J.zeroEntries()
        # the stubs see only the singledispatch base signature assemble_matrix(form, bcs)
        dolfinx.fem.petsc.assemble_matrix(J, f.J, bcs=pb.bcs)  # type: ignore[misc, arg-type]
        J.assemble()

    def _converged(self, snes: PETSc.SNES, it: int, norms: tuple[float, float, float]) -> int:
        xnorm, snorm, fnorm = norms
        if self._should_stop is not None and self._should_stop():
            self._aborted = True
            return int(PETSc.SNES.ConvergedReason.DIVERGED_FUNCTION_DOMAIN)
        if it == 0:
            self._f0 = fnorm
            return 0
        rtol = snes.getTolerances()[0]
        if fnorm <= rtol * self._f0 or fnorm == 0.0:
            return int(PETSc.SNES.ConvergedReason.CONVERGED_FNORM_RELATIVE)
        # round-off floor of the internal forces, ~ eps E L (stiff solids reach it
        # before the relative test): 1e-14 E L is ~50 eps E L
        if fnorm <= 1e-14 * self.force_scale * self.length_scale:
            return int(PETSc.SNES.ConvergedReason.CONVERGED_FNORM_ABS)
        # a small step means convergence only for an exact (fresh) Jacobian
        if snorm <= 1e-11 * self.length_scale and not self.reuse.kept:
            return int(PETSc.SNES.ConvergedReason.CONVERGED_SNORM_RELATIVE)
        if it >= snes.getTolerances()[3]:
            return int(PETSc.SNES.ConvergedReason.DIVERGED_MAX_IT)
        return 0

    def destroy(self) -> None:
        for obj in (self.snes, *self.lus, *self.Js, self.b):
            obj.destroy()


class _Woodbury:
    """PC for J - U V^T: the LU of J plus a Woodbury correction for the low-rank
    terms, so Newton stays exact with them: the implicit fluid load (U = B0 F, V^T = Q)
    and the rigid fit of the mass damping (:meth:`FitDamping.jacobian`), side by side."""

    def __init__(self, newton: Newton) -> None:
        self.s = newton

    def setUp(self, pc: PETSc.PC) -> None:
        A, _ = pc.getOperators()
        i = self.s.problem.index
        lu = self.s.lus[i]
        lu.setOperators(A)
        lu.setUp()
        self.Z = None
        parts: list[tuple[np.ndarray, np.ndarray]] = []
        if (fit := self.s.fit_lr[i]) is not None:
            parts.append(fit)
        if self.s.problem.lowrank is not None:
            F, Q, _ = self.s.problem.lowrank
            parts.append((self.s.forms.B0.value * F, Q))
        if parts:
            U = np.column_stack([u for u, _ in parts])
            Vt = np.vstack([vt for _, vt in parts])
            x, y = cast(tuple[PETSc.Vec, PETSc.Vec], A.createVecs())  # side None: both
            Z = np.zeros_like(U)
            for j in range(U.shape[1]):
                x.array[:] = U[:, j]
                lu.solve(x, y)
                Z[:, j] = y.array
            x.destroy()
            y.destroy()
            self.Z = Z
            self.C = np.eye(U.shape[1]) - Vt @ Z
            self.Vt = Vt

    def apply(self, pc: PETSc.PC, x: PETSc.Vec, y: PETSc.Vec) -> None:
        self.s.lus[self.s.problem.index].solve(x, y)
        if self.Z is not None:
            y.array[:] += self.Z @ np.linalg.solve(self.C, self.Vt @ y.array_r)
