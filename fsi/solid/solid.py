"""Total-Lagrangian hyperelastic solid with the Bathe integrator (paper §3.2).

``F = I + grad u``, ``C = F^T F``, ``S = 2 dW/dC`` from the law's strain energy
(:mod:`fsi.solid.materials`; St. Venant-Kirchhoff is the paper's), ``P = F S``, consistent
mass ``M = int rho N^T N`` (Eq. 3.13), Rayleigh damping ``C = alpha M + beta K``
(Eq. 3.14), objective in both parts: the stiffness part acts on the rate of Green
strain, and for a free solid (no clamp) the mass part on the velocity relative to its
rigid fit, ``alpha M (I - P) v`` with ``P = Phi (Phi^T M Phi)^-1 Phi^T M`` the
M-orthogonal projection onto the rigid modes Phi (two translations, the rotation
about the centroid) at the current configuration: rigid motions are not damped, and
the damping force has no net force or torque. Time stepping: Bathe (2007) two
substeps (Eq. 3.15), each a SNES Newton solve:

  substep 1 (trapezoidal, dt/2): v_h = 4 (u_h - u_n)/dt - v_n, a_h = 4 (v_h - v_n)/dt - a_n
  substep 2 (3-point backward):  v_1 = (u_n - 4 u_h + 3 u_1)/dt, a_1 = (v_n - 4 v_h + 3 v_1)/dt

Each substep solves ``rho (A0 u + a_k) . w + C(B0 u + v_k) + P(u) : grad w = f_ext``
for u with the constants A0, B0 and known fields a_k, v_k of that substep, so one
compiled form serves both substeps and every step. A step's inputs (interface loads
per substep, an implicit low-rank load, prescribed boundary motion) are arguments of
:meth:`Solid.step`, which returns what the step produced (:class:`SolidStep`). The two
nonlocal terms of rank 3, the implicit fluid load and the projection P of the damping,
enter the residual outside the form and its Jacobian as a Woodbury correction of the
form's LU (:class:`_Woodbury`), so Newton stays exact.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import cast

from mpi4py import MPI

import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl
from petsc4py import PETSc

from fsi.geometry.kinematics import perp_interleaved, rigid_modes
from fsi.runtime.linalg import SolverAborted, SolverError, check, mumps_lu
from fsi.runtime.petsc_options import OptionsScope, OptionValue, merged
from fsi.solid import materials


@dataclass(frozen=True)
class LowRankLoad:
    """An implicit load F Q (v(u) - v_ref) on the solid dofs: the fluid's resistance to
    the particle's rigid modes (F (n, r) their nodal forces, Q (r, n) the rigid fit of
    the interface velocity), v_ref per substep (the velocity the explicit part is at)."""

    F: np.ndarray
    Q: np.ndarray
    v_ref: tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class SubstepLoads:
    """Nodal loads (solid dof vectors) at t + dt/2 and t + dt, optional implicit part."""

    half: np.ndarray
    full: np.ndarray
    lowrank: LowRankLoad | None = None

    @classmethod
    def held(cls, f: np.ndarray) -> SubstepLoads:
        """One load held over the whole step (the explicit scheme)."""
        return cls(f, f)


@dataclass(frozen=True)
class PrescribedMotion:
    """Displacements (n_nodes, 2) of some nodes at t + dt/2 and t + dt (the solid taking
    the fluid's interface motion); the step returns the reactions there."""

    nodes: np.ndarray
    u_half: np.ndarray
    u_full: np.ndarray


@dataclass(frozen=True)
class SolidStep:
    """What one Bathe step produced."""

    v_half: np.ndarray  # velocity dofs at t + dt/2
    reactions: tuple[np.ndarray, np.ndarray] | None  # prescribed: nodal forces (n, 2)
    newton_iterations: int
    newton_retries: int


@dataclass(frozen=True)
class _RigidFit:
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


@dataclass
class _Call:
    """The inputs of the step being taken, read by the SNES callbacks (private)."""

    loads: SubstepLoads | None
    prescribed: PrescribedMotion | None
    substep: int = 0
    lowrank: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None


class Solid:
    """A hyperelastic solid's dynamics (or statics) on a fixed reference mesh, Q2/P2."""

    LAG = 5  # prescribed motion: Newton iterations a kept Jacobian serves (_jacobian)

    def __init__(
        self,
        mesh: dolfinx.mesh.Mesh,
        law: materials.HyperelasticLaw,
        density: float,
        degree: int = 2,
        clamp: Callable[[np.ndarray], np.ndarray] | None = None,
        body_force: tuple[float, float] | Callable[[float], np.ndarray] = (0.0, 0.0),
        damping: tuple[float, float] = (0.0, 0.0),
        length_scale: float = 1.0,
        prefix: str = "fsi_svk_",
        predictor: Callable[[np.ndarray, np.ndarray, float], np.ndarray] | None = None,
        petsc_options: Mapping[str, OptionValue] | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> None:
        """PETSc options go under ``prefix`` (the simulation gives particle k
        ``fsi_svk_k_``): SNES options directly, its LU ``lu_``, mass ``mass_``,
        extension ``extend_``, eigensolver ``eps_``/``st_`` (:meth:`default_petsc_options`,
        overridden by ``petsc_options`` and by PETSC_OPTIONS). ``body_force`` [m/s^2]
        is constant or a function of time (evaluated at the substep times).
        ``predictor(u, v, tau)`` is an optional Newton start for a substep;
        ``should_stop()``, asked at every Newton iteration, aborts the solve
        (:class:`fsi.runtime.linalg.SolverAborted`) when it says so."""
        self.mesh = mesh
        self.law = law
        self.density = density
        self.prefix = prefix
        self.predictor = predictor
        self._should_stop = should_stop
        self._aborted = False
        self._options = OptionsScope(prefix, merged(self.default_petsc_options(),
                                                    petsc_options))
        V = dolfinx.fem.functionspace(mesh, ("Lagrange", degree, (2,)))
        self.V = V
        self.bcs = []
        # a free solid has rigid modes: its mass damping acts relative to their fit
        self.free = clamp is None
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
        # the rigid-fit damping's local Jacobian term -alpha Omega M J (_fit_jacobian)
        self.gyro = dolfinx.fem.Constant(mesh, 0.0)
        self._body_force_at = body_force if callable(body_force) else None
        g0 = body_force(0.0) if callable(body_force) else body_force
        self.g = dolfinx.fem.Constant(mesh, np.array(g0, dtype=float))
        self.length_scale = length_scale
        rho = density
        w = ufl.TestFunction(V)
        u = self.uk
        I2 = ufl.Identity(2)
        F = I2 + ufl.grad(u)
        E = 0.5 * (F.T * F - I2)
        S_el = materials.second_piola(law, F)
        W = law.strain_energy(F.T * F)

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
            + self.beta * ufl.inner(materials.small_strain_stress(law, Edot), dE) * dx
            - rho * ufl.inner(self.g, w) * dx
        )
        self.R_form = dolfinx.fem.form(R)
        du = ufl.TrialFunction(V)
        # + the one local part of the rigid fit's derivative, the turned mass term
        # gyro M J (gyro = -alpha Omega); the rest of the fit's Jacobian is rank 3
        self.J_form = dolfinx.fem.form(
            ufl.derivative(R, u, du)
            + self.gyro * self.inertia_on * rho * ufl.inner(ufl.as_vector((-du[1], du[0])), w)
            * dx)
        # tangent stiffness of the material alone (no inertia, damping or substep
        # constants), for extending a boundary move into the body
        self.K_form = dolfinx.fem.form(
            ufl.derivative(ufl.inner(S_el, dE) * dx, u, ufl.TrialFunction(V)))
        self.M_form = dolfinx.fem.form(rho * ufl.inner(ufl.TrialFunction(V), w) * dx)
        self.M = dolfinx.fem.petsc.assemble_matrix(self.M_form)
        self.M.assemble()
        self._Mx, self._Mb = self.M.createVecs()
        self.X = V.tabulate_dof_coordinates()[:, :2].ravel()  # reference, interleaved
        ones = np.zeros((2, self.X.size))
        ones[0, 0::2] = ones[1, 1::2] = 1.0
        self._Me = np.column_stack([self._mult(e) for e in ones])  # M e_x, M e_y
        self.mass = float(ones[0] @ self._Me[:, 0])
        self.strain_form = dolfinx.fem.form(ufl.inner(E, E) * dx)
        # stored energy (per unit depth)
        self.energy_form = dolfinx.fem.form(W * dx)
        self.area = mesh.comm.allreduce(
            dolfinx.fem.assemble_scalar(dolfinx.fem.form(1.0 * ufl.dx(domain=mesh))), MPI.SUM)
        self.f_ext = dolfinx.fem.Function(V)  # nodal external loads of the substep
        self._call = _Call(None, None)
        self._g_bc = dolfinx.fem.Function(V)
        self._active_bcs = self.bcs
        # (dofs, values) of the active Dirichlet data when it is the prescribed motion
        # alone: the residual skips its lifting where the iterate already holds them
        self._bc_check: tuple[np.ndarray, np.ndarray] | None = None
        self.skip_lifting = True  # False: always lift (tests compare the two)
        self._g_ext = dolfinx.fem.Function(V)  # _extend(): boundary values
        self._K_ext = dolfinx.fem.petsc.create_matrix(self.K_form)
        self._ksp_ext: PETSc.KSP | None = None
        self._ext_nodes: np.ndarray | None = None  # _K_ext is for these nodes, this step
        self._ext_bcs: list = []
        self._setup_snes()
        self.newton_iterations = 0  # Newton iterations so far (all solves)
        self.newton_retries = 0  # Newton solves that needed the line-search retry
        self._step_u: np.ndarray = np.zeros(0)  # u at the start of the step _K_ext and Js are for
        self._initialized = False  # a(0) made consistent
        self._reactions: list[np.ndarray] = []
        self.v_half: np.ndarray = np.zeros(0)
        self.t = 0.0

    @staticmethod
    def default_petsc_options() -> dict[str, OptionValue]:
        """Newton (SNES, exact but for the kept Jacobian of prescribed motion), its LU,
        the mass and extension LUs, and the eigensolver for the damping frequencies."""
        lu = {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps"}
        return {
            "snes_type": "newtonls", "snes_linesearch_type": "basic", "snes_rtol": 1e-10,
            "snes_atol": 1e-300, "snes_stol": 0.0, "snes_max_it": 30,
            **{f"lu_{k}": v for k, v in lu.items()},
            **{f"mass_{k}": v for k, v in lu.items()},
            **{f"extend_{k}": v for k, v in lu.items()},
            "eps_type": "krylovschur", "eps_nev": 6, "st_type": "sinvert",
            **{f"st_{k}": v for k, v in lu.items()},
        }

    @property
    def initialized(self) -> bool:
        """Whether a(0) has been set (:meth:`initialize_acceleration`)."""
        return self._initialized

    def set_damping(self, alpha: float, beta: float) -> None:
        """Rayleigh coefficients of C = alpha M + beta K (Eq. 3.14)."""
        if alpha > 0.0 and self.free and self.mesh.comm.size > 1:
            raise NotImplementedError("the rigid-fit mass damping needs the solid on one "
                                      "process (fsi's solids live on COMM_SELF)")
        self.alpha.value, self.beta.value = np.asarray(alpha), np.asarray(beta)

    # ------------------------------------------------------------------ rigid fit
    def _mult(self, a: np.ndarray) -> np.ndarray:
        """M a for a dof array (the solid on one process)."""
        self._Mb.array[:] = a
        self.M.mult(self._Mb, self._Mx)
        return self._Mx.array.copy()

    def rigid_fit(self, u: np.ndarray) -> _RigidFit:
        """The rigid modes at the configuration X + u (:class:`_RigidFit`)."""
        x = self.X + u
        Mx = self._mult(x)
        c = (self._Me.T @ x) / self.mass
        d = x.copy()
        d[0::2] -= c[0]
        d[1::2] -= c[1]
        Md = Mx - self._Me @ c
        Phi = rigid_modes(x.reshape(-1, 2), c)
        MPhi = np.column_stack([self._Me, perp_interleaved(Md)])
        return _RigidFit(Phi, MPhi, np.array([self.mass, self.mass, float(d @ Md)]))

    def _fit_damped(self) -> bool:
        """Whether the mass damping acts relative to the rigid fit now (a free solid,
        alpha > 0, inertia on)."""
        return (self.free and float(self.alpha.value) > 0.0
                and float(self.inertia_on.value) != 0.0)

    def _fit_force(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The nonlocal part of the mass damping, -alpha M P v = -alpha M Phi G^-1 Phi^T M v
        (the form holds alpha M v): the damping of the rigid fit taken back out."""
        fit = self.rigid_fit(u)
        return -float(self.alpha.value) * (fit.MPhi @ fit.rates(v))

    def _fit_jacobian(self, u: np.ndarray, v: np.ndarray, dvdu: float
                      ) -> tuple[np.ndarray, np.ndarray, float]:
        """The derivative of -alpha M P(u) v(u), v = dvdu u + v_known, as -U V^T + gyro M J.

        With w = (I - P) v, Omega the fit's rotation rate and dPhi = (0, 0, J du) (the
        centroid drops out: span(Phi) does not depend on it),
        d(P v) = P dv + (I - P) dPhi G^-1 Phi^T M v + Phi G^-1 dPhi^T M w, so
        U = alpha M Phi, V^T = G^-1 (dvdu (M Phi)^T + Omega (J M Phi)^T - e_3 (J M w)^T)
        and gyro = -alpha Omega (the local term, in J_form)."""
        fit = self.rigid_fit(u)
        alpha = float(self.alpha.value)
        q = fit.rates(v)
        Mw = self._mult(v) - fit.MPhi @ q
        Vt = dvdu * fit.MPhi.T + q[2] * perp_interleaved(fit.MPhi).T
        Vt[2] -= perp_interleaved(Mw)
        return alpha * fit.MPhi, Vt / fit.G[:, None], -alpha * float(q[2])

    # ------------------------------------------------------------------ SNES
    def _setup_snes(self) -> None:
        # one Jacobian and LU per Bathe substep (their mass terms differ), so that with
        # prescribed motion a step's coupling iterations can reuse them (_jacobian)
        self.Js = [dolfinx.fem.petsc.create_matrix(self.J_form) for _ in range(2)]
        self.J = self.Js[0]
        # Newton iterations Js[i] has served since it was built (LAG: build anew)
        self._age = [self.LAG, self.LAG]
        # the rigid-fit damping's Jacobian factors (U, V^T) Js[i] was built with (kept
        # with it), or None
        self._fit_lr: list[tuple[np.ndarray, np.ndarray] | None] = [None, None]
        self._fresh = False  # rebuild the Jacobian at every Newton iteration
        self._stale = False  # the last Newton iteration used a kept Jacobian
        self.b = dolfinx.fem.petsc.create_vector(self.V)
        snes = PETSc.SNES().create(self.mesh.comm)
        snes.setOptionsPrefix(self.prefix)
        snes.setFunction(self._residual, self.b)
        snes.setJacobian(self._jacobian, self.J)
        snes.setConvergenceTest(self._converged)  # type: ignore[arg-type]  # stubs: reasons are int
        ksp = snes.getKSP()
        ksp.setType("preonly")
        # LU of the solid Jacobian, corrected by Woodbury for the low-rank implicit
        # fluid load when there is one (strong coupling)
        self._lus = []
        for _ in range(2):
            lu = PETSc.KSP().create(self.mesh.comm)
            lu.setOptionsPrefix(self.prefix + "lu_")
            lu.setFromOptions()
            self._lus.append(lu)
        pc = ksp.getPC()
        pc.setType("python")
        pc.setPythonContext(_Woodbury(self))
        snes.setFromOptions()
        self._max_it = snes.getTolerances()[3]
        self.snes = snes
        self._f0 = 0.0

    def _residual(self, snes: PETSc.SNES, x: PETSc.Vec, b: PETSc.Vec) -> None:
        x.copy(self.uk.x.petsc_vec)
        self.uk.x.scatter_forward()
        with b.localForm() as bl:
            bl.set(0.0)
        # the stubs see only the singledispatch base signature assemble_vector(form)
        dolfinx.fem.petsc.assemble_vector(b, self.R_form)  # type: ignore[arg-type]
        b.axpy(-1.0, self.f_ext.x.petsc_vec)
        if self._call.lowrank is not None:
            # implicit part of the fluid load: F (Q (v(u) - v_ref)), v(u) = B0 u + v_known
            F, Q, vref = self._call.lowrank
            vel = self.B0.value * self.uk.x.array + self.v_known.x.array
            b.array[:] -= (F @ (Q @ (vel - vref)))[: b.getLocalSize()]
        if self._fit_damped():
            u = self.uk.x.array
            b.array[:] += self._fit_force(u, self.B0.value * u + self.v_known.x.array)
        chk = self._bc_check
        if not self.skip_lifting or chk is None or not np.array_equal(x.array_r[chk[0]],
                                                                       chk[1]):
            # b -= J (g - x) on the Dirichlet dofs' columns; zero where x holds g, as
            # every Newton iterate of a prescribed-motion substep does (its start is
            # _impose()'s, and the updates vanish in the identity rows)
            dolfinx.fem.petsc.apply_lifting(b, [self.J_form], [self._active_bcs], x0=[x],
                                            alpha=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type]  # stubs: modes are int
        dolfinx.fem.petsc.set_bc(b, self._active_bcs, x, -1.0)

    def _jacobian(self, snes: PETSc.SNES, x: PETSc.Vec, J: PETSc.Mat, P: PETSc.Mat) -> None:
        """With prescribed motion (the motion split), substep i's Jacobian and LU serve
        up to LAG Newton iterations, counted across the step's coupling iterations,
        which solve nearly the same problem (modified Newton); rebuilt at each new
        step. Elsewhere, and in a retry, Newton is exact."""
        i = self._call.substep
        self._stale = (self._call.prescribed is not None and self._call.lowrank is None
                       and not self._fresh and self._age[i] < self.LAG)
        if self._stale:
            self._age[i] += 1
            return  # J unchanged: the LU is reused
        self._age[i] = 1
        self._fit_lr[i] = None
        self.gyro.value = np.asarray(0.0)
        if self._fit_damped():
            u = self.uk.x.array  # x, set by the residual just evaluated there
            U, Vt, gyro = self._fit_jacobian(u, self.B0.value * u + self.v_known.x.array,
                                             float(self.B0.value))
            if self._call.prescribed is not None:  # no correction in Dirichlet rows
                U = U.copy()
                U[(2 * self._call.prescribed.nodes[:, None] + np.arange(2)).ravel()] = 0.0
            self._fit_lr[i] = (U, Vt)
            self.gyro.value = np.asarray(gyro)
        J.zeroEntries()
        # the stubs see only the singledispatch base signature assemble_matrix(form, bcs)
        dolfinx.fem.petsc.assemble_matrix(J, self.J_form, bcs=self._active_bcs)  # type: ignore[misc, arg-type]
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
        if fnorm <= 1e-14 * self.law.youngs_modulus * self.length_scale:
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
        self._aborted = False
        self.snes.solve(None, x)
        reason = self.snes.getConvergedReason()
        self.newton_iterations += self.snes.getIterationNumber()
        if self._aborted:
            x.destroy()
            raise SolverAborted(f"the {what}'s Newton solve was stopped")
        if self.snes.is_converged and self.snes.getIterationNumber() > 6:
            self._age[self._call.substep] = self.LAG  # slow with the kept Jacobian: anew
        if not self.snes.is_converged and self._stale:
            # the kept Jacobian did not do: exact Newton from the same start
            self._fresh = True
            x.array[:] = guess[: x.getLocalSize()]
            try:
                self.snes.solve(None, x)
                reason = self.snes.getConvergedReason()
                self.newton_iterations += self.snes.getIterationNumber()
            finally:
                self._fresh = False
            if self._aborted:
                x.destroy()
                raise SolverAborted(f"the {what}'s Newton solve was stopped")
        if not self.snes.is_converged:
            # retry once from the same start with a backtracking line search (large
            # strains: plain Newton can overshoot into compressed, unstable SVK states)
            self.newton_retries += 1
            ls = self.snes.getLineSearch()
            kind = ls.getType()
            ls.setType("bt")
            x.array[:] = guess[: x.getLocalSize()]
            self.snes.setTolerances(max_it=max(100, self._max_it))
            self._fresh = True
            try:
                self.snes.solve(None, x)
                reason = self.snes.getConvergedReason()
                self.newton_iterations += self.snes.getIterationNumber()
            finally:
                ls.setType(kind)
                self.snes.setTolerances(max_it=self._max_it)
                self._fresh = False
            if self._aborted:
                x.destroy()
                raise SolverAborted(f"the {what}'s Newton solve was stopped")
        if not self.snes.is_converged:
            x.destroy()
            raise SolverError(f"SVK Newton did not converge in the {what} (SNES reason {reason})")
        x.copy(self.uk.x.petsc_vec)
        self.uk.x.scatter_forward()
        x.destroy()

    # ------------------------------------------------------------------ solves
    def solve_static(self, loads: np.ndarray | None = None) -> None:
        """Equilibrium under the body force and nodal loads (no inertia)."""
        self.f_ext.x.array[:] = 0.0 if loads is None else loads
        self.inertia_on.value = np.asarray(0.0)
        self.A0.value = self.B0.value = np.asarray(0.0)
        self.a_known.x.array[:] = 0.0
        self.v_known.x.array[:] = 0.0
        self._newton(self.u.x.array.copy(), "static solve")
        self.u.x.array[:] = self.uk.x.array

    def initialize_acceleration(self, loads: np.ndarray | None) -> None:
        """Consistent a(0): M a = f_ext + body force - f_int(u) - C v (Eq. 3.15 at t = 0)
        under the nodal ``loads``; None: start from a(0) = 0. (The form's mass damping
        is off with its inertia here, so alpha M (I - P) v is added by hand.)"""
        self._initialized = True
        if loads is None:
            self.a.x.array[:] = 0.0
            return
        self.f_ext.x.array[:] = loads
        self.inertia_on.value = np.asarray(0.0)
        self.A0.value = self.B0.value = np.asarray(0.0)
        self.uk.x.array[:] = self.u.x.array
        self.v_known.x.array[:] = self.v.x.array
        self.a_known.x.array[:] = 0.0
        b = dolfinx.fem.petsc.assemble_vector(self.R_form)
        b.axpy(-1.0, self.f_ext.x.petsc_vec)
        b.scale(-1.0)
        if (alpha := float(self.alpha.value)) > 0.0:
            v = self.v.x.array
            damp = alpha * self._mult(v)
            if self.free:
                damp += self._fit_force(self.u.x.array, v)
            b.array[:] -= damp
        dolfinx.fem.petsc.set_bc(b, self.bcs, alpha=0.0)
        M = dolfinx.fem.petsc.assemble_matrix(self.M_form, bcs=self.bcs)
        M.assemble()
        ksp = mumps_lu(self.mesh.comm, M, self.prefix + "mass_", "solid mass matrix")
        ksp.solve(b, self.a.x.petsc_vec)
        check(ksp, "mass-matrix solve for the initial acceleration")
        self.a.x.scatter_forward()
        for obj in (ksp, M, b):
            obj.destroy()

    def step(self, dt: float, loads: SubstepLoads | None = None,
             prescribed: PrescribedMotion | None = None) -> SolidStep:
        """One Bathe step of size dt under ``loads`` (None: no external loads) with the
        ``prescribed`` boundary motion, if any. A first step without a consistent a(0)
        makes it from the first substep's loads."""
        if self._body_force_at is not None:
            self.g.value = self._body_force_at(self.t)
        if not self._initialized:
            self.initialize_acceleration(np.zeros_like(self.u.x.array) if loads is None
                                         else loads.half)
        iterations, retries = self.newton_iterations, self.newton_retries
        self._call = _Call(loads, prescribed)
        try:
            self._bathe(dt)
        finally:
            self._call = _Call(None, None)
            self._active_bcs = self.bcs
            self._bc_check = None
        reactions = (self._reactions[0], self._reactions[1]) if prescribed else None
        return SolidStep(self.v_half, reactions, self.newton_iterations - iterations,
                         self.newton_retries - retries)

    def _bathe(self, dt: float) -> None:
        self.inertia_on.value = np.asarray(1.0)
        self._reactions = []
        if not np.array_equal(self.u.x.array, self._step_u):
            # a new step (not a coupling iteration's redo): new Jacobians and extension
            self._age = [self.LAG, self.LAG]
            self._ext_nodes = None
            self._step_u = self.u.x.array.copy()
        un, vn, an = self.u.x.array.copy(), self.v.x.array.copy(), self.a.x.array.copy()
        # substep 1: trapezoidal rule over dt/2
        self.A0.value, self.B0.value = np.asarray(16.0 / dt**2), np.asarray(4.0 / dt)
        if self._body_force_at is not None:
            self.g.value = self._body_force_at(self.t + 0.5 * dt)
        self._use_substep(0)
        self.v_known.x.array[:] = -4.0 / dt * un - vn
        self.a_known.x.array[:] = -16.0 / dt**2 * un - 8.0 / dt * vn - an
        self._newton(self._start(un, vn, 0, dt), "first Bathe substep")
        self._react()
        uh = self.uk.x.array.copy()
        vh = 4.0 / dt * (uh - un) - vn
        self.v_half = vh
        # substep 2: three-point backward Euler
        self.A0.value, self.B0.value = np.asarray(9.0 / dt**2), np.asarray(3.0 / dt)
        if self._body_force_at is not None:
            self.g.value = self._body_force_at(self.t + dt)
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
        if self._call.prescribed is not None:
            return self._impose(u, i)
        if self.predictor is not None:
            return self.predictor(u, v, 0.5 * dt)
        return u + 0.5 * dt * v

    def _targets(self, i: int) -> np.ndarray:
        pm = self._call.prescribed
        assert pm is not None
        return pm.u_half if i == 0 else pm.u_full

    def _impose(self, start: np.ndarray, i: int) -> np.ndarray:
        """Newton start for substep i with prescribed displacements: ``start`` with the
        boundary's move carried into the body (linear elastic extension), so Newton
        does not start from elements squashed against the moved boundary."""
        nodes = self._call.prescribed.nodes  # type: ignore[union-attr]
        target = self._targets(i)
        out = start.reshape(-1, 2)
        out = out + self._extend(nodes, target - out[nodes]).reshape(-1, 2)
        out[nodes] = target
        return out.ravel()

    def _react(self) -> None:
        """With prescribed nodes: the nodal forces the outside must exert there, the
        residual of the substep's equation at the solution without the constraints."""
        if self._call.prescribed is None:
            return
        b = dolfinx.fem.petsc.assemble_vector(self.R_form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type]  # stubs: modes are int
        b.axpy(-1.0, self.f_ext.x.petsc_vec)
        if self._fit_damped():
            u = self.uk.x.array
            b.array[:] += self._fit_force(u, self.B0.value * u + self.v_known.x.array)
        self._reactions.append(b.array.reshape(-1, 2)[self._call.prescribed.nodes].copy())
        b.destroy()

    def _use_substep(self, i: int) -> None:
        """Substep i's boundary data, loads and its own Jacobian and LU."""
        call = self._call
        call.substep = i
        self.J = self.Js[i]
        self.snes.setJacobian(self._jacobian, self.J)
        if call.prescribed is not None:
            nodes = call.prescribed.nodes
            g = self._g_bc.x.array.reshape(-1, 2)
            g[nodes] = self._targets(i)
            if self._active_bcs is self.bcs:
                self._active_bcs = self.bcs + [dolfinx.fem.dirichletbc(
                    self._g_bc, nodes.astype(np.int32))]
            d = (2 * nodes[:, None] + np.arange(2)).ravel()
            self._bc_check = None if self.bcs else (d, self._g_bc.x.array[d].copy())
        else:
            self._active_bcs = self.bcs
            self._bc_check = None
        if call.loads is None:
            self.f_ext.x.array[:] = 0.0
        else:
            self.f_ext.x.array[:] = call.loads.half if i == 0 else call.loads.full
        lr = call.loads.lowrank if call.loads is not None else None
        call.lowrank = None if lr is None else (lr.F, lr.Q, lr.v_ref[i])

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]:
        return (self.u.x.array.copy(), self.v.x.array.copy(), self.a.x.array.copy(), self.t,
                self._initialized)

    def set_state(self, st: tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]) -> None:
        self.u.x.array[:], self.v.x.array[:], self.a.x.array[:] = st[0], st[1], st[2]
        self.t, self._initialized = st[3], st[4]

    def _extend(self, nodes: np.ndarray, values: np.ndarray) -> np.ndarray:
        """A field with the given values at ``nodes`` (n, 2), extended into the body
        by the material's tangent stiffness at the step's start u (touches no substep
        state but the Newton unknown, which every solve sets first). The stiffness and
        its factorisation serve all coupling iterations and both substeps of a step:
        _bathe() drops them at a new step."""
        self.uk.x.array[:] = self.u.x.array
        g = self._g_ext
        g.x.array[:] = 0.0
        g.x.array.reshape(-1, 2)[nodes] = values
        A = self._K_ext
        if self._ext_nodes is None or not np.array_equal(self._ext_nodes, nodes):
            self._ext_bcs = self.bcs + [dolfinx.fem.dirichletbc(g, nodes.astype(np.int32))]
            A.zeroEntries()
            # the stubs see only the singledispatch base signature assemble_matrix(form, bcs)
            dolfinx.fem.petsc.assemble_matrix(A, self.K_form, bcs=self._ext_bcs)  # type: ignore[misc, arg-type]
            A.assemble()
            self._ext_nodes = nodes.copy()
        bcs = self._ext_bcs
        b = A.createVecLeft()
        dolfinx.fem.petsc.apply_lifting(b, [self.K_form], [bcs])
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type]  # stubs: modes are int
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

    def response(self, dofs: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """How the free solid answers unit loads on ``dofs`` held over a time ~tau:
        Z = (M + tau^2 K)^-1 E (E the unit columns of ``dofs``, K the material's tangent
        at the current u, no damping); returns the mass and stiffness of those fields,
        Z^T M Z and Z^T K Z (dense, symmetric). Their sum Z^T M Z + tau^2 Z^T K Z is the
        block of (M + tau^2 K)^-1 on ``dofs``: the inverse of M + tau^2 K condensed onto
        them. tau = 0: the mass the dofs move at once; tau = dt/4: Bathe's first substep
        operator 16/dt^2 M + K over 16/dt^2."""
        self.uk.x.array[:] = self.u.x.array
        K = dolfinx.fem.petsc.assemble_matrix(self.K_form)  # a free solid: no clamp
        K.assemble()
        A = K.duplicate(copy=True)
        A.scale(tau**2)
        A.axpy(1.0, self.M)
        Z = self._solve_units(A, dofs, "solid response")
        z = Z.getDenseArray().copy()
        out = []
        for op in (self.M, K):
            W = op.matMult(Z)
            w = z.T @ W.getDenseArray()
            W.destroy()
            out.append(0.5 * (w + w.T))
        for obj in (K, A, Z):
            obj.destroy()
        return out[0], out[1]

    def substep_impedances(self, dofs: np.ndarray, dt: float
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The Bathe step's Dirichlet-to-Neumann maps on ``dofs`` (the rest of the solid
        free), linearised at the current state: the substep reactions' answer to the
        substep velocities there, dr_h = Z_hh dv_h, dr_1 = Z_1h dv_h + Z_11 dv_1 (Eq. 3.15;
        the rigid-fit damping's rank-3 part left out). With J_i = A_i M + B_i C + K the
        substeps' Jacobians, S_i their Schur complements on ``dofs``, P_i = J_i^-1 E:
        Z_hh = (dt/4) S_h, Z_11 = (dt/3) S_1 (du_1 = dt/3 (dv_1 + dv_h) there), and
        Z_1h = Z_11 + S_1 (J_1^-1 D T_h)_dofs, T_h = (dt/4) P_h S_h the half-step field of
        a unit dv_h, D = -28/dt^2 M - 4/dt C the second substep's residual's derivative
        in u_h through its known fields. Dense; the solid's constants and work fields are
        restored."""
        kept = (self.A0.value.copy(), self.B0.value.copy(), self.inertia_on.value.copy(),
                self.uk.x.array.copy(), self.v_known.x.array.copy())
        self.inertia_on.value = np.asarray(1.0)
        self.uk.x.array[:] = self.u.x.array

        def jacobian(A0: float, B0: float) -> PETSc.Mat:
            # the form's velocity B0 u + v_known is v_n at u = u_n
            self.A0.value, self.B0.value = np.asarray(A0), np.asarray(B0)
            self.v_known.x.array[:] = self.v.x.array - B0 * self.u.x.array
            J = dolfinx.fem.petsc.assemble_matrix(self.J_form)  # a free solid: no clamp
            J.assemble()
            return J

        Jh, J1 = jacobian(16.0 / dt**2, 4.0 / dt), jacobian(9.0 / dt**2, 3.0 / dt)
        # J is affine in (A0, B0), so D = -28/dt^2 M - 4/dt C = 4 (J_1 - J_h)
        D = J1.duplicate(copy=True)
        D.axpy(-1.0, Jh)
        D.scale(4.0)
        self.A0.value, self.B0.value, self.inertia_on.value = kept[:3]
        self.uk.x.array[:], self.v_known.x.array[:] = kept[3], kept[4]
        Ph = self._solve_units(Jh, dofs, "solid impedance")
        Sh = np.linalg.inv(Ph.getDenseArray()[dofs])
        Th = Ph.copy()
        Th.getDenseArray()[:] = 0.25 * dt * (Ph.getDenseArray() @ Sh)
        DT = D.matMult(Th)
        ksp = mumps_lu(self.mesh.comm, J1, self.prefix + "mass_", "solid impedance")
        P1, Q = DT.duplicate(), DT.duplicate()
        E = self._units(J1.getSize()[0], dofs)
        ksp.matSolve(E, P1)
        ksp.matSolve(DT, Q)
        check(ksp, "solid impedance solve")
        S1 = np.linalg.inv(P1.getDenseArray()[dofs])
        Z11 = dt / 3.0 * S1
        Z1h = Z11 + S1 @ Q.getDenseArray()[dofs]
        for obj in (ksp, Jh, J1, D, Ph, Th, DT, P1, Q, E):
            obj.destroy()
        return 0.25 * dt * Sh, Z1h, Z11

    def _units(self, n: int, dofs: np.ndarray) -> PETSc.Mat:
        """E (dense, n x len(dofs)): the unit columns of ``dofs``."""
        E = PETSc.Mat().createDense((n, len(dofs)), comm=self.mesh.comm)  # type: ignore[arg-type]  # an mpi4py comm
        E.setUp()
        E.getDenseArray()[dofs, np.arange(len(dofs))] = 1.0
        E.assemble()
        return E

    def _solve_units(self, A: PETSc.Mat, dofs: np.ndarray, what: str) -> PETSc.Mat:
        """A^-1 E (dense, n x len(dofs)), E the unit columns of ``dofs``."""
        ksp = mumps_lu(self.mesh.comm, A, self.prefix + "mass_", what)
        E = self._units(A.getSize()[0], dofs)
        Z = E.duplicate()
        ksp.matSolve(E, Z)
        check(ksp, what + " solve")
        for obj in (ksp, E):
            obj.destroy()
        return Z

    def natural_frequencies(self, scale_length: float) -> list[float]:
        """The lowest elastic natural frequencies [rad/s] of the free solid at its
        reference state (SLEPc shift-invert, options ``eps_``, ``st_``; rigid modes skipped)."""
        return [w for w, _ in self.natural_modes(scale_length)]

    def natural_modes(self, scale_length: float) -> list[tuple[float, np.ndarray]]:
        """The lowest elastic natural frequencies [rad/s] with their mode shapes (dof
        arrays, M-normalised) at the reference state, lowest first (as
        :meth:`natural_frequencies`)."""
        from slepc4py import SLEPc

        self.inertia_on.value = np.asarray(0.0)
        self.A0.value = self.B0.value = np.asarray(0.0)
        self.uk.x.array[:] = 0.0
        K = dolfinx.fem.petsc.assemble_matrix(self.J_form)
        K.assemble()
        eps = SLEPc.EPS().create(MPI.COMM_SELF)
        eps.setOptionsPrefix(self.prefix)
        eps.setOperators(K, self.M)
        eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
        scale = self.law.youngs_modulus / (self.density * scale_length**2)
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
                pairs.append((float(np.sqrt(lam)), phi / np.sqrt(phi @ self._mult(phi))))
        for obj in (vec, K, eps):
            obj.destroy()
        return sorted(pairs, key=lambda pair: pair[0])

    def energies(self) -> tuple[float, float]:
        """Stored and kinetic energy per unit depth [J/m] of the current state."""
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
        for obj in (self.snes, *self._lus, *self.Js, self.b, self.M, self._Mx, self._Mb,
                    self._K_ext, self._ksp_ext):
            if obj is not None:
                obj.destroy()
        self._options.close()


class _Woodbury:
    """PC for J - U V^T: the LU of J plus a Woodbury correction for the low-rank
    terms, so Newton stays exact with them: the implicit fluid load (U = B0 F, V^T = Q)
    and the rigid fit of the mass damping (:meth:`Solid._fit_jacobian`), side by side."""

    def __init__(self, solver: Solid) -> None:
        self.s = solver

    def setUp(self, pc: PETSc.PC) -> None:
        A, _ = pc.getOperators()
        i = self.s._call.substep
        lu = self.s._lus[i]
        lu.setOperators(A)
        lu.setUp()
        self.Z = None
        parts: list[tuple[np.ndarray, np.ndarray]] = []
        if (fit := self.s._fit_lr[i]) is not None:
            parts.append(fit)
        if self.s._call.lowrank is not None:
            F, Q, _ = self.s._call.lowrank
            parts.append((self.s.B0.value * F, Q))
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
        self.s._lus[self.s._call.substep].solve(x, y)
        if self.Z is not None:
            y.array[:] += self.Z @ np.linalg.solve(self.C, self.Vt @ y.array_r)


def rayleigh_coefficients(omega1: float, omega2: float, zeta: float) -> tuple[float, float]:
    """alpha, beta giving damping ratio zeta at omega1 and omega2 (paper Eq. 3.14)."""
    alpha = 2.0 * zeta * omega1 * omega2 / (omega1 + omega2)
    beta = 2.0 * zeta / (omega1 + omega2)
    return alpha, beta
