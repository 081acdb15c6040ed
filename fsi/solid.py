"""Total-Lagrangian St. Venant-Kirchhoff solid with the Bathe integrator (paper §3.2).

``F = I + grad u``, ``E = (F^T F - I)/2``, ``S = lambda tr(E) I + 2 mu E``, ``P = F S``
(plane strain unless asked for plane stress), consistent mass
``M = int rho N^T N`` (Eq. 3.13), Rayleigh damping ``C = alpha M + beta K`` (Eq. 3.14)
with the stiffness part acting on the rate of Green strain (objective: rigid
motions are not damped). Time stepping: Bathe (2007) two substeps (Eq. 3.15),
each a SNES Newton solve:

  substep 1 (trapezoidal, dt/2): v_h = 4 (u_h - u_n)/dt - v_n, a_h = 4 (v_h - v_n)/dt - a_n
  substep 2 (3-point backward):  v_1 = (u_n - 4 u_h + 3 u_1)/dt, a_1 = (v_n - 4 v_h + 3 v_1)/dt

Each substep solves ``rho (A0 u + a_k) . w + C(B0 u + v_k) + P(u) : grad w = f_ext``
for u with the constants A0, B0 and known fields a_k, v_k of that substep, so one
compiled form serves both substeps and every step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from mpi4py import MPI

import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl
from petsc4py import PETSc

from fsi.linalg import SolverError, check, mumps_lu


@dataclass(frozen=True)
class Material:
    """St. Venant-Kirchhoff material, SI units."""

    youngs_modulus: float
    poisson_ratio: float
    density: float
    plane: str = "strain"  # strain | stress
    law: str = "svk"  # svk (St. Venant-Kirchhoff, the paper's) | neo_hookean

    @property
    def lame(self) -> tuple[float, float]:
        E, nu = self.youngs_modulus, self.poisson_ratio
        mu = E / (2.0 * (1.0 + nu))
        lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
        if self.plane == "stress":
            lam = 2.0 * lam * mu / (lam + 2.0 * mu)
        return lam, mu


class SVKSolver:
    """SVK dynamics (or statics) on a fixed reference mesh, Q2/P2 displacement."""

    LAG = 5  # prescribed motion: Newton iterations a kept Jacobian serves (_jacobian)

    def __init__(
        self,
        mesh: dolfinx.mesh.Mesh,
        material: Material,
        degree: int = 2,
        clamp: Callable[[np.ndarray], np.ndarray] | None = None,
        body_force: tuple[float, float] = (0.0, 0.0),
        damping: tuple[float, float] = (0.0, 0.0),
        length_scale: float = 1.0,
        prefix: str = "fsi_svk_",
    ) -> None:
        """PETSc options go under ``prefix`` (the simulation gives particle k
        ``fsi_svk_k_``): SNES options directly, its LU ``lu_``, mass ``mass_``."""
        self.mesh = mesh
        self.material = material
        self.prefix = prefix
        V = dolfinx.fem.functionspace(mesh, ("Lagrange", degree, (2,)))
        self.V = V
        self.bcs = []
        if clamp is not None:  # zero displacement where clamp(x) is true
            dofs = dolfinx.fem.locate_dofs_geometrical(V, clamp)
            self.bcs = [dolfinx.fem.dirichletbc(np.zeros(2), dofs, V)]
        self.u, self.v, self.a = (dolfinx.fem.Function(V) for _ in range(3))
        self.uk = dolfinx.fem.Function(V)  # unknown of the substep
        self.a_known, self.v_known = dolfinx.fem.Function(V), dolfinx.fem.Function(V)
        self.A0 = dolfinx.fem.Constant(mesh, 0.0)
        self.B0 = dolfinx.fem.Constant(mesh, 0.0)
        self.inertia_on = dolfinx.fem.Constant(mesh, 1.0)
        alpha, beta = damping
        self.alpha = dolfinx.fem.Constant(mesh, float(alpha))
        self.beta = dolfinx.fem.Constant(mesh, float(beta))
        self.g = dolfinx.fem.Constant(mesh, np.array(body_force, dtype=float))
        self.length_scale = length_scale
        lam, mu = material.lame
        rho = material.density
        w = ufl.TestFunction(V)
        u = self.uk
        I2 = ufl.Identity(2)
        F = I2 + ufl.grad(u)
        E = 0.5 * (F.T * F - I2)

        def S(Em: ufl.core.expr.Expr) -> ufl.core.expr.Expr:
            return lam * ufl.tr(Em) * I2 + 2.0 * mu * Em

        C = F.T * F
        J = ufl.det(F)
        if material.law == "neo_hookean":
            # compressible neo-Hookean, S = mu (I - C^-1) + lam ln(J) C^-1: the same
            # small-strain limit as SVK, but it stays stable in strong compression
            Ci = ufl.inv(C)
            S_el = mu * (I2 - Ci) + lam * ufl.ln(J) * Ci
            W = 0.5 * mu * (ufl.tr(C) - 2.0) - mu * ufl.ln(J) + 0.5 * lam * ufl.ln(J) ** 2
        else:
            S_el = S(E)
            W = 0.5 * lam * ufl.tr(E) ** 2 + mu * ufl.inner(E, E)

        # 3 x 3 Gauss points per quadratic quad (degree 5), the standard full
        # integration for 9-node elements (UFL's estimate for SVK would be far higher)
        dx = ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": 5})
        vel = self.B0 * u + self.v_known
        acc = self.A0 * u + self.a_known
        Edot = ufl.sym(F.T * ufl.grad(vel))
        dE = ufl.sym(F.T * ufl.grad(w))
        R = (
            self.inertia_on * rho * ufl.inner(acc, w) * dx
            + self.alpha * self.inertia_on * rho * ufl.inner(vel, w) * dx
            + ufl.inner(S_el, dE) * dx
            + self.beta * ufl.inner(S(Edot), dE) * dx
            - rho * ufl.inner(self.g, w) * dx
        )
        self.R_form = dolfinx.fem.form(R)
        self.J_form = dolfinx.fem.form(ufl.derivative(R, u, ufl.TrialFunction(V)))
        # tangent stiffness of the material alone (no inertia, damping or substep
        # constants), for extending a boundary move into the body
        self.K_form = dolfinx.fem.form(
            ufl.derivative(ufl.inner(S_el, dE) * dx, u, ufl.TrialFunction(V)))
        self.M_form = dolfinx.fem.form(rho * ufl.inner(ufl.TrialFunction(V), w) * dx)
        self.M = dolfinx.fem.petsc.assemble_matrix(self.M_form)
        self.M.assemble()
        self.strain_form = dolfinx.fem.form(ufl.inner(E, E) * dx)
        # stored energy (per unit depth)
        self.energy_form = dolfinx.fem.form(W * dx)
        self.area = mesh.comm.allreduce(
            dolfinx.fem.assemble_scalar(dolfinx.fem.form(1.0 * ufl.dx(domain=mesh))), MPI.SUM)
        self.f_ext = dolfinx.fem.Function(V)  # nodal external loads
        # optional loads per substep (f_half, f_full), and an implicit low-rank load
        # F Q (v - v_ref) with F (n, r), Q (r, n), v_ref (n,) per substep
        self.substep_loads: tuple[np.ndarray, np.ndarray] | None = None
        self.substep_lowrank: tuple | None = None
        self.lowrank: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        # optional prescribed displacements per substep on some nodes (the solid
        # taking the fluid's interface motion): (node indices, (u_half, u_full)),
        # values (n_nodes, 2); the reactions there are kept in ``reactions``
        self.prescribed: tuple[np.ndarray, tuple[np.ndarray, np.ndarray]] | None = None
        self.reactions: list[np.ndarray] = []
        self._g_bc = dolfinx.fem.Function(V)
        self.active_bcs = self.bcs
        self._g_ext = dolfinx.fem.Function(V)  # extend(): boundary values
        self._K_ext = dolfinx.fem.petsc.create_matrix(self.K_form)
        self._ksp_ext: PETSc.KSP | None = None
        self._ext_nodes: np.ndarray | None = None  # _K_ext is for these nodes, this step
        self._ext_bcs: list = []
        self._setup_snes()
        self.newton_iterations = 0
        self._step_u = np.zeros(0)  # u at the start of the step _K_ext and Js are for
        self.newton_retries = 0  # Newton solves that needed the line-search retry
        self.accelerated = False  # a(0) not yet made consistent
        # optional Newton start for a substep: predictor(u, v, tau) -> u guess
        self.predictor: Callable[[np.ndarray, np.ndarray, float], np.ndarray] | None = None
        self.t = 0.0
        # optional time-dependent body force g(t) [m/s^2], evaluated at the substep times
        self.body_force_at: Callable[[float], np.ndarray] | None = None

    # ------------------------------------------------------------------ SNES
    def _setup_snes(self) -> None:
        # one Jacobian and LU per Bathe substep (their mass terms differ), so that with
        # prescribed motion a step's coupling iterations can reuse them (_jacobian)
        self.Js = [dolfinx.fem.petsc.create_matrix(self.J_form) for _ in range(2)]
        self.J = self.Js[0]
        self._sub = 0
        # Newton iterations Js[i] has served since it was built (LAG: build anew)
        self._age = [self.LAG, self.LAG]
        self._fresh = False  # rebuild the Jacobian at every Newton iteration
        self._stale = False  # the last Newton iteration used a kept Jacobian
        self.b = dolfinx.fem.petsc.create_vector(self.V)
        snes = PETSc.SNES().create(self.mesh.comm)
        snes.setOptionsPrefix(self.prefix)
        snes.setFunction(self._residual, self.b)
        snes.setJacobian(self._jacobian, self.J)
        snes.setType("newtonls")
        snes.getLineSearch().setType("basic")
        snes.setTolerances(rtol=1e-10, atol=1e-300, stol=0.0, max_it=30)
        snes.setConvergenceTest(self._converged)
        ksp = snes.getKSP()
        ksp.setType("preonly")
        # LU of the solid Jacobian, corrected by Woodbury for the low-rank implicit
        # fluid load when there is one (strong coupling)
        self._lus = []
        for _ in range(2):
            lu = PETSc.KSP().create(self.mesh.comm)
            lu.setOptionsPrefix(self.prefix + "lu_")
            lu.setType("preonly")
            lu.getPC().setType("lu")
            lu.getPC().setFactorSolverType("mumps")
            lu.setFromOptions()
            self._lus.append(lu)
        pc = ksp.getPC()
        pc.setType("python")
        pc.setPythonContext(_Woodbury(self))
        snes.setFromOptions()
        self.snes = snes
        self._f0 = 0.0

    def _residual(self, snes: PETSc.SNES, x: PETSc.Vec, b: PETSc.Vec) -> None:
        x.copy(self.uk.x.petsc_vec)
        self.uk.x.scatter_forward()
        with b.localForm() as bl:
            bl.set(0.0)
        dolfinx.fem.petsc.assemble_vector(b, self.R_form)
        b.axpy(-1.0, self.f_ext.x.petsc_vec)
        if self.lowrank is not None:
            # implicit part of the fluid load: F (Q (v(u) - v_ref)), v(u) = B0 u + v_known
            F, Q, vref = self.lowrank
            vel = self.B0.value * self.uk.x.array + self.v_known.x.array
            b.array[:] -= (F @ (Q @ (vel - vref)))[: b.getLocalSize()]
        dolfinx.fem.petsc.apply_lifting(b, [self.J_form], [self.active_bcs], x0=[x],
                                        alpha=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        dolfinx.fem.petsc.set_bc(b, self.active_bcs, x, -1.0)

    def _jacobian(self, snes: PETSc.SNES, x: PETSc.Vec, J: PETSc.Mat, P: PETSc.Mat) -> None:
        """With prescribed motion (the motion split), substep i's Jacobian and LU serve
        up to LAG Newton iterations, counted across the step's coupling iterations,
        which solve nearly the same problem (modified Newton); rebuilt at each new
        step. Elsewhere, and in a retry, Newton is exact."""
        i = self._sub
        self._stale = (self.prescribed is not None and self.lowrank is None
                       and not self._fresh and self._age[i] < self.LAG)
        if self._stale:
            self._age[i] += 1
            return  # J unchanged: the LU is reused
        self._age[i] = 1
        J.zeroEntries()
        dolfinx.fem.petsc.assemble_matrix(J, self.J_form, bcs=self.active_bcs)
        J.assemble()

    def _converged(self, snes: PETSc.SNES, it: int, norms: tuple[float, float, float]) -> int:
        xnorm, snorm, fnorm = norms
        if it == 0:
            self._f0 = fnorm
            return 0
        if fnorm <= 1e-10 * self._f0 or fnorm == 0.0:
            return int(PETSc.SNES.ConvergedReason.CONVERGED_FNORM_RELATIVE)
        # round-off floor of the internal forces, ~ eps E L (stiff solids reach it
        # before the relative test): 1e-14 E L is ~50 eps E L
        if fnorm <= 1e-14 * self.material.youngs_modulus * self.length_scale:
            return int(PETSc.SNES.ConvergedReason.CONVERGED_FNORM_ABS)
        # a small step means convergence only for an exact (fresh) Jacobian
        if snorm <= 1e-11 * self.length_scale and not self._stale:
            return int(PETSc.SNES.ConvergedReason.CONVERGED_SNORM_RELATIVE)
        if it >= snes.getTolerances()[3]:
            return int(PETSc.SNES.ConvergedReason.DIVERGED_MAX_IT)
        return 0

    def _newton(self, guess: np.ndarray, what: str) -> None:
        x = self.J.createVecRight()
        x.array[:] = guess[: x.getLocalSize()]
        self.snes.solve(None, x)
        reason = self.snes.getConvergedReason()
        self.newton_iterations += self.snes.getIterationNumber()
        if reason > 0 and self.snes.getIterationNumber() > 6:
            self._age[self._sub] = self.LAG  # slow with the kept Jacobian: a new one next
        if reason <= 0 and self._stale:
            # the kept Jacobian did not do: exact Newton from the same start
            self._fresh = True
            x.array[:] = guess[: x.getLocalSize()]
            try:
                self.snes.solve(None, x)
                reason = self.snes.getConvergedReason()
                self.newton_iterations += self.snes.getIterationNumber()
            finally:
                self._fresh = False
        if reason <= 0:
            # retry once from the same start with a backtracking line search (large
            # strains: plain Newton can overshoot into compressed, unstable SVK states)
            self.newton_retries += 1
            ls = self.snes.getLineSearch()
            ls.setType("bt")
            x.array[:] = guess[: x.getLocalSize()]
            self.snes.setTolerances(max_it=100)
            self._fresh = True
            try:
                self.snes.solve(None, x)
                reason = self.snes.getConvergedReason()
                self.newton_iterations += self.snes.getIterationNumber()
            finally:
                ls.setType("basic")
                self.snes.setTolerances(max_it=30)
                self._fresh = False
        if reason <= 0:
            x.destroy()
            raise SolverError(f"SVK Newton did not converge in the {what} (SNES reason {reason})")
        x.copy(self.uk.x.petsc_vec)
        self.uk.x.scatter_forward()
        x.destroy()

    # ------------------------------------------------------------------ solves
    def solve_static(self) -> None:
        """Equilibrium under the body force and nodal loads (no inertia)."""
        self.inertia_on.value = 0.0
        self.A0.value = self.B0.value = 0.0
        self.a_known.x.array[:] = 0.0
        self.v_known.x.array[:] = 0.0
        self._newton(self.u.x.array.copy(), "static solve")
        self.u.x.array[:] = self.uk.x.array

    def initialize_acceleration(self) -> None:
        """Consistent a(0): M a = f_ext + body force - f_int(u) - C v (Eq. 3.15 at t = 0)."""
        self.inertia_on.value = 0.0
        self.A0.value = self.B0.value = 0.0
        self.uk.x.array[:] = self.u.x.array
        self.v_known.x.array[:] = self.v.x.array
        self.a_known.x.array[:] = 0.0
        b = dolfinx.fem.petsc.assemble_vector(self.R_form)
        b.axpy(-1.0, self.f_ext.x.petsc_vec)
        b.scale(-1.0)
        dolfinx.fem.petsc.set_bc(b, self.bcs, alpha=0.0)
        M = dolfinx.fem.petsc.assemble_matrix(self.M_form, bcs=self.bcs)
        M.assemble()
        ksp = mumps_lu(self.mesh.comm, M, self.prefix + "mass_", "solid mass matrix")
        ksp.solve(b, self.a.x.petsc_vec)
        check(ksp, "mass-matrix solve for the initial acceleration")
        self.a.x.scatter_forward()
        self.accelerated = True
        for obj in (ksp, M, b):
            obj.destroy()

    def step(self, dt: float) -> None:
        """One Bathe step of size dt under the current nodal loads ``f_ext``."""
        if self.body_force_at is not None:
            self.g.value = self.body_force_at(self.t)
        if not self.accelerated:
            self.initialize_acceleration()
        self.inertia_on.value = 1.0
        self.reactions = []
        if not np.array_equal(self.u.x.array, self._step_u):
            # a new step (not a coupling iteration's redo): new Jacobians and extension
            self._age = [self.LAG, self.LAG]
            self._ext_nodes = None
            self._step_u = self.u.x.array.copy()
        un, vn, an = self.u.x.array.copy(), self.v.x.array.copy(), self.a.x.array.copy()
        # substep 1: trapezoidal rule over dt/2
        self.A0.value, self.B0.value = 16.0 / dt**2, 4.0 / dt
        if self.body_force_at is not None:
            self.g.value = self.body_force_at(self.t + 0.5 * dt)
        self._use_substep(0)
        self.v_known.x.array[:] = -4.0 / dt * un - vn
        self.a_known.x.array[:] = -16.0 / dt**2 * un - 8.0 / dt * vn - an
        self._newton(self._start(un, vn, 0, dt), "first Bathe substep")
        self._react()
        uh = self.uk.x.array.copy()
        vh = 4.0 / dt * (uh - un) - vn
        self.v_half = vh
        # substep 2: three-point backward Euler
        self.A0.value, self.B0.value = 9.0 / dt**2, 3.0 / dt
        if self.body_force_at is not None:
            self.g.value = self.body_force_at(self.t + dt)
        self._use_substep(1)
        self.v_known.x.array[:] = (un - 4.0 * uh) / dt
        self.a_known.x.array[:] = (vn - 4.0 * vh) / dt + 3.0 / dt * self.v_known.x.array
        self._newton(self._start(uh, vh, 1, dt), "second Bathe substep")
        self._react()
        u1 = self.uk.x.array.copy()
        v1 = (un - 4.0 * uh + 3.0 * u1) / dt
        a1 = (vn - 4.0 * vh + 3.0 * v1) / dt
        self.u.x.array[:], self.v.x.array[:], self.a.x.array[:] = u1, v1, a1
        self.t += dt

    def _start(self, u: np.ndarray, v: np.ndarray, i: int, dt: float) -> np.ndarray:
        """Newton start for substep i from the substep's start state (u, v): the
        boundary move extended elastically (prescribed motion), else the predictor,
        else u + v dt/2."""
        if self.prescribed is not None:
            return self._impose(u, i)
        if self.predictor is not None:
            return self.predictor(u, v, 0.5 * dt)
        return u + 0.5 * dt * v

    def _impose(self, start: np.ndarray, i: int) -> np.ndarray:
        """Newton start for substep i with prescribed displacements: ``start`` with the
        boundary's move carried into the body (linear elastic extension), so Newton
        does not start from elements squashed against the moved boundary."""
        nodes, values = self.prescribed
        out = start.reshape(-1, 2)
        out = out + self._extend(nodes, values[i] - out[nodes]).reshape(-1, 2)
        out[nodes] = values[i]
        return out.ravel()

    def _react(self) -> None:
        """With prescribed nodes: the nodal forces the outside must exert there, the
        residual of the substep's equation at the solution without the constraints."""
        if self.prescribed is None:
            return
        b = dolfinx.fem.petsc.assemble_vector(self.R_form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        b.axpy(-1.0, self.f_ext.x.petsc_vec)
        self.reactions.append(b.array.reshape(-1, 2)[self.prescribed[0]].copy())
        b.destroy()

    def _use_substep(self, i: int) -> None:
        """Substep i's boundary data, loads and its own Jacobian and LU."""
        self._sub = i
        self.J = self.Js[i]
        self.snes.setJacobian(self._jacobian, self.J)
        if self.prescribed is not None:
            nodes, values = self.prescribed
            g = self._g_bc.x.array.reshape(-1, 2)
            g[nodes] = values[i]
            if self.active_bcs is self.bcs:
                self.active_bcs = self.bcs + [dolfinx.fem.dirichletbc(
                    self._g_bc, nodes.astype(np.int32))]
        else:
            self.active_bcs = self.bcs
        if self.substep_loads is not None:
            self.f_ext.x.array[:] = self.substep_loads[i]
        if self.substep_lowrank is not None:
            F, Q, vrefs = self.substep_lowrank
            self.lowrank = (F, Q, vrefs[i])
        else:
            self.lowrank = None

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]:
        return (self.u.x.array.copy(), self.v.x.array.copy(), self.a.x.array.copy(), self.t,
                self.accelerated)

    def set_state(self, st: tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]) -> None:
        self.u.x.array[:], self.v.x.array[:], self.a.x.array[:] = st[0], st[1], st[2]
        self.t, self.accelerated = st[3], st[4]

    def _extend(self, nodes: np.ndarray, values: np.ndarray) -> np.ndarray:
        """A field with the given values at ``nodes`` (n, 2), extended into the body
        by the material's tangent stiffness at the step's start u (touches no substep
        state but the Newton unknown, which every solve sets first). The stiffness and
        its factorisation serve all coupling iterations and both substeps of a step:
        step() drops them at a new step."""
        self.uk.x.array[:] = self.u.x.array
        g = self._g_ext
        g.x.array[:] = 0.0
        g.x.array.reshape(-1, 2)[nodes] = values
        A = self._K_ext
        if self._ext_nodes is None or not np.array_equal(self._ext_nodes, nodes):
            self._ext_bcs = self.bcs + [dolfinx.fem.dirichletbc(g, nodes.astype(np.int32))]
            A.zeroEntries()
            dolfinx.fem.petsc.assemble_matrix(A, self.K_form, bcs=self._ext_bcs)
            A.assemble()
            self._ext_nodes = nodes.copy()
        bcs = self._ext_bcs
        b = A.createVecLeft()
        dolfinx.fem.petsc.apply_lifting(b, [self.K_form], [bcs])
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        dolfinx.fem.petsc.set_bc(b, bcs)
        x = A.createVecRight()
        if self._ksp_ext is None:
            self._ksp_ext = mumps_lu(self.mesh.comm, A, self.prefix + "extend_",
                                     "solid extension")
        self._ksp_ext.solve(b, x)  # refactorises only if A was reassembled
        check(self._ksp_ext, "solid extension solve")
        out = x.array.copy()
        for obj in (b, x):
            obj.destroy()
        return out

    def energies(self) -> tuple[float, float]:
        """Stored (SVK) and kinetic energy per unit depth [J/m] of the current state."""
        self.uk.x.array[:] = self.u.x.array
        w = self.mesh.comm.allreduce(dolfinx.fem.assemble_scalar(self.energy_form), MPI.SUM)
        tmp = self.M.createVecRight()
        self.M.mult(self.v.x.petsc_vec, tmp)
        kin = 0.5 * float(self.v.x.petsc_vec.dot(tmp))
        tmp.destroy()
        return float(w), kin

    def rms_strain(self) -> float:
        """sqrt(mean over the reference area of E : E): a deformation measure."""
        self.uk.x.array[:] = self.u.x.array
        val = self.mesh.comm.allreduce(dolfinx.fem.assemble_scalar(self.strain_form), MPI.SUM)
        return float(np.sqrt(max(val, 0.0) / self.area))

    def destroy(self) -> None:
        for obj in (self.snes, *self._lus, *self.Js, self.b, self.M, self._K_ext,
                    self._ksp_ext):
            if obj is not None:
                obj.destroy()


class _Woodbury:
    """PC for J - U V^T: the LU of J plus a Woodbury correction for the low-rank
    implicit fluid load (U = B0 F, V^T = Q), so Newton stays exact with it."""

    def __init__(self, solver: SVKSolver) -> None:
        self.s = solver

    def setUp(self, pc: PETSc.PC) -> None:
        A, _ = pc.getOperators()
        lu = self.s._lus[self.s._sub]
        lu.setOperators(A)
        lu.setUp()
        self.Z = None
        if self.s.lowrank is not None:
            F, Q, _ = self.s.lowrank
            U = self.s.B0.value * F
            x, y = A.createVecs()
            Z = np.zeros_like(U)
            for j in range(U.shape[1]):
                x.array[:] = U[:, j]
                lu.solve(x, y)
                Z[:, j] = y.array
            x.destroy()
            y.destroy()
            self.Z = Z
            self.C = np.eye(U.shape[1]) - Q @ Z
            self.Q = Q

    def apply(self, pc: PETSc.PC, x: PETSc.Vec, y: PETSc.Vec) -> None:
        self.s._lus[self.s._sub].solve(x, y)
        if self.Z is not None:
            y.array[:] += self.Z @ np.linalg.solve(self.C, self.Q @ y.array_r)


def rayleigh_coefficients(omega1: float, omega2: float, zeta: float) -> tuple[float, float]:
    """alpha, beta giving damping ratio zeta at omega1 and omega2 (paper Eq. 3.14)."""
    alpha = 2.0 * zeta * omega1 * omega2 / (omega1 + omega2)
    beta = 2.0 * zeta / (omega1 + omega2)
    return alpha, beta
