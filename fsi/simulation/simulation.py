"""The time loop of one case (paper Fig. 3.2): remesh, fluid, transfer, particles, output.

Per step, on the configuration at t_n (:meth:`Simulation.run`):
  1. every particle's interface loop (rounded, :meth:`Simulation.loops`) is checked
     and gmsh builds the fluid mesh around them (:mod:`fsi.mesh.remesh`);
  2. one factorisation of the Stokes matrix on it (:mod:`fsi.fluid.stokes`);
  3. a solve with the walls moving and the deformable particles at their current
     surface velocity, the rigid bodies held still (F0), plus one solve per rigid
     mode (the resistance A): F_rigid(v) = F0 + A v (:meth:`Simulation.prepare`);
  4. the state at t_n is recorded (:meth:`Simulation.record`);
  5. rigid bodies advance implicitly (:class:`fsi.particles.rigid.RigidIntegrator`), deformable
     particles by the case's coupling scheme (:mod:`fsi.coupling.schemes`): explicit (§3.3)
     or strong (load or motion split) (:meth:`Simulation.advance`).

The coupler knows particles only through the protocols of :mod:`fsi.particles.protocols`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, NamedTuple, overload

from mpi4py import MPI

import numpy as np

from fsi.config.case import Case, with_mesh_sizes
from fsi.coupling import stability
from fsi.coupling.schemes import (
    CouplingDiverged,
    CouplingResult,
    CouplingScheme,
    Explicit,
    LoadSplit,
    MotionSplit,
    StepInput,
    StrongScheme,
    mode_problems,
    wrench,
)
from fsi.fluid.stokes import StokesSolver, loop_flux, loop_length
from fsi.geometry import layout
from fsi.geometry.kinematics import rigid_modes
from fsi.mesh.remesh import MeshingError, MeshSizes, Remesher, Timings, straighten
from fsi.particles import contact, models
from fsi.particles.protocols import Deformable, Particle, RigidBody
from fsi.particles.rigid import RigidIntegrator
from fsi.physics import flows
from fsi.runtime.guard import Guard, StepAborted
from fsi.runtime.linalg import SolverAborted, SolverError
from fsi.runtime.petsc_options import merged
from fsi.simulation.record import StepRecord
from fsi.solid.solid import Solid


class SimulationStopped(RuntimeError):
    """The run cannot continue (results so far are kept)."""


@dataclass
class ClosedChannelFlux:
    """The check of a closed channel (double Couette: every wall Dirichlet, so the fluid
    pins its pressure at one dof, the corner (x1, -h)). A deformable particle whose
    interface velocity, the fluid's Dirichlet data, has a net outflow Q = int v . n ds
    (its area changes) gives the incompressible fluid a problem it cannot satisfy: its
    continuity equations sum to Q (:func:`fsi.fluid.stokes.loop_flux`), and the one dropped at
    the pin absorbs it, a mass source at that corner, while the particle feels the pin's
    pressure level rather than the one that would hold its area. Warns once when
    |Q| / (U P) > ``threshold`` (U the flow's velocity scale or the particle's own
    speed, P its perimeter).

    The default 1e-3 is above the flux the Bathe velocity of a turning particle has
    without any area change (measured: up to 1.5e-4 for the stiff 37 GPa ellipse of the
    bounded Couette tests at dt = 0.5 s, whose area changes by 1e-10) and below that of
    the soft compressible particle whose area oscillation the pin drives unstable in
    the explicit scheme (2.8e-3 at its second step, tests/test_closed_channel.py).

    Only for couplings where the fluid takes the particle's velocity (explicit, load
    split). The motion split solves the fluid with the interface free and the pressure
    unpinned: the velocity it returns has no net flux (round-off), so the fluid holds
    the particle's area (the soft ellipse of the test: within 2e-5 over 5 s)."""

    velocity_scale: float
    threshold: float = 1e-3
    warned: bool = False

    def __call__(self, t: float, loops: list[np.ndarray], velocities: list[np.ndarray],
                 flexible: list[int], fluxes: list[float]) -> str | None:
        """The warning, the first time a deformable particle's flux is over the threshold."""
        if self.warned:
            return None
        for k in flexible:
            scale = max(self.velocity_scale, float(np.abs(velocities[k]).max()))
            rel = abs(fluxes[k]) / (scale * loop_length(loops[k]))
            if rel > self.threshold:
                self.warned = True
                return (
                    f"t = {t:g} s: particle {k}'s interface velocity has a net outflow "
                    f"int v.n ds = {fluxes[k]:.3g} m^2/s, {rel:.2g} of velocity scale x "
                    "perimeter: its area changes, which the incompressible fluid of this "
                    "closed channel cannot take. The fluid puts the flux through its one "
                    "pinned pressure dof, a mass source at the corner (x1, -h), and the "
                    "particle feels that pin's pressure, not the one that would hold its "
                    "area (the explicit scheme can drive its area oscillation unstable this "
                    "way). Less of it: the strong coupling (coupling.scheme = 'strong'; "
                    "with split 'motion' the fluid, its interface free and the pressure "
                    "unpinned, holds the area at each step's configuration), a channel with "
                    "an outlet (flow.kind = 'poiseuille'), a less compressible particle "
                    "(law = 'neo_hookean', poisson_ratio near 0.5). timeseries.csv's "
                    "interface_flux has each step's flux. (Said once.)")
        return None


class _StepFailed(Exception):
    """A step failed and every particle is back at t_n; ``cause`` is why."""

    def __init__(self, cause: Exception) -> None:
        super().__init__(str(cause))
        self.cause = cause


class FluidLoads(NamedTuple):
    """The fluid's loads at t_n on this step's mesh."""

    forces: list[np.ndarray]  # nodal forces on every particle at the current velocities
    F0: np.ndarray | None  # rigid bodies: wrench with them held still (3 per body)
    A: np.ndarray | None  # and the resistance, F = F0 + A v


def with_solver_defaults(case: Case) -> Case:
    """The case with its [solver] tables completed by the solvers' defaults (what a run
    uses, written to the results' case.toml; PETSC_OPTIONS still wins over both)."""
    sv = case.solver
    fl = case.flow
    flow = flows.make(fl.kind, fl.viscosity, case.channel.height, fl.wall_speed, fl.max_speed)
    stokes = StokesSolver.default_petsc_options(flow.dirichlet_outlet)
    solver = replace(sv, stokes=merged(stokes, sv.stokes),
                     stokes_free=merged(stokes, sv.stokes_free),
                     svk=merged(Solid.default_petsc_options(), sv.svk))
    return replace(case, solver=solver)


class Simulation:
    """A case being run: owns the remesher, the fluid solver, the particles and the
    coupling scheme. ``particles`` (default: the case's, :func:`fsi.particles.models.make`) may
    be any objects implementing :mod:`fsi.particles.protocols`'s protocols."""

    def __init__(self, case: Case, comm: MPI.Intracomm = MPI.COMM_WORLD,
                 particles: list[Particle] | None = None, guard: Guard | None = None) -> None:
        case = with_mesh_sizes(case)  # a Case built in Python may leave them at 0
        self.case = case
        self.comm = comm
        self.guard = guard if guard is not None else Guard(comm, case.time.max_wall_per_step)
        self.timings = Timings()
        fl = case.flow
        self.flow = flows.make(fl.kind, fl.viscosity, case.channel.height, fl.wall_speed,
                               fl.max_speed)
        m = case.mesh
        # mesh.curved = false is handled by straightening the loops (see loops())
        self.remesher = Remesher(comm, MeshSizes(m.size_near, m.size_far, m.refine_distance))
        options = case.solver  # the case's [solver] tables
        self.fluid = StokesSolver(comm, self.flow, self.timings,
                                  petsc_options=options.stokes,
                                  free_petsc_options=options.stokes_free)
        self.particles = (models.make(case, self._solid_should_stop) if particles is None
                          else particles)
        self.rigid_idx = [k for k, p in enumerate(self.particles) if p.coupling == "rigid"]
        self.flexible_idx = [k for k, p in enumerate(self.particles)
                             if p.coupling == "deformable"]
        self.rigid: list[RigidBody] = [self.particles[k] for k in self.rigid_idx]  # type: ignore[misc]
        self.flexible: list[Deformable] = [self.particles[k] for k in self.flexible_idx]  # type: ignore[misc]
        self.integrator = RigidIntegrator(self.rigid) if self.rigid else None
        # [contact]: the repulsive force (None: model = "none", a close pair stops)
        self.contact = contact.from_case(case, [p.mass for p in self.particles])
        self.scheme: CouplingScheme | None = self._scheme() if self.flexible else None
        self.strong = isinstance(self.scheme, StrongScheme)
        self.split = self.scheme.name if self.strong else None  # type: ignore[union-attr]
        self.coupling_log: list[tuple[int, float]] = []  # (iterations, residual) per step
        self.last_coupling: CouplingResult | None = None
        # strong coupling: called after every coupling iteration with (iteration,
        # residual), e.g. to report a slow step
        self.on_iteration: Callable[[int, float], None] | None = None
        self.t = 0.0
        self.step_index = 0
        self.window_center = 0.0
        self.dt_stable: float | None = None  # the explicit scheme's stable step [s]
        self.inertia_time = np.inf  # min m/R of the deformable particles' rigid modes [s]
        # explicit, time.dt above dt_stable: whether time.dt's own modes are stable
        self.dt_stable_at_dt: bool | None = None
        self.loops_now: list[np.ndarray] = []
        self.end = case.time.end  # the run's end time (Simulation.run may change it)
        self.dt_prev: float | None = None  # the last step taken [s]
        self.dt_next = case.time.dt  # adaptive: the next step the controller asks for [s]
        self.rejected: list[tuple[float, str]] = []  # adaptive: (t_n, why) per retaken step
        self.local_errors: list[float] = []  # adaptive: each accepted step's estimate
        self._kept_dt_prev: float | None = None
        self._kept: tuple = ([], {}, [])  # the state at t_n _advance started from
        # closed channel, a deformable particle the fluid takes as Dirichlet data
        self.flux_check = (
            ClosedChannelFlux(self._velocity_scale())
            if self.flow.dirichlet_outlet and self.flexible and self.split != "motion"
            else None)

    def _scheme(self) -> CouplingScheme:
        cp = self.case.coupling
        if cp.scheme == "explicit":
            return Explicit(self.fluid, self.flexible, self.flexible_idx)
        name = self._split()
        reuse = cp.reuse if cp.reuse >= 0 else (
            2 if name == "load" else 4 if cp.impedance_every > 1 else 0)
        args = (self.fluid, self.flexible, self.flexible_idx, cp.tolerance,
                cp.max_iterations, reuse, self._velocity_scale(), self._iteration,
                self.guard.expired)
        if name == "motion":
            return MotionSplit(*args, refresh=cp.impedance_every)
        return LoadSplit(*args)

    def _solid_should_stop(self) -> bool:
        """The solid's Newton, replicated per rank, may stop only in a serial run."""
        return self.guard.expired(collective=False)

    def _iteration(self, it: int, resid: float) -> None:
        if self.on_iteration is not None:
            self.on_iteration(it, resid)

    def close(self) -> None:
        self.fluid.close()
        self.remesher.close()
        for p in self.particles:
            p.close()

    # ------------------------------------------------------------------ geometry
    @overload
    def _snap(self, a: np.ndarray) -> np.ndarray: ...

    @overload
    def _snap(self, a: float) -> float: ...

    def _snap(self, a: np.ndarray | float) -> np.ndarray | float:
        """Round the geometry handed to gmsh to q = 1e-5 of the boundary mesh size.

        gmsh's mesh is a discontinuous function of its input: a point moved by 2e-14 m
        flipped an edge and changed a torque by 3e-8 (tests/test_mpi.py's case). Round-
        off (serial vs MPI, another MUMPS ordering) moves the particles by up to 6e-16 m
        in that case, so a rounded coordinate differs with probability ~6e-16 m / q
        per coordinate and remesh: it happened within eight steps at the former
        quantum of 1e-12 of the channel height; at q = 4e-9 m it is ~3e-4 per run of
        that case (224 coordinates, nine meshes). The mesh boundary is then off the
        particle by < q / 2 = 2e-9 m, against a straight-chord error h^2 / 8R ~ 1e-5 m."""
        q = 1e-5 * self.case.mesh.size_near
        return np.round(np.asarray(a) / q) * q

    def loops(self) -> list[np.ndarray]:
        loops = [self._snap(p.loop_points()) for p in self.particles]
        return loops if self.case.mesh.curved else [straighten(lp) for lp in loops]

    def _window(self) -> tuple[float, float]:
        if self.case.channel.follow:
            self.window_center = float(self._snap(np.mean([p.center[0] for p in self.particles])))
        half = 0.5 * self.case.channel.length
        return self.window_center - half, self.window_center + half

    def _check_geometry(self, loops: list[np.ndarray], x0: float, x1: float) -> None:
        """Stop (cleanly) where no fluid mesh can be made (:func:`fsi.geometry.layout.problems`):
        a boundary crossing itself (gmsh then never returns), or another particle, a
        wall or the window's end closer than half of mesh.size_near."""
        h, gap = 0.5 * self.case.channel.height, 0.5 * self.case.mesh.size_near
        floor = gap if self.contact is None else self.contact.floor  # contact
        found = layout.problems(loops, h, x0, x1, gap, self_crossing=True, strides=(1, 2),
                                contact_gap=floor)
        if not found:
            return
        q, t = found[0], f"t = {self.t:g} s"
        k = q.particles[-1]
        x, y = q.point
        if self.contact is not None and q.kind in ("too_close", "wall"):  # contact
            raise SimulationStopped(contact.stop_message(q.kind, t, q.particles, floor))
        raise SimulationStopped({
            "self_crossing": f"{t}: particle {k}'s boundary crosses itself near "
                             f"({x:.4g}, {y:.4g}) m: the solid has folded over (an element "
                             "turned inside out), so no fluid mesh can be made. A finer "
                             "solid mesh (mesh.solid_size), a smaller time.dt or "
                             "particles.law = 'neo_hookean' (SVK softens under strong "
                             "compression) may help",
            "too_close": f"{t}: particles {q.particles[0]} and {k} are closer than "
                         f"{gap:g} m (half of mesh.size_near); contact is not modelled",
            "wall": f"{t}: particle {k} reached a wall (gap < {gap:g} m)",
            "window": f"{t}: particle {k} left the channel window [{x0:g}, {x1:g}] m "
                      "(use channel.follow = true for a long run)",
        }[q.kind])

    # ------------------------------------------------------------------ one step
    def prepare(self) -> FluidLoads:
        """Mesh and factorise at t_n; the nodal forces and the rigid bodies' F0, A."""
        loops = self.loops()
        x0, x1 = self._window()
        self._check_geometry(loops, x0, x1)
        try:
            mesh = self.remesher.build(x0, x1, 0.5 * self.case.channel.height, loops,
                                       self.timings)
        except MeshingError as err:
            raise SimulationStopped(f"t = {self.t:g} s: {err}") from err
        # Poiseuille: undisturbed pressure zero at the particles' mean abscissa
        # (snapped like the geometry, so that round-off cannot change it)
        datum = float(self._snap(np.mean([p.center[0] for p in self.particles])))
        self.fluid.set_mesh(mesh, loops, (x0, x1), pressure_datum=datum)
        self.loops_now = loops
        # rigid bodies held still (but for a surface velocity of their own), deformable
        # particles at their nodes' velocity; then one solve per rigid mode
        vel = [self._held(k) for k in range(len(self.particles))]
        problems = [(vel, True), *mode_problems(
            ((i, self.particles[i]) for i in self.rigid_idx), loops)]
        results = self.fluid.solve_many(problems, keep=True)
        forces = results[0]
        F0 = A = None
        if self.rigid:
            idx = self.rigid_idx
            F0 = np.concatenate([self._wrench(forces[i], i) for i in idx])
            A = np.column_stack([np.concatenate([self._wrench(fm[k], k) for k in idx])
                                 for fm in results[1:]])
            # nodal forces of the actual (current-velocity) flow, for the deformable ones
            vr = np.concatenate([p.v for p in self.rigid])
            for fm, w in zip(results[1:], vr, strict=True):
                for k in range(len(forces)):
                    forces[k] = forces[k] + w * fm[k]
        if self.dt_stable is None:
            self.dt_stable, self.inertia_time, self.dt_stable_at_dt = self._stable_dt()
        return FluidLoads(forces, F0, A)

    def _held(self, k: int) -> np.ndarray | None:
        """Particle k's fluid Dirichlet data with the rigid bodies held still."""
        p = self.particles[k]
        if p.coupling == "rigid":
            return p.surface_velocity(self.loops_now[k])  # type: ignore[attr-defined]
        return p.loop_velocity()

    def _moving(self, k: int) -> np.ndarray | None:
        """Rigid body k's fluid Dirichlet data at its velocity; None for the others."""
        p = self.particles[k]
        if p.coupling != "rigid":
            return None
        lp = self.loops_now[k]
        v = p.mode_velocity(p.v, lp)
        slip = p.surface_velocity(lp)  # type: ignore[attr-defined]
        return v if slip is None else v + slip

    def _dirichlet(self, k: int) -> np.ndarray:
        """Particle k's fluid Dirichlet data at its current velocity (loop order)."""
        v = self._moving(k)
        if v is not None:
            return v
        held = self._held(k)
        assert held is not None
        return held

    def flux_warning(self, rec: StepRecord) -> str | None:
        """The closed channel's warning (:class:`ClosedChannelFlux`), once, or None."""
        if self.flux_check is None:
            return None
        return self.flux_check(rec.time, self.loops_now,
                               [self._dirichlet(k) for k in range(len(self.particles))],
                               self.flexible_idx, rec.interface_flux)

    def _wrench(self, f: np.ndarray, k: int) -> np.ndarray:
        return wrench(f, self.loops_now[k], self.particles[k].center)

    def _stable_dt(self) -> tuple[float, float, bool | None]:
        """The explicit scheme's estimated stable step, the deformable particles' min
        rigid-mode inertia time m/R, and (explicit scheme, time.dt above that step)
        whether time.dt itself is stable, on this mesh (:mod:`fsi.coupling.stability`): the
        fluid's resistance on their loop dofs (one Stokes solve per loop dof) against
        each solid's response to loads held over a step."""
        if not self.flexible:
            return np.inf, np.inf, None
        loops = self.loops_now
        R = stability.resistance(self.fluid, self.flexible_idx, loops)
        at, inertia = 0, np.inf
        for k, p in zip(self.flexible_idx, self.flexible, strict=True):
            n = 2 * len(loops[k])
            phi = rigid_modes(loops[k], p.center)
            inertia = min(inertia, stability.inertia_time(R[at:at + n, at:at + n], phi,
                                                          p.mass, p.inertia))
            at += n

        def response(tau: float) -> list[tuple[np.ndarray, np.ndarray]]:
            return [p.interface_response(tau) for p in self.flexible]

        dt = stability.stable_step(R, response)
        run_dt = self.case.time.dt
        ok = (stability.stable_at(R, response, run_dt)
              if self.scheme is not None and not self.strong and run_dt > dt else None)
        return dt, inertia, ok

    def record(self, loads: FluidLoads) -> StepRecord:
        """The state at t_n with the hydrodynamic loads on it."""
        wrenches = [self._wrench(loads.forces[k], k) for k in range(len(self.particles))]
        self.solve_actual()
        rows = [p.row() for p in self.particles]
        work = [np.nan] * len(self.particles)
        if self.last_coupling is not None:
            for j, k in enumerate(self.flexible_idx):
                work[k] = self.last_coupling.work[j]
        return StepRecord(
            time=self.t,
            rows=rows,
            force=wrenches,
            fluid_work=work,
            dissipation=self.fluid.dissipation(),
            interface_flux=[loop_flux(self.loops_now[k], self._dirichlet(k))
                            for k in range(len(self.particles))],
            length=[p.length for p in self.case.particles],
            dt=self.dt_prev or 0.0,
        )

    def _dt(self) -> float:
        """time.dt (adaptive: the controller's next step, landing on the field output
        times), but the last step lands on time.end exactly (shorter if dt does not
        divide it)."""
        tm = self.case.time
        dt = min(self.dt_next, tm.dt_max or np.inf) if tm.adaptive else tm.dt
        interval = self.output_interval()
        if interval > 0.0:
            to = (np.floor(self.t / interval + 1e-9) + 1.0) * interval - self.t
            if dt > to > 1e-9 * dt:
                dt = to
        left = self.end - self.t
        return left if dt > left > 1e-9 * dt else dt

    def output_interval(self) -> float:
        """Adaptive steps with field output: the field output times' spacing,
        output.every x time.dt (what fixed steps of time.dt would give); else 0."""
        out, tm = self.case.output, self.case.time
        return out.every * tm.dt if tm.adaptive and out.fields and out.every > 0 else 0.0

    def fields_due(self) -> bool:
        """Whether the state at t_n is one the fields are written at (every
        output.every steps; adaptive: at the output times)."""
        every = self.case.output.every
        if not self.case.output.fields or every <= 0:
            return False
        interval = self.output_interval()
        if interval == 0.0:
            return self.step_index % every == 0
        k = round(self.t / interval)
        return abs(self.t - k * interval) <= 1e-9 * interval

    def advance(self, loads: FluidLoads) -> None:
        """t_n -> t_n+1: the rigid bodies (implicit), then the deformable particles by
        the coupling scheme; a failed step leaves every particle at t_n. Adaptive
        (time.adaptive): a step whose local error estimate (:meth:`local_error`) is
        above time.tolerance, or whose solver or coupling fails, is taken again from
        t_n on the same mesh, shorter (by 0.9 tol/err, within 0.1-0.9: the estimate
        goes as dt where the meshes' noise or a release dominates it); the accepted one
        sets the next step, 0.8 (tol/err)^(1/3) times it (the estimate's dt^3), within
        0.2-2, not growing right after a retake. A step at time.dt_min is accepted
        whatever its estimate."""
        tm = self.case.time
        if not tm.adaptive:
            try:
                self._advance(loads, self._dt())
            except _StepFailed as failed:
                raise self._stopped(failed.cause) from failed.cause
            return
        dt_min = tm.dt_min or tm.dt / 1000.0
        retaken = False
        while True:
            dt = self._dt()
            before = self._configuration()
            logged = len(self.coupling_log)
            scheme = self.scheme.checkpoint() if self.scheme is not None else {}
            try:
                self._advance(loads, dt)
            except _StepFailed as failed:
                if dt <= dt_min * (1.0 + 1e-9) or isinstance(
                        failed.cause, SimulationStopped | StepAborted | SolverAborted):
                    raise self._stopped(failed.cause) from failed.cause
                self.dt_next = max(0.25 * dt, dt_min)
                retaken = True
                self._retried(scheme, logged, f"failed ({failed.cause})")
                continue
            err = self.local_error(before, dt)
            ratio = tm.tolerance / max(err, 1e-300)
            if err <= tm.tolerance or dt <= dt_min * (1.0 + 1e-9):
                landed = dt < self.dt_next * (1.0 - 1e-9)  # shortened to land on a time
                # the estimate's dt^3 for growth; none right after a retaken step
                grow = 1.0 if retaken else 2.0
                new = dt * min(grow, max(0.2, 0.8 * ratio ** (1.0 / 3.0)))
                if landed:
                    new = max(new, self.dt_next)
                self.dt_next = min(max(new, dt_min), tm.dt_max or np.inf)
                self.local_errors.append(err)
                return
            self._undo(dt)
            # shrink as if the estimate went as dt (the mesh-to-mesh noise in the
            # velocities and a velocity jump at a release do), not dt^3: one retake, not
            # a string of them
            self.dt_next = max(dt * min(0.9, max(0.1, 0.9 * ratio)), dt_min)
            retaken = True
            self._retried(scheme, logged, f"error estimate {err:.3g} > {tm.tolerance:g}")

    def _retried(self, scheme: dict[str, Any], logged: int, why: str) -> None:
        """A rejected adaptive step: the scheme's state and log back as at t_n."""
        if self.scheme is not None:
            self.scheme.restore_checkpoint(scheme)
        del self.coupling_log[logged:]
        self.rejected.append((self.t, why))

    def _configuration(self) -> list[tuple[np.ndarray, float, np.ndarray, float]]:
        """Each particle's (centre, angle, velocity, length) at t_n."""
        return [(p.center.copy(), float(p.angle), np.array(p.v, dtype=float),
                 float(p.shape.length))
                for p in self.particles]

    def _undo(self, dt: float) -> None:
        """Back to t_n after a step taken and then rejected."""
        self._restore_start()
        self.t -= dt
        self.dt_prev = self._kept_dt_prev
        self.step_index -= 1

    def _restore_start(self) -> None:
        """Every particle and the rigid integrator's history as :meth:`_advance` found
        them at t_n."""
        bodies, history, snaps = self._kept
        for p, snap in zip(self.flexible, snaps, strict=True):
            p.restore(snap)
        for b, state in zip(self.rigid, bodies, strict=True):
            b.restore_checkpoint(state)
        if self.integrator is not None:
            self.integrator.restore_checkpoint(history)

    def local_error(self, before: list, dt: float) -> float:
        """The step's local error estimate, as a time shift of the trajectory over the
        flow's time scale 1/gamma (gamma the velocity scale over the channel's half
        height): the largest, over the particles, of gamma |e_q| / |v_mid|, e_q =
        q_1 - q_0 - dt/2 (v_0 + v_1) the configuration's change against the trapezoidal
        rule on the velocities at both ends, for the centre and the angle, |v_mid| the
        mean of the two velocities (at least 0.01 gamma, times the length for the
        centre). For the Bathe step, q_1 - q_0 = dt/3 (v_0 + v_h + v_1), so e_q is
        dt/6 |2 v_h - v_0 - v_1|, about dt^3/24 times the third derivative of q: the
        size of the step's own second-order error, from its velocities alone (the
        accelerations carry more of the remeshing's noise). Over the velocity it is the
        time by which the step puts the particle late or early: what an orbit's period
        sums, which an angle error alone would weigh too little where the particle is
        slow.

        Not over the step's own motion (dt v): consecutive meshes' velocities differ by
        their discretisation error, which enters e_q as dt/6 times that difference; over
        dt v it would not fall with dt, and the step would shrink without end."""
        gamma = self._velocity_scale() / (0.5 * self.case.channel.height)
        err = 0.0
        for p, (c, th, v, length) in zip(self.particles, before, strict=True):
            v1 = np.asarray(p.v, dtype=float)
            mid = 0.5 * (v + v1)
            dc = p.center - c - dt * mid[:2]
            dth = float(p.angle) - th - dt * mid[2]
            speed = max(float(np.abs(mid[:2]).max()), 0.01 * gamma * length)
            rate = max(abs(float(mid[2])), 0.01 * gamma)
            err = max(err, gamma * float(np.abs(dc).max()) / speed, gamma * abs(dth) / rate)
        return err

    def _advance(self, loads: FluidLoads, dt: float) -> None:
        """One step of dt from t_n (:meth:`advance`); a failure restores every particle
        and raises :class:`_StepFailed`."""
        self._kept_dt_prev = self.dt_prev
        ratio = dt / self.dt_prev if self.dt_prev else 1.0
        t0 = time.perf_counter()
        self._kept = ([p.checkpoint() for p in self.rigid],
                      self.integrator.checkpoint() if self.integrator is not None else {},
                      [p.snapshot() for p in self.flexible])
        # the deformables' contact loads at t_n, before the rigid bodies move (the rigid
        # wrench sees the deformables at t_n too: action equals reaction)
        contact_loads = self._contact_loads()
        if self.integrator is not None:
            assert loads.F0 is not None and loads.A is not None
            self.integrator.step(loads.F0, loads.A, dt, self.t, ratio,
                                 self._contact_wrench())
        if self.scheme is not None:
            step = StepInput(self.t, dt, self.step_index, self.loops_now, loads.forces,
                             [self._moving(k) for k in range(len(self.particles))],
                             self.inertia_time, ratio, contact=contact_loads)
            try:
                result = self.scheme.advance(step)
            except (SolverError, CouplingDiverged, SimulationStopped, StepAborted,
                    np.linalg.LinAlgError) as err:
                self._restore_start()  # a failed step leaves every particle at t_n
                raise _StepFailed(err) from err
            self.last_coupling = result
            if result.iterations > 0:
                self.coupling_log.append((result.iterations, result.residual))
        self.timings.add("solid", time.perf_counter() - t0)
        self.t += dt
        self.dt_prev = dt
        self.step_index += 1

    # ------------------------------------------------------------------ contact
    def _contact_wrench(self) -> contact.ContactWrench | None:
        """The rigid bodies' contact wrench as a function of their dofs (implicit)."""
        if self.contact is None or not self.rigid:
            return None
        q = np.concatenate([p.q for p in self.rigid])
        return self.contact.rigid_wrench([p.loop_points() for p in self.particles],
                                         self.rigid_idx, q)

    def _contact_loads(self) -> list[np.ndarray] | None:
        """The deformable particles' contact loads at t_n (explicit), or None."""
        if self.contact is None:
            return None
        return self.contact.nodal_loads([p.loop_points() for p in self.particles],
                                        self.flexible_idx)

    def _stopped(self, err: Exception) -> SimulationStopped:
        if isinstance(err, SimulationStopped):
            return err
        if isinstance(err, StepAborted | SolverAborted):
            return SimulationStopped(f"t = {self.t:g} s: {self.guard.reason()}")
        if isinstance(err, CouplingDiverged):
            return SimulationStopped(f"t = {self.t:g} s: {err}")
        if self.strong:
            hint = ""
            if self.split == "load":
                ratio = self._softness()
                if ratio > 0.1:  # bending.toml at dt = 0.2 s: 0.92, the load split fails
                    hint = (f", or coupling.split = \"motion\" (the load split is in use; "
                            f"4 mu / (E dt) = {ratio:.2g}: a soft particle)")
            return SimulationStopped(
                f"t = {self.t:g} s: strongly coupled step failed: {err}; the particle "
                f"is straining too far in one step: lower time.dt{hint}")
        return SimulationStopped(
            f"t = {self.t:g} s: explicit step failed: {err}; the explicit scheme's "
            f"estimated stable step is {self.dt_stable:.3g} s: use coupling.scheme = "
            "\"strong\" or a smaller time.dt")

    def _split(self) -> str:
        """Which side takes which interface condition (case key coupling.split).

        "load": the solid takes the fluid's force, the fluid the solid's velocity, with
        the particle's rigid-mode resistance implicit in the solid (stiff or heavy
        particles). "motion": the solid takes the fluid's interface motion and returns
        its reaction, which the fluid takes as the interface force (soft particles:
        the fluid's resistance 4 mu / dt to any interface mode dwarfs the solid's E, so
        the load split would amplify every mode by ~4 mu / (E dt)). "auto" picks
        "motion" when 4 mu / (E dt) > 1 for some deformable particle.
        """
        cp = self.case.coupling
        if cp.split != "auto":
            return cp.split
        return "motion" if self._softness() > 1.0 else "load"

    def _softness(self) -> float:
        """max over the deformable particles of 4 mu / (E dt): the load split's gain on
        an interface mode (:meth:`_split`)."""
        mu, dt = self.case.flow.viscosity, self.case.time.dt
        return max(4.0 * mu / (p.youngs_modulus * dt) for p in self.flexible)

    def _velocity_scale(self) -> float:
        """A flow velocity scale for relative residuals [m/s]."""
        fl = self.case.flow
        return max(fl.wall_speed if fl.kind == "double_couette" else fl.max_speed, 1e-30)

    def checkpoint(self) -> dict[str, Any]:
        """Everything the next step needs (taken at the start of a step, before its mesh):
        see :mod:`fsi.simulation.checkpoint`."""
        last = self.last_coupling
        return {
            "t": self.t, "step_index": self.step_index, "window_center": self.window_center,
            "dt_prev": self.dt_prev,
            "dt_next": self.dt_next,
            "dt_stable": self.dt_stable,
            "inertia_time": self.inertia_time,
            "particles": [p.checkpoint() for p in self.particles],
            "integrator": self.integrator.checkpoint() if self.integrator else {},
            "scheme": self.scheme.checkpoint() if self.scheme else {},
            # the runner reads the last entry only (the whole log would grow each step)
            "coupling_log": [list(c) for c in self.coupling_log[-1:]],
            "last_coupling": None if last is None else
            {"iterations": last.iterations, "residual": last.residual, "work": last.work},
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`checkpoint`'s state."""
        self.t, self.step_index = float(state["t"]), int(state["step_index"])
        self.window_center = float(state["window_center"])
        self.dt_prev = None if state.get("dt_prev") is None else float(state["dt_prev"])
        self.dt_next = float(state.get("dt_next", self.case.time.dt))
        self.dt_stable = None if state["dt_stable"] is None else float(state["dt_stable"])
        # a checkpoint of before the interface-mode estimate: dt_stable was 3 m/R
        self.inertia_time = float(state.get("inertia_time", (
            np.inf if self.dt_stable is None else self.dt_stable / 3.0)))
        if len(state["particles"]) != len(self.particles):
            raise ValueError("the checkpoint holds another number of particles")
        for p, ps in zip(self.particles, state["particles"], strict=True):
            p.restore_checkpoint(ps)
        if self.integrator is not None:
            self.integrator.restore_checkpoint(state["integrator"])
        if self.scheme is not None:
            self.scheme.restore_checkpoint(state["scheme"])
        self.coupling_log = [(int(i), float(r)) for i, r in state["coupling_log"]]
        last = state["last_coupling"]
        self.last_coupling = None if last is None else CouplingResult(
            int(last["iterations"]), float(last["residual"]), [float(w) for w in last["work"]])

    def run(
        self,
        on_step: Callable[[StepRecord, Simulation], None] | None = None,
        end: float | None = None,
        at_step_start: Callable[[Simulation], None] | None = None,
    ) -> None:
        """Step until ``end`` (default: the case's time.end); a last record at the end.
        ``at_step_start(self)`` is called at the start of every step, before its mesh
        (where a checkpoint is taken and a stop request honoured)."""
        end = self.case.time.end if end is None else end
        self.end = end
        dt = self.case.time.dt
        first = True
        if self.integrator is not None and self.step_index == 0:
            self.integrator.impose(self.t)
        while True:
            if at_step_start is not None:
                at_step_start(self)
            loads = self.prepare()  # remesh at t_n, Stokes: nodal forces, F0 + A v
            if first and self.integrator is not None and self.step_index == 0:
                assert loads.F0 is not None and loads.A is not None
                self.integrator.initial_acceleration(loads.F0, loads.A, self.t,
                                                     self._contact_wrench())
            first = False
            rec = self.record(loads)  # the state at t_n
            if on_step is not None:
                on_step(rec, self)
            if self.t >= end - 1e-9 * dt:
                break
            self.advance(loads)  # bodies implicit, deformables by the coupling scheme

    def solve_actual(self) -> None:
        """Fluid solution for the current velocities of all particles (for output): the
        solves of :meth:`prepare` combined with the rigid velocities as weights."""
        weights = np.concatenate([[1.0], *[p.v for p in self.rigid]])
        self.fluid.combine(weights)
