"""How the deformable particles and the fluid exchange interface data in a step.

Three schemes, one interface (:class:`CouplingScheme`): ``advance(step) ->``
:class:`CouplingResult`, on the step's mesh and factorisation (paper Fig. 3.2, the
"transfer" and "solid" boxes):

- :class:`Explicit` (paper §3.3): each solid takes the fluid's force at t_n, held over
  the step; stable only below the step :mod:`fsi.coupling.stability` estimates (3 m/R for a
  stiff particle, far less for a soft one).
- :class:`LoadSplit` (strong): the fixed point on the interface velocities at
  t + dt/2 and t + dt; the solid takes the fluid's load at the iterate's velocities,
  with its own rigid-mode resistance implicit (stiff or heavy particles).
- :class:`MotionSplit` (strong): the solid takes the iterate's interface motion and
  returns its reaction, which the fluid (interfaces free) takes as the interface force
  (soft particles).

Both strong splits are a fixed point x = H(x) accelerated by IQN-ILS (:mod:`fsi.coupling.iqn`);
they differ only in H (:meth:`StrongScheme.evaluate`) and in what the solids received.
Rigid bodies are not coupled here: they enter at their velocity (their implicit
coupling is :class:`fsi.particles.rigid.RigidIntegrator`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fsi.coupling.iqn import IQNILS
from fsi.fluid.stokes import StokesSolver, total_force_torque
from fsi.geometry.kinematics import perp, procrustes, rigid_fit, rotation, turned_operator
from fsi.particles.protocols import Deformable, InterfaceLoads, InterfaceMotion, Particle
from fsi.runtime.guard import StepAborted


class CouplingDiverged(RuntimeError):
    """The strong coupling did not converge in its iterations."""


def wrench(forces: np.ndarray, points: np.ndarray, center: np.ndarray) -> np.ndarray:
    """(Fx, Fy, torque about ``center``) of nodal forces (n, 2) at ``points``."""
    F, T = total_force_torque(forces, points, center)
    return np.array([F[0], F[1], T])


Problem = tuple[list[np.ndarray | None], bool]  # (velocity per particle, walls moving)


def mode_problems(particles: Iterable[tuple[int, Particle]],
                  loops: list[np.ndarray]) -> list[Problem]:
    """The Stokes problems of the unit rigid modes (U, V, Omega) of each (index k,
    particle) on its loop k, all other boundaries still: three per particle, in order."""
    out: list[Problem] = []
    for k, p in particles:
        for c in range(3):
            vel: list[np.ndarray | None] = [None] * len(loops)
            vel[k] = p.mode_velocity(np.eye(3)[c], loops[k])
            out.append((vel, False))
    return out


@dataclass
class StepInput:
    """What the fluid gave at t_n on this step's mesh, for every particle k."""

    t: float
    dt: float
    index: int  # step counter (0: the first step)
    loops: list[np.ndarray]  # interface loops the mesh was made of
    forces: list[np.ndarray]  # nodal forces at the current velocities
    base: list[np.ndarray | None]  # fluid Dirichlet data: rigid bodies' velocity, else None
    inertia_time: float  # min m/R of the deformable particles [s] (inf: none)
    ratio: float = 1.0  # dt / the previous step's (the last step may be shorter)
    # contact loads (2n, 2) on each deformable particle (loop order of ``idx``), held
    # over the step (explicit, fsi.particles.contact), or None
    contact: list[np.ndarray] | None = None

    def contact_load(self, j: int) -> np.ndarray | float:
        """Deformable particle j's contact load (0.0 without contact)."""
        return 0.0 if self.contact is None else self.contact[j]


@dataclass
class CouplingResult:
    """What a step's coupling did, per deformable particle (loop order)."""

    iterations: int  # coupling iterations (0: explicit)
    residual: float  # final relative interface velocity residual (NaN: explicit)
    work: list[float]  # work of the fluid on each solid over the step [J/m] (NaN: explicit)
    velocity: list[np.ndarray] = field(default_factory=list)  # solid's loop velocity, t+dt
    fluid_velocity: list[np.ndarray] = field(default_factory=list)  # fluid's, at t + dt
    applied: list[np.ndarray] = field(default_factory=list)  # forces the solid took, t+dt
    geometric: list[np.ndarray] = field(default_factory=list)  # their configuration part
    background: list[np.ndarray] = field(default_factory=list)  # fluid force, solid still


class CouplingScheme:
    """Advances the deformable particles ``solids`` (indices ``idx`` among all) a step."""

    name = ""

    def __init__(self, fluid: StokesSolver, solids: list[Deformable], idx: list[int]) -> None:
        self.fluid = fluid
        self.solids = solids
        self.idx = idx

    def advance(self, step: StepInput) -> CouplingResult:
        raise NotImplementedError

    def checkpoint(self) -> dict[str, Any]:
        """The history the scheme keeps across steps."""
        return {}

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`checkpoint`'s state."""


class Explicit(CouplingScheme):
    """Each solid takes the fluid's nodal forces at t_n, held over the step (§3.3)."""

    name = "explicit"

    def advance(self, step: StepInput) -> CouplingResult:
        for j, (k, p) in enumerate(zip(self.idx, self.solids, strict=True)):
            f = step.forces[k] if step.contact is None else step.forces[k] + step.contact[j]
            p.step(step.dt, InterfaceLoads.held(f))
        return CouplingResult(0, float("nan"), [float("nan")] * len(self.solids))


@dataclass
class _Modes:
    """The deformable particles' rigid-mode data on one mesh."""

    background: list[np.ndarray]  # fluid force with the solid held still (rigid bodies moving)
    modes: list[np.ndarray]  # (3, 2n, 2) forces of the unit rigid modes
    loads: list[Any]  # the particles' implicit rigid-mode loads


class GeometricChange:
    """The change of the fluid load over the step from the change of configuration,
    extrapolated from the last two meshes as for rigid particles (second order):
    background force and rigid-mode responses at the same material nodes."""

    def __init__(self, solids: list[Deformable], now: _Modes, prev: _Modes | None,
                 ratio: float = 1.0) -> None:
        self.solids, self.now, self.prev, self.ratio = solids, now, prev, ratio

    def __call__(self, j: int, frac: float, v: np.ndarray) -> np.ndarray:
        if self.prev is None:
            return np.zeros_like(self.now.background[j])
        d_bg = self.now.background[j] - self.prev.background[j]
        d_modes = self.now.modes[j] - self.prev.modes[j]
        q = self.solids[j].rigid_rates(self.now.loads[j], v)
        if self.ratio != 1.0:
            frac = frac * self.ratio
        return frac * (d_bg + np.tensordot(q, d_modes, axes=1))


class Transfer:
    """Interface velocities between the solid at a substep time and the fluid on this
    step's (t_n) mesh.

    A velocity at t + s is attached to the material nodes, which have turned by delta
    since t_n. Imposed as is on the t_n mesh, a rigid rotation omega J R(delta) d reads
    as omega cos(delta) J d - omega sin(delta) d: a spurious dilation of rate
    omega delta = O(omega^2 dt) with a net flux (a first-order error, largest in a
    closed channel, where the pinned pressure dof absorbs it as a source). The solid's
    velocities reach the fluid as its loop's rigid motion at the rigid model's rates
    plus the deformation rate turned back (:meth:`solid_to_mesh`, the load split); the
    fluid's reach the solid as U + R(delta) (v - U), the rigid rates kept and the rest
    turned with the body (:meth:`from_mesh`, the motion split), with delta_h = dt/4
    (omega_n + omega_h) (trapezoidal), delta_1 = (dt omega_1 + 4 delta_h) / 3
    (three-point backward). The change of configuration itself is the geometric term's
    (:class:`GeometricChange`), as for rigid particles."""

    def __init__(self, solids: list[Deformable], modes: _Modes, v_now: list[np.ndarray],
                 dt: float) -> None:
        self.solids, self.loads, self.dt = solids, modes.loads, dt
        self.omega = [float(p.rigid_rates(ld, v)[2])
                      for p, ld, v in zip(solids, modes.loads, v_now, strict=True)]

    def turns(self, j: int, vh: np.ndarray, v1: np.ndarray) -> tuple[float, float]:
        """The turns delta_h, delta_1 of particle j over the substeps, from the rotation
        rates of its interface velocities vh, v1 (either frame: the rates agree)."""
        p, ld = self.solids[j], self.loads[j]
        dh = 0.25 * self.dt * (self.omega[j] + float(p.rigid_rates(ld, vh)[2]))
        d1 = (self.dt * float(p.rigid_rates(ld, v1)[2]) + 4.0 * dh) / 3.0
        return dh, d1

    def _turn(self, j: int, v: np.ndarray, delta: float) -> np.ndarray:
        U = self.solids[j].rigid_rates(self.loads[j], v)[:2]
        return U + (v - U) @ rotation(delta).T  # rows turned by +delta

    def solid_to_mesh(self, x0: np.ndarray, v0: np.ndarray, vh: np.ndarray,
                      v1: np.ndarray, x1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The substep velocities vh, v1 of a solid's loop (positions x0 at t_n, x1 at
        t + dt, velocity v0 at t_n) as the fluid takes them on the t_n mesh: the rigid
        motion of the loop's positions (its best rigid fit: centroid c, turn Delta) at
        the rates the rigid model's kinematics give, U_h = 4 (c_h - c_n)/dt - U_n,
        Omega_h = 4 Delta_h/dt - Omega_n, U_1 = (3 c_1 - 4 c_h + c_n)/dt, Omega_1 =
        (3 Delta_1 - 4 Delta_h)/dt, plus the velocity not explained by that motion's
        own secant velocities (the deformation rate), turned back by -Delta. A rigidly
        turning body gives exactly a rigid field, without the O(Omega^2 dt) dilation
        its nodal secant velocities carry."""
        dt = self.dt
        xh = x0 + 0.25 * dt * (v0 + vh)  # the trapezoidal substep, nodewise
        c0 = x0.mean(axis=0)
        d0 = x0 - c0
        U0, W0 = rigid_fit(d0, v0)
        ch, Dh = procrustes(d0, xh)
        c1, D1 = procrustes(d0, x1)
        rig_h = ch + d0 @ rotation(Dh).T
        rig_1 = c1 + d0 @ rotation(D1).T
        Jd = perp(d0)
        r0 = U0 + W0 * Jd  # v0's rigid part: the fitted motion's secant starts from it
        wh = vh - (4.0 * (rig_h - x0) / dt - r0)
        w1 = v1 - (x0 - 4.0 * rig_h + 3.0 * rig_1) / dt
        Uh, Wh = 4.0 * (ch - c0) / dt - U0, 4.0 * Dh / dt - W0
        U1, W1 = (3.0 * c1 - 4.0 * ch + c0) / dt, (3.0 * D1 - 4.0 * Dh) / dt
        return (Uh + Wh * Jd + wh @ rotation(Dh), U1 + W1 * Jd + w1 @ rotation(D1))

    def from_mesh(self, j: int, vh: np.ndarray, v1: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
        """The fluid's interface velocities on the t_n mesh as the solid's, at the
        substep times."""
        dh, d1 = self.turns(j, vh, v1)
        return self._turn(j, vh, dh), self._turn(j, v1, d1)


class StrongScheme(CouplingScheme):
    """Strongly coupled step (on this step's mesh): the fixed point on the interface
    velocities at t + dt/2 and t + dt, both Bathe substeps. Each iteration is one
    two-right-hand-side Stokes solve (the factorisation is shared by all iterations)
    and one Bathe step of every solid from the state at t; IQN-ILS accelerates it."""

    def __init__(self, fluid: StokesSolver, solids: list[Deformable], idx: list[int],
                 tolerance: float, max_iterations: int, reuse: int, velocity_scale: float,
                 on_iteration: Callable[[int, float], None] | None = None,
                 should_stop: Callable[[], bool] | None = None) -> None:
        super().__init__(fluid, solids, idx)
        # asked at every iteration (on every rank): the step is then abandoned
        self.should_stop = should_stop
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self.iqn = IQNILS(reuse)
        self.velocity_scale = velocity_scale
        # called after every coupling iteration with (iteration, residual)
        self.on_iteration = on_iteration
        self._prev: _Modes | None = None  # the last mesh's rigid-mode data
        self.transfer: Transfer | None = None  # this step's (set by advance)

    # ------------------------------------------------------------------ one step
    def advance(self, step: StepInput) -> CouplingResult:
        modes = self._rigid_modes(step)
        geometric = GeometricChange(self.solids, modes, self._prev, step.ratio)
        self._prev = modes
        self.before(step, modes)
        self._release(step, modes)
        snaps = [p.snapshot() for p in self.solids]
        sizes = [2 * len(step.loops[k]) for k in self.idx]
        v_now = [p.loop_velocity() for p in self.solids]
        self.transfer = Transfer(self.solids, modes, v_now, step.dt)
        x = _pack(v_now, v_now)
        self.iqn.start_step()
        scale = max(np.abs(x).max(), self.velocity_scale)
        for it in range(1, self.max_iterations + 1):
            vh, v1 = _unpack(x, sizes)
            for p, snap in zip(self.solids, snaps, strict=True):
                p.restore(snap)
            new_h, new_1 = self.evaluate(step, modes, geometric, vh, v1)
            hx = _pack(new_h, new_1)
            # relative to the flow's velocity scale, or the particle's own motion
            # (quiescent fluid)
            resid = float(np.abs(hx - x).max()) / max(scale, float(np.abs(hx).max()))
            if self.on_iteration is not None:
                self.on_iteration(it, resid)
            if resid <= self.tolerance:
                break
            if self.should_stop is not None and self.should_stop():
                raise StepAborted(f"stopped at coupling iteration {it}")
            x = self.iqn.update(x, hx)
        else:
            raise CouplingDiverged(
                f"strong coupling did not converge in {self.max_iterations} iterations "
                f"(residual {resid:.3g} > tolerance {self.tolerance:g}); lower time.dt or "
                "raise coupling.max_iterations")
        self.iqn.end_step()
        return self.result(step, modes, geometric, v_now, (vh, v1), (new_h, new_1), it, resid)

    def _transfer(self) -> Transfer:
        assert self.transfer is not None
        return self.transfer

    def before(self, step: StepInput, modes: _Modes) -> None:
        """Split-specific work once per mesh, before the iterations."""

    def evaluate(self, step: StepInput, modes: _Modes, geometric: GeometricChange,
                 vh: list[np.ndarray], v1: list[np.ndarray]
                 ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """H(x): the interface velocities (half, full) one fluid and solid pass gives."""
        raise NotImplementedError

    def received(self, j: int, k: int, geometric: GeometricChange, x: tuple, hx: tuple
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What solid j received at t + dt/2 and t + dt, and the velocities it moved at."""
        raise NotImplementedError

    def initial(self, p: Deformable, forces: np.ndarray) -> None:
        """The initial acceleration of a particle not yet started."""
        raise NotImplementedError

    # ------------------------------------------------------------------ parts
    def _rigid_modes(self, step: StepInput) -> _Modes:
        """Background force (walls and rigid bodies moving) and rigid-mode responses of
        every solid on this mesh: one multi-right-hand-side solve."""
        problems = [(step.base, True),
                    *mode_problems(zip(self.idx, self.solids, strict=True), step.loops)]
        res = self.fluid.solve_many(problems)
        bg, mds, loads = [], [], []
        for j, (k, p) in enumerate(zip(self.idx, self.solids, strict=True)):
            m = np.stack([res[1 + 3 * j + c][k] for c in range(3)])
            loads.append(p.rigid_mode_load(m, step.loops[k]))
            bg.append(res[0][k])
            mds.append(m)
        return _Modes(bg, mds, loads)

    def _release(self, step: StepInput, modes: _Modes) -> None:
        """Released at rest into the flow with negligible inertia (m/R < dt/20), a
        particle starts with its force-free rigid motion, which it would take up within
        ~m/R, a velocity jump no step resolves; heavier particles start at rest. Then
        the initial acceleration of particles not yet started."""
        forces = step.forces
        fresh = [not p.initialized for p in self.solids]
        if step.index == 0 and all(fresh) and step.inertia_time < step.dt / 20.0:
            for j, (k, p) in enumerate(zip(self.idx, self.solids, strict=True)):
                if not p.at_rest():
                    continue
                bg, m = modes.background[j], modes.modes[j]
                A = np.column_stack([wrench(mc, step.loops[k], p.center) for mc in m])
                q = np.linalg.solve(A, -wrench(bg, step.loops[k], p.center))
                p.set_rigid_velocity(q)
                forces[k] = bg + np.tensordot(q, m, axes=1)
        for k, p in zip(self.idx, self.solids, strict=True):
            if not p.initialized:
                self.initial(p, forces[k])

    def result(self, step: StepInput, modes: _Modes, geometric: GeometricChange,
               v_now: list[np.ndarray], x: tuple, hx: tuple, iterations: int,
               resid: float) -> CouplingResult:
        """What the solids received at t + dt, and the work the fluid did on them over
        the step (Simpson's rule on t, t + dt/2, t + dt)."""
        out = CouplingResult(iterations, resid, [], background=list(modes.background))
        for j, k in enumerate(self.idx):
            out.geometric.append(geometric(j, 1.0, hx[1][j]))
            applied_h, applied_1, wh, w1 = self.received(j, k, geometric, x, hx)
            out.applied.append(applied_1)
            p0 = float(np.sum(step.forces[k] * v_now[j]))
            ph = float(np.sum(applied_h * wh))
            p1 = float(np.sum(applied_1 * w1))
            out.work.append(step.dt / 6.0 * (p0 + 4.0 * ph + p1))
        return out

    def checkpoint(self) -> dict[str, Any]:
        """IQN-ILS's kept secants and the last mesh's background and rigid-mode forces
        (the extrapolated geometric change needs them)."""
        prev = self._prev
        modes = None if prev is None else {"background": list(prev.background),
                                           "modes": list(prev.modes)}
        return {"iqn": self.iqn.checkpoint(), "modes": modes}

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        self.iqn.restore_checkpoint(state["iqn"])
        m = state["modes"]
        self._prev = None if m is None else _Modes(list(m["background"]), list(m["modes"]), [])


class LoadSplit(StrongScheme):
    """The solid takes the fluid load at the iterate's velocities plus, implicit in its
    Newton solve, its own rigid-mode resistance (rank 3); the fluid takes the solid's
    velocities. Stiff or heavy particles (4 mu / (E dt) < 1).

    The iterate is the interface velocity on the t_n mesh (what the fluid takes); the
    solid's substep velocities come back through :meth:`Transfer.solid_to_mesh`, so the
    secant velocities of a turning stiff body never reach the fluid as a dilation."""

    name = "load"

    def initial(self, p: Deformable, forces: np.ndarray) -> None:
        p.initialize(forces)  # a(0) from the fluid load at the current velocity

    def evaluate(self, step: StepInput, modes: _Modes, geometric: GeometricChange,
                 vh: list[np.ndarray], v1: list[np.ndarray]
                 ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        vel_h, vel_1 = list(step.base), list(step.base)
        for j, k in enumerate(self.idx):
            vel_h[k], vel_1[k] = vh[j], v1[j]
        fh, f1 = self.fluid.solve_many([(vel_h, True), (vel_1, True)])
        self._fluid = (fh, f1)
        new_h, new_1, solid_h, solid_1 = [], [], [], []
        for j, (k, p) in enumerate(zip(self.idx, self.solids, strict=True)):
            c = step.contact_load(j)  # contact, explicit
            # the implicit part acts on the rigid rates only, which the two frames share
            loads = InterfaceLoads(fh[k] + geometric(j, 0.5, vh[j]) + c,
                                   f1[k] + geometric(j, 1.0, v1[j]) + c,
                                   modes.loads[j], (vh[j], v1[j]))
            x0, v0 = p.loop_points(), p.loop_velocity()
            res = p.step(step.dt, loads)
            solid_h.append(res.v_half)
            solid_1.append(res.v_full)
            a, b = self._transfer().solid_to_mesh(x0, v0, res.v_half, res.v_full,
                                                  p.loop_points())
            new_h.append(a)
            new_1.append(b)
        self._solid = (solid_h, solid_1)
        return new_h, new_1

    def received(self, j: int, k: int, geometric: GeometricChange, x: tuple, hx: tuple
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        p = self.solids[j]
        fh, f1 = self._fluid
        (vh, v1), (new_h, new_1) = x, hx
        load = geometric.now.loads[j]
        applied_1 = f1[k] + geometric(j, 1.0, v1[j]) + p.rigid_mode_force(
            load, new_1[j] - v1[j])
        applied_h = fh[k] + geometric(j, 0.5, vh[j]) + p.rigid_mode_force(
            load, new_h[j] - vh[j])
        solid_h, solid_1 = self._solid
        return applied_h, applied_1, solid_h[j], solid_1[j]

    def result(self, *args: Any, **kwargs: Any) -> CouplingResult:
        out = super().result(*args, **kwargs)
        x = args[4]
        out.velocity, out.fluid_velocity = list(self._solid[1]), list(x[1])
        return out


class MotionSplit(StrongScheme):
    """The solid takes the iterate's interface motion and returns its reaction; the
    fluid (interfaces free, its second factorisation) takes that as the interface
    force. Soft particles: the fluid's resistance 4 mu / dt to any interface mode
    dwarfs the solid's E, which would amplify every mode in the load split.

    The fluid's interface condition is Robin, f + Z v = r(v*) + Z v* with v* the iterate,
    so Z cancels at the fixed point, and Z the solid's own answer to a loop velocity:
    its first substep's Dirichlet-to-Neumann map (:meth:`Deformable.loop_impedance`),
    kept between the points of each interface edge (the fluid matrix's room). It carries
    the inertia of the whole body, interior included, to the loop. Without it a heavy
    particle's inertia, which the fluid (Neumann) does not see, is handed back each
    iteration with the gain ~4 m/(R dt) on its rigid and long bending modes; with the
    lumped mass of the loop nodes alone (4 m_i/dt: 9 % of the paper fibre's mass) the
    linearised iteration's spectral radius is 0.53, with the edge-kept map 0.033. The
    second substep's reaction also depends on the half-step velocity (Z_1h): the fluid
    solves the half step first and hands the second substep r_1 + Z_1h (v_h - v_h*)
    (block Gauss-Seidel; without it the half step's error comes back in the full step's
    at O(1)). The iterate is the interface velocity on the t_n mesh; the solid takes it
    through :meth:`Transfer.from_mesh`."""

    name = "motion"

    def __init__(self, *args: Any, refresh: int = 1, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # the maps are computed every `refresh` steps (and when dt changes) and turned
        # with each solid's rigid fit between (coupling.impedance_every)
        self.refresh = refresh
        self._maps: list[list[np.ndarray]] | None = None  # per solid (Z_hh, Z_1h)
        self._maps_dt = 0.0
        self._maps_angle: list[float] = []
        self._age = 0  # steps the kept maps have served

    def before(self, step: StepInput, modes: _Modes) -> None:
        if self._maps is None or self._age >= self.refresh or step.dt != self._maps_dt:
            # (Z_hh, Z_1h): the half step's map factorised with the fluid, the second
            # substep's dependence on the half step (Z_11 is not needed)
            self._maps = [list(p.loop_impedance(step.dt)[:2]) for p in self.solids]
            self._maps_dt, self._age = step.dt, 0
            self._maps_angle = [float(p.angle) for p in self.solids]
        self._age += 1
        imp = [[turned_operator(z, p.angle - a) for z in maps] for p, a, maps in
               zip(self.solids, self._maps_angle, self._maps, strict=True)]
        self.fluid.factor_free(self.idx, [z[0] for z in imp])
        self._cross = [z[1] for z in imp]

    def checkpoint(self) -> dict[str, Any]:
        """The strong scheme's, and the kept Dirichlet-to-Neumann maps."""
        out = super().checkpoint()
        # kept only if the next step may use them (refresh 1: it computes its own)
        out["maps"] = None if self._maps is None or self.refresh == 1 else {
            "maps": [m for maps in self._maps for m in maps], "dt": self._maps_dt,
            "angle": list(self._maps_angle), "age": self._age}
        return out

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        super().restore_checkpoint(state)
        kept = state.get("maps")
        if kept is None:
            self._maps = None
            return
        flat = [np.array(m) for m in kept["maps"]]
        self._maps = [flat[i : i + 2] for i in range(0, len(flat), 2)]
        self._maps_dt, self._age = float(kept["dt"]), int(kept["age"])
        self._maps_angle = [float(a) for a in kept["angle"]]

    def initial(self, p: Deformable, forces: np.ndarray) -> None:
        # soft particle: the load's local imbalance at release relaxes on the viscous
        # time mu/E, not through inertia; an a(0) balancing it (M a = imbalance, M tiny)
        # would hand the whole imbalance to the first substep again: start from a(0) = 0
        p.initialize(None)

    def evaluate(self, step: StepInput, modes: _Modes, geometric: GeometricChange,
                 vh: list[np.ndarray], v1: list[np.ndarray]
                 ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        need_h, need_1, react, solid = [], [], [], []
        for j, p in enumerate(self.solids):
            sh, s1 = self._transfer().from_mesh(j, vh[j], v1[j])
            solid.append((sh, s1))
            res = p.step(step.dt, motion=InterfaceMotion(sh, s1))
            assert res.reactions is not None
            rh, r1 = res.reactions
            react.append(r1)
            # the fluid on this mesh must supply the reaction less the extrapolated
            # geometric change and the contact load (explicit)
            c = step.contact_load(j)
            need_h.append(rh - geometric(j, 0.5, vh[j]) - c)
            need_1.append(r1 - geometric(j, 1.0, v1[j]) - c)
        self._solid = (need_h, react, solid)
        [new_h] = self.fluid.solve_free([(step.base, True, need_h)], reference=[list(vh)])
        # the second substep's reaction at the fluid's new half-step velocity (block
        # Gauss-Seidel: the half-step error would otherwise come back in it at ~O(1))
        need_1 = [n1 + (z @ (a - b).ravel()).reshape(-1, 2)
                  for n1, z, a, b in zip(need_1, self._cross, new_h, vh, strict=True)]
        [new_1] = self.fluid.solve_free([(step.base, True, need_1)], reference=[list(v1)])
        return new_h, new_1

    def received(self, j: int, k: int, geometric: GeometricChange, x: tuple, hx: tuple
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        need_h, react, solid = self._solid
        (vh, v1) = x
        return need_h[j] + geometric(j, 0.5, vh[j]), react[j], solid[j][0], solid[j][1]

    def result(self, *args: Any, **kwargs: Any) -> CouplingResult:
        out = super().result(*args, **kwargs)
        hx = args[5]
        out.velocity = [s[1] for s in self._solid[2]]
        out.fluid_velocity = list(hx[1])
        return out


def _pack(halves: list[np.ndarray], fulls: list[np.ndarray]) -> np.ndarray:
    return np.concatenate([a.ravel() for a in halves] + [b.ravel() for b in fulls])


def _unpack(x: np.ndarray, sizes: list[int]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    parts = np.split(x, np.cumsum(sizes + sizes)[:-1])
    m = len(sizes)
    return ([q.reshape(-1, 2) for q in parts[:m]], [q.reshape(-1, 2) for q in parts[m:]])
