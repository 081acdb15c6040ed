"""The coupling schemes against a fake fluid and a fake particle with an exact answer,
no FEM, in milliseconds.

The fake particle is a ring of point masses m, each on a spring k to its rest place;
the fake fluid pulls every node with a drag c towards the uniform stream U (the walls
moving) and takes a free interface's load as the velocity that drag gives. Every node
then obeys m u'' + c u' + k u = c U. From a state moving at V0 whose acceleration is
zero (u0 = c (U - V0) / k, so that every scheme's a(0) is the consistent one):

- a strong split's fixed point is the monolithic Bathe step of that equation (Eq. 3.15,
  the drag implicit in both substeps): the same numbers to the coupling tolerance, and
  second order in dt against the exact solution;
- the explicit scheme is Bathe with the drag at t_n held over the step: first order.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from fsi.coupling.contracts import (
    FreeProblem,
    LoadCoupled,
    MotionCoupled,
    Problem,
    StepInput,
    require,
)
from fsi.coupling.explicit import Explicit
from fsi.coupling.load_split import LoadSplit
from fsi.coupling.motion_split import MotionSplit
from fsi.coupling.rigid_modes import RigidModes, deformable_modes
from fsi.coupling.strong import StepContext, StrongScheme
from fsi.coupling.transfer import GeometricChange, Transfer
from fsi.fluid.interface import loop_normals
from fsi.geometry.kinematics import (
    perp,
    procrustes,
    rigid_fit,
    rigid_modes,
    rigid_velocity,
    rotation,
)
from fsi.particles.protocols import InterfaceLoads, InterfaceMotion, InterfaceStep, ParticleRow

M, C, K, U = 2.0, 3.0, 5.0, np.array([0.7, -0.2])  # per node: kg, N s/m, N/m, m/s
V0 = np.array([-0.3, 0.5])  # the start's velocity [m/s]
U0 = C * (U - V0) / K  # and displacement [m]: m a(0) = c (U - V0) - k u0 = 0
NODES = 8


def exact(t: float) -> np.ndarray:
    """u(t) of m u'' + c u' + k u = c U from u0, V0 (underdamped here)."""
    s = C / (2.0 * M)
    w = np.sqrt(K / M - s * s)
    u_inf = C * U / K
    w0 = U0 - u_inf
    return u_inf + np.exp(-s * t) * (w0 * np.cos(w * t) + (V0 + s * w0) / w * np.sin(w * t))


class DragFluid:
    """f = -c (v - U) at every loop node (U where the walls move, else 0); a free loop
    with Robin impedance Z moves at v with c (v - U) + Z v = -f + Z v*."""

    def __init__(self) -> None:
        self.free: list[int] = []
        self.robin: list[np.ndarray] | None = None
        self.solves = 0

    def background(self, k: int, walls: bool) -> np.ndarray:
        """The undisturbed velocity at particle k's loop nodes (here uniform)."""
        return U if walls else np.zeros(2)

    def solve_many(self, problems: list[Problem], keep: bool = False
                   ) -> list[list[np.ndarray]]:
        self.solves += len(problems)
        out = []
        for vel, walls in problems:
            out.append([-C * ((np.zeros((NODES, 2)) if v is None else v)
                              - self.background(k, walls)) for k, v in enumerate(vel)])
        return out

    def factor_free(self, free: list[int], robin: list[np.ndarray] | None = None) -> None:
        self.free, self.robin = list(free), robin

    def solve_free(self, problems: list[FreeProblem],
                   reference: list[list[np.ndarray]] | None = None
                   ) -> list[list[np.ndarray]]:
        self.solves += len(problems)
        assert self.robin is not None and reference is not None
        out = []
        for (_, walls, forces), refs in zip(problems, reference, strict=True):
            sol = []
            for k, f, Z, vstar in zip(self.free, forces, self.robin, refs, strict=True):
                bg = self.background(k, walls)
                rhs = (C * bg - f).ravel() + Z @ vstar.ravel()
                sol.append(np.linalg.solve(C * np.eye(2 * NODES) + Z, rhs).reshape(-1, 2))
            out.append(sol)
        return out


class ShearDragFluid(DragFluid):
    """The drag towards U + (G y, 0) at the loop nodes of the step's "mesh" (``points``,
    the loops at t_n): its load changes with the configuration, so the strong splits'
    geometric change and the frame transfer of a turning ring take part."""

    G = 2.0  # 1/s

    def __init__(self) -> None:
        super().__init__()
        self.points: list[np.ndarray] = []

    def background(self, k: int, walls: bool) -> np.ndarray:
        if not walls:
            return np.zeros(2)
        y = self.points[k][:, 1]
        return U + np.column_stack([self.G * y, np.zeros_like(y)])


class SpringRing:
    """NODES point masses on a circle, each on its own spring to its rest place,
    advanced by the Bathe step (Eq. 3.15) under loop loads, the implicit rigid-mode
    load, or a prescribed loop motion (then returning the reactions)."""

    coupling = "deformable"
    youngs_modulus = 1.0
    shape: Any = None
    mass = M * NODES
    inertia = 1.0

    def __init__(self, offset: tuple[float, float] = (0.0, 0.0)) -> None:
        phi = 2.0 * np.pi * np.arange(NODES) / NODES
        self.X = 0.01 * np.column_stack([np.cos(phi), np.sin(phi)]) + np.asarray(offset)
        # nodal displacement, velocity, acceleration
        self.u, self.vel = np.tile(U0, (NODES, 1)), np.tile(V0, (NODES, 1))
        self.acc = np.zeros((NODES, 2))
        self._initialized = False

    # ------------------------------------------------------------------ Particle
    @property
    def center(self) -> np.ndarray:
        return (self.X + self.u).mean(axis=0)

    @property
    def angle(self) -> float:
        return procrustes(self.X - self.X.mean(axis=0), self.X + self.u)[1]

    def _fit(self, field: np.ndarray) -> np.ndarray:
        x = self.X + self.u
        U_, w = rigid_fit(x - x.mean(axis=0), field)
        return np.array([U_[0], U_[1], w])

    @property
    def v(self) -> np.ndarray:
        return self._fit(self.vel)

    @property
    def a(self) -> np.ndarray:
        return self._fit(self.acc)

    def loop_points(self) -> np.ndarray:
        return self.X + self.u

    def loop_velocity(self) -> np.ndarray:
        return self.vel.copy()

    def mode_velocity(self, mode: np.ndarray, points: np.ndarray | None = None) -> np.ndarray:
        return rigid_velocity(mode, self.loop_points() if points is None else points,
                              self.center)

    def row(self) -> ParticleRow:
        raise NotImplementedError

    def turn_angle(self) -> float:
        return self.angle

    def displacement(self) -> None:
        return None

    def solver_work(self) -> tuple[int, int]:
        return 0, 0

    def checkpoint(self) -> dict[str, Any]:
        return {"u": self.u.copy(), "v": self.vel.copy(), "a": self.acc.copy(),
                "initialized": self._initialized}

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        self.u, self.vel, self.acc = state["u"].copy(), state["v"].copy(), state["a"].copy()
        self._initialized = state["initialized"]

    def translate(self, d: np.ndarray) -> None:
        self.u = self.u + d

    def close(self) -> None:
        pass

    # ------------------------------------------------------------------ Deformable
    @property
    def initialized(self) -> bool:
        return self._initialized

    def initialize(self, loads: np.ndarray | None, rigid: bool = False) -> None:
        self._initialized = True
        self.acc = np.zeros_like(self.u) if loads is None else (loads - K * self.u) / M
        if rigid:  # equal nodal masses: the M-weighted rigid fit is the plain one
            d = self.loop_points() - self.center
            U_, w = rigid_fit(d, self.acc)
            self.acc = U_ + w * perp(d)

    def at_rest(self) -> bool:
        return not np.any(self.vel)

    def step(self, dt: float, loads: InterfaceLoads | None = None,
             motion: InterfaceMotion | None = None) -> InterfaceStep:
        if not self._initialized:
            self.initialize(np.zeros_like(self.u) if loads is None else loads.half)
        un, vn, an = self.u.ravel(), self.vel.ravel(), self.acc.ravel()
        reactions = None
        if motion is not None:  # the loop is the whole body: every dof prescribed
            vh = motion.v_half.ravel()
            uh = un + 0.25 * dt * (vn + vh)
            ah = 4.0 / dt * (vh - vn) - an
            v1 = motion.v_full.ravel()
            u1 = (dt * v1 - un + 4.0 * uh) / 3.0
            a1 = (vn - 4.0 * vh + 3.0 * v1) / dt
            reactions = ((M * ah + K * uh).reshape(-1, 2), (M * a1 + K * u1).reshape(-1, 2))
        else:
            assert loads is not None
            L = np.zeros((un.size, un.size))
            refs = (np.zeros_like(un), np.zeros_like(un))
            if loads.rigid_modes is not None:  # the implicit load L (v - v_ref)
                F, Q = loads.rigid_modes
                L = F @ Q
                assert loads.v_ref is not None
                refs = (loads.v_ref[0].ravel(), loads.v_ref[1].ravel())

            def substep(A0: float, B0: float, ak: np.ndarray, vk: np.ndarray,
                        f: np.ndarray, ref: np.ndarray) -> np.ndarray:
                lhs = (M * A0 + K) * np.eye(un.size) - B0 * L
                return np.linalg.solve(lhs, f.ravel() - M * ak + L @ (vk - ref))

            vk = -4.0 / dt * un - vn
            uh = substep(16.0 / dt**2, 4.0 / dt, -16.0 / dt**2 * un - 8.0 / dt * vn - an,
                         vk, loads.half, refs[0])
            vh = 4.0 / dt * (uh - un) - vn
            vk = (un - 4.0 * uh) / dt
            u1 = substep(9.0 / dt**2, 3.0 / dt, (vn - 4.0 * vh) / dt + 3.0 / dt * vk, vk,
                         loads.full, refs[1])
            v1 = (un - 4.0 * uh + 3.0 * u1) / dt
            a1 = (vn - 4.0 * vh + 3.0 * v1) / dt
        self.u, self.vel, self.acc = (q.reshape(-1, 2) for q in (u1, v1, a1))
        return InterfaceStep(vh.reshape(-1, 2), self.vel.copy(), reactions)

    # ------------------------------------------------------------------ strong splits
    def rigid_mode_load(self, mode_forces: np.ndarray, points: np.ndarray) -> Any:
        phi = rigid_modes(points, points.mean(axis=0))
        F = np.column_stack([m.ravel() for m in mode_forces])
        return F, np.linalg.solve(phi.T @ phi, phi.T)

    def rigid_rates(self, load: Any, v: np.ndarray) -> np.ndarray:
        return load[1] @ v.ravel()

    def rigid_mode_force(self, load: Any, dv: np.ndarray) -> np.ndarray:
        return (load[0] @ (load[1] @ dv.ravel())).reshape(-1, 2)

    def set_rigid_velocity(self, q: np.ndarray) -> None:
        self.vel = rigid_velocity(q, self.loop_points(), self.center)

    def loop_impedance(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        eye = np.eye(2 * NODES)
        return ((4.0 * M / dt + K * dt / 4.0) * eye, (-4.0 * M / dt + K * dt / 3.0) * eye,
                (3.0 * M / dt + K * dt / 3.0) * eye)


def monolithic(dt: float, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u, v and the last half-step velocity of one node after ``steps`` Bathe steps of
    m u'' + c u' + k u = c U from u0, V0 (a(0) = 0), the drag implicit (the fixed point
    every strong split must reach)."""
    u, v, a = U0.copy(), V0.copy(), np.zeros(2)
    vh = v
    for _ in range(steps):
        def sub(A0: float, B0: float, ak: np.ndarray, vk: np.ndarray) -> np.ndarray:
            return (C * U - M * ak - C * vk) / (M * A0 + C * B0 + K)

        vk = -4.0 / dt * u - v
        uh = sub(16.0 / dt**2, 4.0 / dt, -16.0 / dt**2 * u - 8.0 / dt * v - a, vk)
        vh = 4.0 / dt * (uh - u) - v
        vk = (u - 4.0 * uh) / dt
        u1 = sub(9.0 / dt**2, 3.0 / dt, (v - 4.0 * vh) / dt + 3.0 / dt * vk, vk)
        v1 = (u - 4.0 * uh + 3.0 * u1) / dt
        a = (v - 4.0 * vh + 3.0 * v1) / dt
        u, v = u1, v1
    return u, v, vh


def run(kind: str, dt: float, end: float, tolerance: float = 1e-12
        ) -> tuple[SpringRing, list[Any], DragFluid]:
    """The ring driven by the drag fluid with scheme ``kind`` to ``end``; the ring,
    the per-step coupling results and the fluid."""
    ring, fluid = SpringRing(), DragFluid()
    args = (fluid, [ring], [0])
    scheme = {"explicit": lambda: Explicit(*args),
              "load": lambda: LoadSplit(*args, tolerance, 50, 0, float(np.abs(U).max())),
              "motion": lambda: MotionSplit(*args, tolerance, 50, 0,
                                            float(np.abs(U).max()))}[kind]()
    results = []
    steps = round(end / dt)
    for n in range(steps):
        loops = [ring.loop_points()]
        [forces] = fluid.solve_many([([ring.loop_velocity()], True)])
        step = StepInput(n * dt, dt, n, loops, forces, [None], np.inf)
        results.append(scheme.advance(step))
    return ring, results, fluid


def node_error(ring: SpringRing, end: float) -> float:
    """The largest node's displacement error against the exact solution [m]."""
    return float(np.abs(ring.u - exact(end)).max())


@pytest.mark.parametrize("kind", ["load", "motion"])
def test_strong_split_reaches_the_monolithic_bathe_step(kind: str):
    """The converged step is Bathe on the coupled equation: every node's u and v equal
    the monolithic step's to ~1e-12 of their scale, after 10 steps."""
    dt, steps = 0.1, 10
    ring, results, _ = run(kind, dt, dt * steps)
    u_ref, v_ref, _ = monolithic(dt, steps)
    scale_u, scale_v = float(np.abs(u_ref).max()), float(np.abs(v_ref).max())
    assert np.abs(ring.u - u_ref).max() < 1e-10 * scale_u
    assert np.abs(ring.vel - v_ref).max() < 1e-9 * scale_v
    assert all(r.residual <= 1e-12 for r in results)


@pytest.mark.parametrize("kind,order", [("load", 2.0), ("motion", 2.0), ("explicit", 1.0)])
def test_order_in_dt_against_the_exact_solution(kind: str, order: float):
    """Halving dt: the strong splits' error at t = 1 s falls ~4x (second order), the
    explicit scheme's (the drag lagged a step) ~2x."""
    end = 1.0
    errors = [node_error(run(kind, dt, end)[0], end) for dt in (0.1, 0.05, 0.025)]
    rates = [np.log2(a / b) for a, b in zip(errors, errors[1:], strict=False)]
    assert all(abs(r - order) < 0.15 for r in rates), (errors, rates)


@pytest.mark.parametrize("kind", ["load", "motion"])
def test_the_work_is_simpson_on_the_drag(kind: str):
    """CouplingResult.work is dt/6 (P_0 + 4 P_h + P_1) of the drag's power
    -c (v - U) . v on the monolithic step's velocities, and the velocities it reports at
    t + dt are the solid's and the fluid's, equal there."""
    dt = 0.1
    ring, results, _ = run(kind, dt, dt)
    _, v1, vh = monolithic(dt, 1)
    power = [NODES * float(np.sum(-C * (v - U) * v)) for v in (V0, vh, v1)]
    expected = dt / 6.0 * (power[0] + 4.0 * power[1] + power[2])
    r = results[0]
    assert abs(r.work[0] - expected) < 1e-9 * abs(expected)
    for got in (r.velocity[0], r.fluid_velocity[0]):
        assert np.abs(got - v1).max() < 1e-9 * np.abs(v1).max()


def test_motion_split_one_pass_with_the_exact_map():
    """The fluid's Robin impedance is the ring's own half-step Dirichlet-to-Neumann map
    Z_hh: one pass from any iterate gives the exact half step, and the full step's error
    contracts by (Z_hh - Z_11) / (c + Z_hh) (the map the fluid holds is the half
    step's), thanks to the Gauss-Seidel term Z_1h (v_h - v_h*) (without it, 0.72)."""
    dt = 0.1
    ring, fluid = SpringRing(), DragFluid()
    scheme = MotionSplit(fluid, [ring], [0], 1e-12, 50, 0, 1.0)
    [forces] = fluid.solve_many([([ring.loop_velocity()], True)])
    step = StepInput(0.0, dt, 0, [ring.loop_points()], forces, [None], np.inf)
    modes = deformable_modes(fluid, scheme.solids, [0], step.base, step.loops)
    scheme.before(step, modes)
    scheme.initial(ring, forces[0])  # a(0) = 0, as advance() starts it
    context = StepContext(step, modes, GeometricChange(scheme.solids, modes, None),
                          Transfer(scheme.solids, modes, [ring.loop_velocity()], dt))
    _, v1, vh = monolithic(dt, 1)
    e = np.array([0.2, -0.1])
    new = scheme.evaluate(context, [np.tile(vh + e, (NODES, 1))],
                          [np.tile(v1 - e, (NODES, 1))])
    z_hh, _, z_11 = (z[0, 0] for z in ring.loop_impedance(dt))
    assert np.abs(new.half[0] - vh).max() < 1e-12
    ratio = np.abs(new.full[0] - v1).max() / np.abs(e).max()
    assert abs(ratio - (z_hh - z_11) / (C + z_hh)) < 1e-9, ratio


def test_explicit_scheme_holds_the_force_at_t_n():
    """One explicit step is the ring's Bathe step with f = -c (V0 - U) held."""
    dt = 0.1
    ring, results, _ = run("explicit", dt, dt)
    held = SpringRing()
    held.step(dt, InterfaceLoads.held(np.tile(-C * (V0 - U), (NODES, 1))))
    assert np.array_equal(ring.u, held.u) and np.array_equal(ring.vel, held.vel)
    assert results[0].iterations == 0 and np.isnan(results[0].residual)


def test_a_particle_without_a_schemes_hooks_is_refused():
    """A deformable model lacking the motion split's map is refused at the scheme's
    construction, with what it lacks."""

    no_maps = type("NoMaps", (), {k: v for k, v in vars(SpringRing).items()
                                  if k not in ("loop_impedance", "__dict__", "__weakref__")})
    ring = no_maps()
    assert isinstance(SpringRing(), MotionCoupled) and isinstance(SpringRing(), LoadCoupled)
    with pytest.raises(TypeError, match="lacks loop_impedance"):
        MotionSplit(DragFluid(), [ring], [0], 1e-8, 10, 0, 1.0)
    assert require([ring], LoadCoupled, "load split") == [ring]
    assert isinstance(LoadSplit(DragFluid(), [ring], [0], 1e-8, 10, 0, 1.0), StrongScheme)


def advance(scheme: Any, rings: list[SpringRing], fluid: ShearDragFluid, dt: float,
            first: int, steps: int, base: list[np.ndarray | None] | None = None) -> None:
    """``steps`` steps of ``scheme`` from step ``first``, each on a fresh "mesh" (the
    fluid's points are the loops at t_n); ``base`` the fluid's Dirichlet data per
    particle (default: the rings' slots only)."""
    for n in range(first, first + steps):
        loops = [r.loop_points() for r in rings]
        fluid.points = loops
        velocities = [r.loop_velocity() for r in rings]
        [forces] = fluid.solve_many([(list(velocities), True)])
        step = StepInput(n * dt, dt, n, loops, forces,
                         base if base is not None else [None] * len(rings), np.inf)
        scheme.last = scheme.advance(step)


def strong(kind: str, fluid: DragFluid, rings: list[SpringRing], idx: list[int]) -> Any:
    if kind == "load":
        return LoadSplit(fluid, rings, idx, 1e-11, 50, 2, 1.0)
    return MotionSplit(fluid, rings, idx, 1e-11, 50, 2, 1.0, refresh=3)


@pytest.mark.parametrize("kind", ["load", "motion"])
def test_a_restored_scheme_takes_the_same_step(kind: str):
    """In shear the ring turns and its load changes with the configuration: a scheme and
    ring restored from their checkpoints after two steps take the third step exactly as
    the ones that went on (IQN-ILS's kept secants, the last mesh's rigid-mode data, the
    motion split's kept maps, turned with the ring); without the scheme's checkpoint it
    differs."""
    dt = 0.1
    ring, fluid = SpringRing(), ShearDragFluid()
    scheme = strong(kind, fluid, [ring], [0])
    advance(scheme, [ring], fluid, dt, 0, 2)
    saved_scheme, saved_ring = scheme.checkpoint(), ring.checkpoint()
    advance(scheme, [ring], fluid, dt, 2, 1)
    assert abs(ring.angle) > 1e-3  # it turned
    last = scheme.last
    for restore_scheme in (True, False):
        again, fluid2 = SpringRing(), ShearDragFluid()
        other = strong(kind, fluid2, [again], [0])
        again.restore_checkpoint(saved_ring)
        if restore_scheme:
            other.restore_checkpoint(saved_scheme)
        advance(other, [again], fluid2, dt, 2, 1)
        same = (np.array_equal(ring.u, again.u) and np.array_equal(ring.vel, again.vel)
                and (other.last.iterations, other.last.residual)
                == (last.iterations, last.residual))
        assert same == restore_scheme


@pytest.mark.parametrize("kind", ["load", "motion"])
def test_two_rings_among_three_particles(kind: str):
    """Deformable particles 0 and 2 with a rigid body's loop between them (particle 1,
    at its velocity): each ring ends where it does alone (the fake fluid is local), to
    the coupling tolerance: loop order j and particle index k are not mixed up."""
    dt = 0.1
    rings = [SpringRing(), SpringRing(offset=(0.0, 0.05))]
    slot = SpringRing(offset=(0.0, -0.05))  # the rigid body's loop, held at its place
    fluid, three = ShearDragFluid(), ShearDragFluid()
    scheme = strong(kind, three, rings, [0, 2])
    moving = np.tile([0.01, 0.0], (NODES, 1))
    for n in range(3):
        loops = [rings[0].loop_points(), slot.loop_points(), rings[1].loop_points()]
        three.points = loops
        [forces] = three.solve_many([([rings[0].loop_velocity(), moving,
                                       rings[1].loop_velocity()], True)])
        scheme.advance(StepInput(n * dt, dt, n, loops, forces, [None, moving, None], np.inf))
    for r, offset in zip(rings, ((0.0, 0.0), (0.0, 0.05)), strict=True):
        alone = SpringRing(offset=offset)
        advance(strong(kind, fluid, [alone], [0]), [alone], fluid, dt, 0, 3)
        assert np.abs(r.u - alone.u).max() < 1e-9 * np.abs(alone.u).max()


def test_transfer_turns_with_a_rigidly_turning_body():
    """Transfer between the t_n mesh and the solid's substep frames for a loop turning
    rigidly at Omega: the turns are Omega dt/2 and Omega dt and a rigid rotation on the
    t_n mesh reaches the solid turned with it (exactly); the solid's substep velocities
    of the turn reach the fluid as a rigid field to O((Omega dt)^3) (the trapezoidal
    half-step position of the exact rotation is not itself rigid: measured 3.6e-6 and
    1.8e-5 of the speed at Omega dt = 0.07, falling 8x per halving) at the rate Omega
    to O((Omega dt)^2) (2.0e-4, 4.1e-4, falling 4x)."""
    ring, w = SpringRing(), 0.7
    points = ring.loop_points()
    c = points.mean(axis=0)
    d0 = points - c
    load = ring.rigid_mode_load(np.zeros((3, NODES, 2)), points)
    modes = RigidModes([np.zeros((NODES, 2))], [np.zeros((3, NODES, 2))], [load])

    def turned(angle: float) -> np.ndarray:  # the rigid rotation's velocity, turned
        return w * perp(d0 @ rotation(angle).T)

    errors = []
    for dt in (0.1, 0.05):
        transfer = Transfer([ring], modes, [turned(0.0)], dt)
        dh, d1 = transfer.turns(0, turned(0.0), turned(0.0))
        assert abs(dh - 0.5 * w * dt) < 1e-14 and abs(d1 - w * dt) < 1e-14
        sh, s1 = transfer.from_mesh(0, turned(0.0), turned(0.0))
        assert np.abs(sh - turned(0.5 * w * dt)).max() < 1e-14
        assert np.abs(s1 - turned(w * dt)).max() < 1e-14
        x1 = c + d0 @ rotation(w * dt).T
        row = []
        for field in transfer.solid_to_mesh(points, turned(0.0), turned(0.5 * w * dt),
                                            turned(w * dt), x1):
            U_, rate = rigid_fit(d0, field)
            row += [np.abs(field - U_ - rate * perp(d0)).max() / np.abs(field).max(),
                    abs(rate / w - 1.0)]
        errors.append(np.array(row))
    falls = errors[0] / errors[1]
    assert np.all(errors[0] < [5e-6, 3e-4, 2.5e-5, 5e-4]), errors[0]
    assert np.all(np.abs(falls - [8, 4, 8, 4]) < 0.3), falls


def test_transfer_turns_the_uniform_pressure_with_the_body():
    """A load on the loop turned by delta: its uniform pressure (the part along the
    loop's nodal normals beyond the background and rigid-mode forces) reaches the t_n
    mesh on the mesh's normals, the rest as it is: a pressure on the turned ring (its
    nodal normals R(delta) g) plus a background force and a load with no uniform
    pressure comes back as the pressure on g with the rest unchanged, to round-off;
    and a mesh load goes to the turned body the same way."""
    ring = SpringRing()
    points = ring.loop_points()
    rng = np.random.default_rng(3)
    bg = rng.standard_normal((NODES, 2))
    load = ring.rigid_mode_load(np.zeros((3, NODES, 2)), points)
    modes = RigidModes([bg], [np.zeros((3, NODES, 2))], [load])
    v = rng.standard_normal((NODES, 2))
    transfer = Transfer([ring], modes, [v], 0.1)
    delta, p = 0.3, 2.5
    c = points.mean(axis=0)
    g = loop_normals(points)
    g_turned = loop_normals(c + (points - c) @ rotation(delta).T)
    assert np.abs(g_turned - g @ rotation(delta).T).max() < 1e-15

    def without_pressure(normals: np.ndarray) -> np.ndarray:
        rest = rng.standard_normal((NODES, 2))
        return rest - float(np.sum(normals * rest) / np.sum(normals * normals)) * normals

    rest = without_pressure(g_turned)  # on the turned body
    back = transfer.turn_load(0, bg + p * g_turned + rest, v, -delta)
    assert np.abs(back - (bg + p * g + rest)).max() < 1e-12 * p
    rest = without_pressure(g)  # on the mesh
    there = transfer.turn_load(0, bg + p * g + rest, v, delta)
    assert np.abs(there - (bg + p * g_turned + rest)).max() < 1e-12 * p
