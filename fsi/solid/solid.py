"""Total-Lagrangian hyperelastic solid with the Bathe integrator (paper §3.2).

``F = I + grad u``, ``C = F^T F``, ``S = 2 dW/dC`` from the law's strain energy
(:mod:`fsi.solid.materials`; St. Venant-Kirchhoff is the paper's), ``P = F S``, consistent
mass ``M = int rho N^T N`` (Eq. 3.13), Rayleigh damping ``C = alpha M + beta K``
(Eq. 3.14), objective in both parts: the stiffness part acts on the rate of Green
strain, and for a free solid (no clamp) the mass part on the velocity relative to its
rigid fit (:mod:`fsi.solid.rigid_fit`). Time stepping: Bathe (2007) two substeps
(Eq. 3.15, :mod:`fsi.solid.bathe`), each a SNES Newton solve (:mod:`fsi.solid.newton`)
of the one compiled residual (:mod:`fsi.solid.forms`) with that substep's constants
and known fields. A step's inputs (interface loads per substep, an implicit low-rank
load, prescribed boundary motion) are arguments of :meth:`Solid.step`, which returns
what the step produced (:class:`SolidStep`). The interface maps are in
:mod:`fsi.solid.interface_maps`, the natural modes in :mod:`fsi.solid.modes`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from mpi4py import MPI

import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl
from petsc4py import PETSc

from fsi.runtime.linalg import check, mumps_lu
from fsi.runtime.petsc_options import OptionsScope, OptionValue, merged
from fsi.solid import bathe, interface_maps, materials, modes
from fsi.solid.extension import Extension
from fsi.solid.forms import compile_forms
from fsi.solid.loads import LowRankLoad, PrescribedMotion, SolidStep, SubstepLoads
from fsi.solid.newton import Newton, SubstepProblem
from fsi.solid.rigid_fit import FitDamping, RigidFit, RigidModes

# the step's inputs and output, importable from here as before
__all__ = ["LowRankLoad", "PrescribedMotion", "Solid", "SolidStep", "SubstepLoads", "materials",
           "rayleigh_coefficients"]


class Solid:
    """A hyperelastic solid's dynamics (or statics) on a fixed reference mesh, Q2/P2."""

    LAG = 5  # prescribed motion: Newton iterations a kept Jacobian serves (JacobianReuse)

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
        self._body_force_at = body_force if callable(body_force) else None
        g0 = body_force(0.0) if callable(body_force) else body_force
        f = self.forms = compile_forms(mesh, V, law, density, damping, g0)
        # the forms' coefficients and forms under the names callers use
        self.uk, self.a_known, self.v_known = f.uk, f.a_known, f.v_known
        self.A0, self.B0, self.inertia_on, self.gyro, self.g = f.A0, f.B0, f.inertia_on, \
            f.gyro, f.g
        self.alpha, self.beta = f.alpha, f.beta
        self.R_form, self.J_form, self.K_form, self.M_form = f.R, f.J, f.K, f.M
        self.length_scale = length_scale
        self.M = dolfinx.fem.petsc.assemble_matrix(f.M)
        self.M.assemble()
        self.X = V.tabulate_dof_coordinates()[:, :2].ravel()  # reference, interleaved
        self.modes = RigidModes(self.M, self.X)
        self.mass = self.modes.mass
        self.area = mesh.comm.allreduce(
            dolfinx.fem.assemble_scalar(dolfinx.fem.form(1.0 * ufl.dx(domain=mesh))), MPI.SUM)
        self.f_ext = dolfinx.fem.Function(V)  # nodal external loads of the substep
        self._g_bc = dolfinx.fem.Function(V)  # prescribed displacements of the substep
        self.skip_lifting = True  # False: always lift (tests compare the two)
        self.extension = Extension(f, self.bcs, mesh.comm, prefix)
        self.newton = Newton(f, self.f_ext, self.LAG, prefix, law.youngs_modulus,
                             length_scale, should_stop)
        self.snes = self.newton.snes
        self._step_u: np.ndarray = np.zeros(0)  # u at the start of the step renewed for
        self._initialized = False  # a(0) made consistent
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

    @property
    def newton_iterations(self) -> int:
        """Newton iterations so far (all solves)."""
        return self.newton.iterations

    @property
    def newton_retries(self) -> int:
        """Newton solves that needed the line-search retry."""
        return self.newton.retries

    @property
    def J(self) -> PETSc.Mat:
        """The Jacobian matrix of the substep being (or last) solved."""
        return self.newton.J

    def set_damping(self, alpha: float, beta: float) -> None:
        """Rayleigh coefficients of C = alpha M + beta K (Eq. 3.14)."""
        if alpha > 0.0 and self.free and self.mesh.comm.size > 1:
            raise NotImplementedError("the rigid-fit mass damping needs the solid on one "
                                      "process (fsi's solids live on COMM_SELF)")
        self.alpha.value, self.beta.value = np.asarray(alpha), np.asarray(beta)

    def rigid_fit(self, u: np.ndarray) -> RigidFit:
        """The rigid modes at the configuration X + u (:class:`RigidFit`)."""
        return self.modes.fit(u)

    def fit_damping(self) -> FitDamping | None:
        """The nonlocal part of the mass damping when it acts relative to the rigid fit
        now (a free solid, alpha > 0, inertia on), else None."""
        if (self.free and float(self.alpha.value) > 0.0
                and float(self.inertia_on.value) != 0.0):
            return FitDamping(self.modes, float(self.alpha.value))
        return None

    # ------------------------------------------------------------------ solves
    def solve_static(self, loads: np.ndarray | None = None) -> None:
        """Equilibrium under the body force and nodal loads (no inertia)."""
        self.f_ext.x.array[:] = 0.0 if loads is None else loads
        self.inertia_on.value = np.asarray(0.0)
        self.A0.value = self.B0.value = np.asarray(0.0)
        self.a_known.x.array[:] = 0.0
        self.v_known.x.array[:] = 0.0
        self.newton.solve(SubstepProblem(0, self.bcs), self.u.x.array.copy(), "static solve")
        self.u.x.array[:] = self.uk.x.array

    def initialize_acceleration(self, loads: np.ndarray | None, rigid: bool = False
                                ) -> None:
        """Consistent a(0): M a = f_ext + body force - f_int(u) - C v (Eq. 3.15 at t = 0)
        under the nodal ``loads``; None: start from a(0) = 0. ``rigid``: its rigid part
        only, a(0) = Phi G^-1 Phi^T f (the acceleration the net force and torque give the
        body; the deformation starts from rest). (The form's mass damping is off with
        its inertia here, so alpha M (I - P) v is added by hand.)"""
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
            damp = alpha * self.modes.mult(v)
            if self.free:
                damp += FitDamping(self.modes, alpha).force(self.u.x.array, v)
            b.array[:] -= damp
        dolfinx.fem.petsc.set_bc(b, self.bcs, alpha=0.0)
        if rigid:
            fit = self.modes.fit(self.u.x.array)
            self.a.x.array[:] = fit.Phi @ ((fit.Phi.T @ b.array) / fit.G)
            self.a.x.scatter_forward()
            b.destroy()
            return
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
        reactions = self._bathe(dt, loads, prescribed)
        return SolidStep(self.v_half, reactions, self.newton_iterations - iterations,
                         self.newton_retries - retries)

    def _bathe(self, dt: float, loads: SubstepLoads | None, pm: PrescribedMotion | None
               ) -> tuple[np.ndarray, np.ndarray] | None:
        """The two substeps (Eq. 3.15); the reactions at the prescribed nodes, if any."""
        self.inertia_on.value = np.asarray(1.0)
        if not np.array_equal(self.u.x.array, self._step_u):
            # a new step (not a coupling iteration's redo): new Jacobians and extension
            self.newton.reuse.renew()
            self.extension.renew()
            self._step_u = self.u.x.array.copy()
        bcs = self._bcs(pm)
        un, vn, an = self.u.x.array.copy(), self.v.x.array.copy(), self.a.x.array.copy()
        # substep 1: trapezoidal rule over dt/2
        first = bathe.first_substep(dt, un, vn, an)
        uh, r_half = self._substep(0, first, self.t + 0.5 * dt, loads, pm, bcs, un, vn, dt)
        vh = bathe.half_velocity(dt, un, vn, uh)
        self.v_half = vh
        # substep 2: three-point backward Euler
        second = bathe.second_substep(dt, un, vn, uh, vh)
        u1, r_full = self._substep(1, second, self.t + dt, loads, pm, bcs, uh, vh, dt)
        v1, a1 = bathe.end_rates(dt, un, vn, uh, vh, u1)
        self.u.x.array[:], self.v.x.array[:], self.a.x.array[:] = u1, v1, a1
        self.t += dt
        return None if r_half is None or r_full is None else (r_half, r_full)

    def _substep(self, i: int, sub: bathe.Substep, t: float, loads: SubstepLoads | None,
                 pm: PrescribedMotion | None, bcs: list, u: np.ndarray, v: np.ndarray,
                 dt: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Substep i of the step, ending at time t, from its start state (u, v): its
        displacement and, with prescribed motion, the reactions there."""
        self._set_substep(sub, t)
        problem = self._problem(i, loads, pm, bcs)
        what = ("first", "second")[i] + " Bathe substep"
        self.newton.solve(problem, self._start(u, v, i, dt, pm), what)
        reactions = self._react(problem, pm)
        return self.uk.x.array.copy(), reactions

    def _bcs(self, pm: PrescribedMotion | None) -> list:
        """The step's Dirichlet conditions: the clamp's, and the prescribed nodes' on the
        substep's displacements (their values set by :meth:`_problem`)."""
        if pm is None:
            return self.bcs
        return self.bcs + [dolfinx.fem.dirichletbc(self._g_bc, pm.nodes.astype(np.int32))]

    def _set_substep(self, sub: bathe.Substep, t: float) -> None:
        """The form's substep constants and known fields, the body force at time t."""
        self.A0.value, self.B0.value = np.asarray(sub.A0), np.asarray(sub.B0)
        if self._body_force_at is not None:
            self.g.value = self._body_force_at(t)
        self.v_known.x.array[:] = sub.v_known
        self.a_known.x.array[:] = sub.a_known

    def _problem(self, i: int, loads: SubstepLoads | None, pm: PrescribedMotion | None,
                 bcs: list) -> SubstepProblem:
        """Substep i's problem: its loads (into f_ext), prescribed displacements (into
        the Dirichlet data of ``bcs``), implicit load and rigid-fit damping."""
        fixed = check_lift = None
        if pm is not None:
            self._g_bc.x.array.reshape(-1, 2)[pm.nodes] = pm.u_half if i == 0 else pm.u_full
            fixed = (2 * pm.nodes[:, None] + np.arange(2)).ravel()
            if self.skip_lifting and not self.bcs:  # the prescribed motion alone
                check_lift = (fixed, self._g_bc.x.array[fixed].copy())
        if loads is None:
            self.f_ext.x.array[:] = 0.0
        else:
            self.f_ext.x.array[:] = loads.half if i == 0 else loads.full
        lr = loads.lowrank if loads is not None else None
        lowrank = None if lr is None else (lr.F, lr.Q, lr.v_ref[i])
        return SubstepProblem(i, bcs, self.fit_damping(), lowrank, fixed, check_lift,
                              may_keep=pm is not None and lowrank is None)

    def _start(self, u: np.ndarray, v: np.ndarray, i: int, dt: float,
               pm: PrescribedMotion | None) -> np.ndarray:
        """Newton start for substep i from the substep's start state (u, v): the
        boundary move extended elastically (prescribed motion: so Newton does not start
        from elements squashed against the moved boundary), else the predictor, else
        u + v dt/2."""
        if pm is not None:
            target = pm.u_half if i == 0 else pm.u_full
            out = u.reshape(-1, 2)
            out = out + self.extension(self.u.x.array, pm.nodes,
                                       target - out[pm.nodes]).reshape(-1, 2)
            out[pm.nodes] = target
            return out.ravel()
        if self.predictor is not None:
            return self.predictor(u, v, 0.5 * dt)
        return u + 0.5 * dt * v

    def _react(self, problem: SubstepProblem, pm: PrescribedMotion | None
               ) -> np.ndarray | None:
        """With prescribed nodes: the nodal forces the outside must exert there, the
        residual of the substep's equation at the solution without the constraints."""
        if pm is None:
            return None
        b = dolfinx.fem.petsc.assemble_vector(self.R_form)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)  # type: ignore[arg-type]  # stubs: modes are int
        b.axpy(-1.0, self.f_ext.x.petsc_vec)
        if problem.fit is not None:
            u = self.uk.x.array
            b.array[:] += problem.fit.force(u, self.forms.velocity(u))
        out = b.array.reshape(-1, 2)[pm.nodes].copy()
        b.destroy()
        return out

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]:
        return (self.u.x.array.copy(), self.v.x.array.copy(), self.a.x.array.copy(), self.t,
                self._initialized)

    def set_state(self, st: tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]) -> None:
        self.u.x.array[:], self.v.x.array[:], self.a.x.array[:] = st[0], st[1], st[2]
        self.t, self._initialized = st[3], st[4]

    # ------------------------------------------------------------------ analysis
    def response(self, dofs: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """:func:`fsi.solid.interface_maps.response` at the current u."""
        return interface_maps.response(self.forms, self.M, self.u.x.array, dofs, tau,
                                       self.mesh.comm, self.prefix)

    def substep_impedances(self, dofs: np.ndarray, dt: float
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`fsi.solid.interface_maps.substep_impedances` at the current state:
        (Z_hh, Z_1h, Z_11)."""
        return interface_maps.substep_impedances(self.forms, self.u.x.array, self.v.x.array,
                                                 dofs, dt, self.mesh.comm, self.prefix)

    def natural_frequencies(self, scale_length: float) -> list[float]:
        """The lowest elastic natural frequencies [rad/s] of the free solid at its
        reference state (SLEPc shift-invert, options ``eps_``, ``st_``; rigid modes skipped)."""
        return [w for w, _ in self.natural_modes(scale_length)]

    def natural_modes(self, scale_length: float) -> list[tuple[float, np.ndarray]]:
        """The lowest elastic natural frequencies [rad/s] with their mode shapes (dof
        arrays, M-normalised) at the reference state, lowest first (as
        :meth:`natural_frequencies`)."""
        scale = self.law.youngs_modulus / (self.density * scale_length**2)
        return modes.natural_modes(self.forms, self.M, self.modes.mult, scale, self.prefix)

    def energies(self) -> tuple[float, float]:
        """Stored and kinetic energy per unit depth [J/m] of the current state."""
        self.uk.x.array[:] = self.u.x.array
        w = self.mesh.comm.allreduce(dolfinx.fem.assemble_scalar(self.forms.energy),
                                     MPI.SUM)
        tmp = self.M.createVecRight()
        self.M.mult(self.v.x.petsc_vec, tmp)
        kin = 0.5 * float(self.v.x.petsc_vec.dot(tmp))
        tmp.destroy()
        return float(w), kin

    def rms_strain(self) -> float:
        """sqrt(mean over the reference area of E : E): a deformation measure."""
        self.uk.x.array[:] = self.u.x.array
        val = self.mesh.comm.allreduce(dolfinx.fem.assemble_scalar(self.forms.strain),
                                       MPI.SUM)
        return float(np.sqrt(max(val, 0.0) / self.area))

    def destroy(self) -> None:
        self.newton.destroy()
        self.extension.destroy()
        self.modes.destroy()
        self.M.destroy()
        self._options.close()


def rayleigh_coefficients(omega1: float, omega2: float, zeta: float) -> tuple[float, float]:
    """alpha, beta giving damping ratio zeta at omega1 and omega2 (paper Eq. 3.14)."""
    alpha = 2.0 * zeta * omega1 * omega2 / (omega1 + omega2)
    beta = 2.0 * zeta / (omega1 + omega2)
    return alpha, beta
