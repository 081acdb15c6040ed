"""The time loop: remesh, fluid, transfer, particles, output (paper Fig. 3.2).

Per step, on the configuration at t_n:
  1. gmsh builds the fluid mesh around every particle's current interface loop;
  2. one factorisation of the Stokes matrix on it;
  3. a solve with the walls moving and the flexible (svk) particles at their
     current surface velocity, the rigid particles held still (F0), plus one
     solve per rigid mode (the resistance A): F_rigid(v) = F0 + A v;
  4. rigid particles advance implicitly (:mod:`fsi.rigid`); svk particles take a
     Bathe step under the interface forces (explicit staggered scheme, paper §3.3).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from mpi4py import MPI

import numpy as np

from fsi import flows, polygon
from fsi.case import Case
from fsi.fluid import StokesSolver, total_force_torque
from fsi.iqn import IQNILS
from fsi.linalg import SolverError
from fsi.remesh import MeshingError, MeshSizes, Remesher, Timings, straighten
from fsi.rigid import RigidIntegrator, RigidParticle
from fsi.svk_particle import SVKParticle, n_boundary


class SimulationStopped(RuntimeError):
    """The run cannot continue (results so far are kept)."""


@dataclass
class StepRecord:
    """What one step measured, per particle (SI)."""

    time: float
    center: list[np.ndarray]
    angle: list[float]
    velocity: list[np.ndarray]  # (vx, vy, omega)
    acceleration: list[np.ndarray]  # (ax, ay, alpha)
    force: list[np.ndarray]  # (fx, fy, torque), hydrodynamic, per unit depth
    deformation: list[float]
    end_to_end: list[np.ndarray]  # tip-to-tip vector of the long axis [m]
    elastic_energy: list[float]  # J/m
    kinetic_energy: list[float]  # J/m
    fluid_work: list[float]  # work of the fluid on the particle over the last step [J/m]
    dissipation: float  # viscous dissipation rate of the whole fluid at this time [W/m]


def make_particles(case: Case, comm: MPI.Comm) -> list:
    """The case's particles as rigid or svk models."""
    out: list = []
    for k, p in enumerate(case.particles):
        shape = p.shape_object()
        q = np.array([p.center[0], p.center[1], np.radians(p.angle)])
        if p.model == "rigid":
            n = n_boundary(shape.perimeter(), case.mesh.size_near)
            out.append(RigidParticle(shape, p.density, n, q))
        else:
            out.append(SVKParticle.from_case(p, case.mesh, comm, f"fsi_svk_{k}_"))
    return out


class Simulation:
    """A case being run: owns the remesher, the fluid solver and the particles."""

    def __init__(self, case: Case, comm: MPI.Comm = MPI.COMM_WORLD) -> None:
        self.case = case
        self.comm = comm
        self.timings = Timings()
        fl = case.flow
        self.flow = flows.make(fl.kind, fl.viscosity, case.channel.height, fl.wall_speed,
                               fl.max_speed)
        m = case.mesh
        # mesh.curved = false is handled by straightening the loops (see loops())
        self.remesher = Remesher(comm, MeshSizes(m.size_near, m.size_far, m.refine_distance))
        self.fluid = StokesSolver(comm, self.flow, self.timings)
        self.particles = make_particles(case, comm)
        self.rigid_idx = [k for k, p in enumerate(self.particles) if p.model == "rigid"]
        self.flexible_idx = [k for k, p in enumerate(self.particles) if p.model != "rigid"]
        self.rigid = [self.particles[k] for k in self.rigid_idx]
        self.flexible = [self.particles[k] for k in self.flexible_idx]
        self.integrator = RigidIntegrator(self.rigid) if self.rigid else None
        self.strong = case.coupling.scheme == "strong" and bool(self.flexible)
        self.iqn = IQNILS(case.coupling.reuse) if self.strong else None
        self.split = self._split() if self.strong else None
        self.coupling_log: list[tuple[int, float]] = []  # (iterations, residual) per step
        # strong coupling: called after every coupling iteration with (iteration,
        # residual), e.g. to report a slow step
        self.on_iteration: Callable[[int, float], None] | None = None
        self._geo_prev: list | None = None  # strong: last mesh's background/mode forces
        self.t = 0.0
        self.step_index = 0
        self.window_center = 0.0
        self.dt_stable: float | None = None

    def close(self) -> None:
        self.fluid.destroy()
        self.remesher.close()

    # ------------------------------------------------------------------ geometry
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
        """Stop (cleanly) where no fluid mesh can be made: a boundary crossing itself
        (gmsh then never returns) or another, a wall or the window's end too close."""
        h = 0.5 * self.case.channel.height
        gap = 0.5 * self.case.mesh.size_near
        for k, lp in enumerate(loops):
            # the curved boundary (all loop points) and the polygon gmsh meshes (vertices)
            for pts in (lp, lp[0::2]):
                if len(hit := polygon.crossings(pts)):
                    x, y = pts[hit[0, 0]]
                    raise SimulationStopped(
                        f"t = {self.t:g} s: particle {k}'s boundary crosses itself near "
                        f"({x:.4g}, {y:.4g}) m: the solid has folded over (an element "
                        "turned inside out), so no fluid mesh can be made. A finer solid "
                        "mesh (mesh.solid_size), a smaller time.dt or particles.law = "
                        "'neo_hookean' (SVK softens under strong compression) may help")
        for k in range(len(loops)):
            for j in range(k):
                if polygon.distance(loops[k], loops[j]) < gap:
                    raise SimulationStopped(
                        f"t = {self.t:g} s: particles {j} and {k} are closer than "
                        f"{gap:g} m (half of mesh.size_near); contact is not modelled")
        for k, lp in enumerate(loops):
            if lp[:, 1].max() > h - gap or lp[:, 1].min() < -h + gap:
                raise SimulationStopped(
                    f"t = {self.t:g} s: particle {k} reached a wall (gap < {gap:g} m)")
            if lp[:, 0].min() < x0 + gap or lp[:, 0].max() > x1 - gap:
                raise SimulationStopped(
                    f"t = {self.t:g} s: particle {k} left the channel window "
                    f"[{x0:g}, {x1:g}] m (use channel.follow = true for a long run)")

    # ------------------------------------------------------------------ one step
    def prepare(self) -> tuple[list[np.ndarray], np.ndarray | None, np.ndarray | None]:
        """Mesh and factorise at t_n; return nodal forces and the rigid F0, A."""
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
        vel = [None if p.model == "rigid" else p.loop_velocity(lp)
               for p, lp in zip(self.particles, loops, strict=True)]
        problems = [(vel, True)]
        for i in self.rigid_idx:
            for c in range(3):
                mode = [None] * len(self.particles)
                mode[i] = self.particles[i].mode_velocity(np.eye(3)[c], loops[i])
                problems.append((mode, False))
        results = self.fluid.solve_many(problems, keep=True)
        forces = results[0]
        F0 = A = None
        if self.rigid:
            idx = self.rigid_idx
            F0 = np.concatenate([self._wrench(forces[i], i) for i in idx])
            A = np.column_stack([np.concatenate([self._wrench(fm[k], k) for k in idx])
                                 for fm in results[1:]])
            # nodal forces of the actual (current-velocity) flow, for the flexible ones
            vr = np.concatenate([p.v for p in self.rigid])
            for fm, w in zip(results[1:], vr, strict=True):
                for k in range(len(forces)):
                    forces[k] = forces[k] + w * fm[k]
        if self.dt_stable is None:
            self.dt_stable = self._stable_dt()
        return forces, F0, A

    def _wrench(self, f: np.ndarray, k: int) -> np.ndarray:
        F, T = total_force_torque(f, self.loops_now[k], self.particles[k].center)
        return np.array([F[0], F[1], T])

    def _stable_dt(self) -> float:
        """The explicit scheme's stable step 3 m/R, min over the svk particles.

        Rigid-mode test equation m a = -R v with the fluid's force taken at v_n and held
        over the step. Bathe's first substep (trapezoidal) uses the acceleration a_n of
        the previous step, so with x = R dt / m:
        v_{n+1/2} = v_n - x/4 (v_{n-1} + v_n), 3 v_{n+1} = 4 v_{n+1/2} - v_n - x v_n,
        i.e. v_{n+1} = (1 - 2x/3) v_n - (x/3) v_{n-1}. By the Jury conditions
        (|x/3| < 1, x > 0, 2 - x/3 > 0) it is stable iff x < 3: dt < 3 m/R, 1.5 times
        forward Euler's 2 m/R. R/m is the largest eigenvalue of M^-1 R over the three
        rigid modes (R from one multi-right-hand-side solve, M = diag(m, m, I))."""
        if not self.flexible:
            return np.inf
        n = len(self.particles)
        problems = []
        for k, p in zip(self.flexible_idx, self.flexible, strict=True):
            for c in range(3):
                vel = [None] * n
                vel[k] = p.mode_velocity(np.eye(3)[c], self.loops_now[k])
                problems.append((vel, False))
        res = self.fluid.solve_many(problems)
        best = np.inf
        for j, (k, p) in enumerate(zip(self.flexible_idx, self.flexible, strict=True)):
            R = np.column_stack([-self._wrench(res[3 * j + c][k], k) for c in range(3)])
            s = 1.0 / np.sqrt(np.array([p.mass, p.mass, p.inertia]))
            rate = float(np.linalg.eigvalsh(0.5 * (R + R.T) * np.outer(s, s)).max())
            best = min(best, 3.0 / rate)
        return best

    def record(self, forces: list[np.ndarray], F0: np.ndarray | None,
               A: np.ndarray | None) -> StepRecord:
        """The state at t_n with the hydrodynamic loads on it."""
        wrenches = [self._wrench(forces[k], k) for k in range(len(self.particles))]
        self.solve_actual()
        energies = [p.energies() for p in self.particles]
        work = [np.nan] * len(self.particles)
        if self.strong and self.step_index > 0:
            for j, k in enumerate(self.flexible_idx):
                work[k] = self.last_coupling["work"][j]
        return StepRecord(
            time=self.t,
            center=[p.center for p in self.particles],
            angle=[p.angle for p in self.particles],
            velocity=[p.v.copy() for p in self.particles],
            acceleration=[p.a.copy() for p in self.particles],
            force=wrenches,
            deformation=[p.deformation() for p in self.particles],
            end_to_end=[p.end_to_end() for p in self.particles],
            elastic_energy=[e[0] for e in energies],
            kinetic_energy=[e[1] for e in energies],
            fluid_work=work,
            dissipation=self.fluid.dissipation(),
        )

    def advance(self, forces: list[np.ndarray], F0: np.ndarray | None,
                A: np.ndarray | None) -> None:
        dt = self.case.time.dt
        t0 = time.perf_counter()
        if self.integrator is not None:
            self.integrator.step(F0, A, dt)
        start = [p.snapshot() for p in self.flexible]
        try:
            if self.strong:
                self._advance_strong(dt, forces)
            else:
                for k, p in zip(self.flexible_idx, self.flexible, strict=True):
                    p.step(forces[k], dt)
        except (SolverError, SimulationStopped) as err:
            for p, snap in zip(self.flexible, start, strict=True):
                p.restore(snap)  # a failed step leaves the solids as they were at t
            if isinstance(err, SimulationStopped):
                raise
            if self.strong:
                raise SimulationStopped(
                    f"t = {self.t:g} s: strongly coupled step failed: {err}; the particle "
                    "is straining too far in one step: lower time.dt") from err
            raise SimulationStopped(
                f"t = {self.t:g} s: explicit step failed: {err}; the explicit scheme "
                f"is stable only for dt below ~3 m/R = {self.dt_stable:.3g} s") from err
        self.timings.add("solid", time.perf_counter() - t0)
        self.t += dt
        self.step_index += 1

    def _geometry(self) -> tuple[list, list, list, Callable]:
        """Rigid-mode data of the svk particles on this step's mesh, for both splits.

        Returns the Dirichlet velocities of the other particles (rigid ones at their
        velocity), the rank-3 rigid-mode loads (F, Q) per svk particle, its background
        force and rigid-mode responses on this mesh, and ``geometric(j, frac, v)``: the
        change of the fluid load over the step from the change of configuration,
        extrapolated from the last two meshes as for rigid particles (second order):
        background force and rigid-mode responses at the same material nodes.
        """
        loops = self.loops_now
        n = len(self.particles)
        base = [p.loop_velocity(lp) if p.model == "rigid" else None
                for p, lp in zip(self.particles, loops, strict=True)]
        problems = [(base, True)]  # background: walls (and rigid particles) moving
        for k in self.flexible_idx:
            for c in range(3):
                vel = [None] * n
                vel[k] = self.particles[k].mode_velocity(np.eye(3)[c], loops[k])
                problems.append((vel, False))
        res = self.fluid.solve_many(problems)
        lowrank, geo = [], []
        for j, (k, p) in enumerate(zip(self.flexible_idx, self.flexible, strict=True)):
            modes = [res[1 + 3 * j + c][k] for c in range(3)]
            F = np.column_stack([p.embed(m) for m in modes])
            Q = p.rigid_fit_rows(loops[k])
            lowrank.append((F, Q))
            geo.append((res[0][k], np.stack(modes)))
        prev, self._geo_prev = self._geo_prev, geo

        def geometric(j: int, frac: float, v: np.ndarray) -> np.ndarray:
            if prev is None:
                return np.zeros_like(geo[j][0])
            d_bg = geo[j][0] - prev[j][0]
            d_modes = geo[j][1] - prev[j][1]
            q = lowrank[j][1] @ self.flexible[j].embed(v)
            return frac * (d_bg + np.tensordot(q, d_modes, axes=1))
        return base, lowrank, geo, geometric

    def _split(self) -> str:
        """Which side takes which interface condition (case key coupling.split).

        "load": the solid takes the fluid's force, the fluid the solid's velocity, with
        the particle's rigid-mode resistance implicit in the solid (stiff or heavy
        particles). "motion": the solid takes the fluid's interface motion and returns
        its reaction, which the fluid takes as the interface force (soft particles:
        the fluid's resistance 4 mu / dt to any interface mode dwarfs the solid's E, so
        the load split would amplify every mode by ~4 mu / (E dt)). "auto" picks
        "motion" when 4 mu / (E dt) > 1 for some svk particle.
        """
        cp = self.case.coupling
        if cp.split != "auto":
            return cp.split
        mu, dt = self.case.flow.viscosity, self.case.time.dt
        ratio = max(4.0 * mu / (p.solver.material.youngs_modulus * dt) for p in self.flexible)
        return "motion" if ratio > 1.0 else "load"

    def _advance_strong(self, dt: float, forces: list[np.ndarray]) -> None:
        """Strongly coupled step for the svk particles (on this step's mesh).

        Unknowns: the interface velocities at t + dt/2 and t + dt, both Bathe substeps.
        Each iteration is one two-right-hand-side Stokes solve (the factorisation is
        shared by all iterations) and one Bathe step of every svk particle from the
        state at t. IQN-ILS accelerates the fixed point. With split "load" the solid
        takes the fluid load at the iterate's velocities plus, implicit in its Newton
        solve, its own rigid-mode resistance (rank 3); with split "motion" the solid
        takes the iterate's interface motion, and the fluid (interfaces free, second
        factorisation) the solid's reaction. Rigid particles enter at their velocity.
        """
        loops = self.loops_now
        cp = self.case.coupling
        split = self.split
        base, lowrank, geo, geometric = self._geometry()
        if split == "motion":
            self.fluid.factor_free(self.flexible_idx)
        fresh = [not p.solver.accelerated for p in self.flexible]
        if self.step_index == 0 and all(fresh) and self.dt_stable / 3.0 < dt / 20.0:
            # released at rest into the flow, inertia negligible (m/R < dt/20): start
            # with the force-free rigid motion, which the particle takes up within
            # ~m/R, a velocity jump no step resolves; heavier particles start at rest
            for j, (k, p) in enumerate(zip(self.flexible_idx, self.flexible, strict=True)):
                if np.any(p.solver.v.x.array):
                    continue
                bg, modes = geo[j]
                A = np.column_stack([self._wrench(m, k) for m in modes])
                q = np.linalg.solve(A, -self._wrench(bg, k))
                p.set_rigid_velocity(q)
                forces[k] = bg + np.tensordot(q, modes, axes=1)
        for k, p in zip(self.flexible_idx, self.flexible, strict=True):
            if not p.solver.accelerated:
                if split == "motion":
                    # soft particle: the load's local imbalance at release relaxes on
                    # the viscous time mu/E, not through inertia; an a(0) balancing it
                    # (M a = imbalance, M tiny) would hand the whole imbalance to the
                    # first substep again, so start from a(0) = 0
                    p.solver.a.x.array[:] = 0.0
                    p.solver.accelerated = True
                else:  # a(0) from the fluid load at the current velocity
                    p.set_loads(forces[k])
                    p.solver.initialize_acceleration()
        snaps = [p.snapshot() for p in self.flexible]
        sizes = [2 * len(loops[k]) for k in self.flexible_idx]

        def pack(halves: list[np.ndarray], fulls: list[np.ndarray]) -> np.ndarray:
            return np.concatenate([a.ravel() for a in halves] + [b.ravel() for b in fulls])

        def unpack(x: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
            parts = np.split(x, np.cumsum(sizes + sizes)[:-1])
            m = len(sizes)
            return ([q.reshape(-1, 2) for q in parts[:m]], [q.reshape(-1, 2) for q in parts[m:]])

        v_now = [p.loop_velocity() for p in self.flexible]
        x = pack(v_now, v_now)
        self.iqn.start_step()
        scale = max(np.abs(x).max(), self._velocity_scale())
        for it in range(1, cp.max_iterations + 1):
            vh, v1 = unpack(x)
            if split == "load":
                vel_h, vel_1 = list(base), list(base)
                for j, k in enumerate(self.flexible_idx):
                    vel_h[k], vel_1[k] = vh[j], v1[j]
                fh, f1 = self.fluid.solve_many([(vel_h, True), (vel_1, True)])
                new_h, new_1 = [], []
                for j, (k, p) in enumerate(zip(self.flexible_idx, self.flexible, strict=True)):
                    p.restore(snaps[j])
                    F, Q = lowrank[j]
                    refs = (p.embed(vh[j]), p.embed(v1[j]))
                    a, b = p.step_substep_loads(fh[k] + geometric(j, 0.5, vh[j]),
                                                f1[k] + geometric(j, 1.0, v1[j]), dt,
                                                (F, Q, refs))
                    new_h.append(a)
                    new_1.append(b)
            else:
                need_h, need_1, react = [], [], []
                for j, p in enumerate(self.flexible):
                    p.restore(snaps[j])
                    rh, r1 = p.step_prescribed(vh[j], v1[j], dt)
                    react.append(r1)
                    # the fluid on this mesh must supply the reaction less the
                    # extrapolated geometric change
                    need_h.append(rh - geometric(j, 0.5, vh[j]))
                    need_1.append(r1 - geometric(j, 1.0, v1[j]))
                new_h, new_1 = self.fluid.solve_free([(base, True, need_h),
                                                      (base, True, need_1)])
            hx = pack(new_h, new_1)
            # relative to the flow's velocity scale, or the particle's own motion
            # (quiescent fluid)
            resid = float(np.abs(hx - x).max()) / max(scale, float(np.abs(hx).max()))
            iterations = it
            if self.on_iteration is not None:
                self.on_iteration(it, resid)
            if resid <= cp.tolerance:
                break
            x = self.iqn.update(x, hx)
        else:
            raise SimulationStopped(
                f"t = {self.t:g} s: strong coupling did not converge in {cp.max_iterations} "
                f"iterations (residual {resid:.3g} > tolerance {cp.tolerance:g}); "
                "lower time.dt or raise coupling.max_iterations")
        self.iqn.end_step()
        self.coupling_log.append((iterations, resid))
        # what the solids received at t + dt, and the work the fluid did on them over
        # the step (Simpson's rule on t, t + dt/2, t + dt)
        applied, geometry, work = [], [], []
        for j, (k, p) in enumerate(zip(self.flexible_idx, self.flexible, strict=True)):
            geometry.append(geometric(j, 1.0, new_1[j]))
            if split == "load":
                F, Q = lowrank[j]
                corr = F @ (Q @ (p.embed(new_1[j]) - p.embed(v1[j])))
                corr_h = F @ (Q @ (p.embed(new_h[j]) - p.embed(vh[j])))
                applied.append(f1[k] + geometric(j, 1.0, v1[j]) + p.restrict(corr))
                applied_h = fh[k] + geometric(j, 0.5, vh[j]) + p.restrict(corr_h)
                wh, w1 = new_h[j], new_1[j]
            else:
                applied.append(react[j])
                applied_h = need_h[j] + geometric(j, 0.5, vh[j])
                wh, w1 = vh[j], v1[j]
            p0 = float(np.sum(forces[k] * v_now[j]))
            ph = float(np.sum(applied_h * wh))
            p1 = float(np.sum(applied[-1] * w1))
            work.append(dt / 6.0 * (p0 + 4.0 * ph + p1))
        self.last_coupling = {"velocity": new_1 if split == "load" else v1,
                              "fluid_velocity": v1 if split == "load" else new_1,
                              "applied": applied, "geometric": geometry,
                              "background": [g[0] for g in geo], "work": work}

    def _velocity_scale(self) -> float:
        """A flow velocity scale for relative residuals [m/s]."""
        fl = self.case.flow
        return max(fl.wall_speed if fl.kind == "double_couette" else fl.max_speed, 1e-30)

    def run(
        self,
        on_step: Callable[[StepRecord, Simulation], None] | None = None,
        end: float | None = None,
    ) -> None:
        """Step until ``end`` (default: the case's time.end); a last record at the end."""
        end = self.case.time.end if end is None else end
        dt = self.case.time.dt
        first = True
        while True:
            forces, F0, A = self.prepare()
            if first and self.integrator is not None and self.step_index == 0:
                self.integrator.initial_acceleration(F0, A)
            first = False
            rec = self.record(forces, F0, A)
            if on_step is not None:
                on_step(rec, self)
            if self.t >= end - 1e-9 * dt:
                break
            self.advance(forces, F0, A)

    def solve_actual(self) -> None:
        """Fluid solution for the current velocities of all particles (for output): the
        solves of :meth:`prepare` combined with the rigid velocities as weights."""
        weights = np.concatenate([[1.0], *[p.v for p in self.rigid]])
        self.fluid.combine(weights)
