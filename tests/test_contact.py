"""[contact]: the repulsive force law and its Jacobian, two circles colliding in bounded
Couette flow, a driven particle stopped short of a wall, model = "none" stopping as
before, and bit-identical results while the particles are out of range."""

from __future__ import annotations

import importlib.util
import sys
import textwrap
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fsi.config.case import CaseError
from fsi.geometry import polygon
from fsi.particles import contact
from fsi.particles.deformable import n_boundary
from fsi.simulation.simulation import Simulation, SimulationStopped

from conftest import DEMOS, load_case

H = 0.0004  # mesh.size_near of the cases below
D = 0.004  # circle diameter


def circle(center: tuple[float, float], n: int = 400, r: float = 0.5 * D,
           phase: float = 0.0) -> np.ndarray:
    th = (np.arange(n) + phase) * 2.0 * np.pi / n
    return np.column_stack([center[0] + r * np.cos(th), center[1] + r * np.sin(th)])


def test_law():
    law = contact.RepulsiveLaw(3 * H, H, 2.0)
    assert law.force(3 * H) == (0.0, 0.0) and law.force(4 * H) == (0.0, 0.0)
    f, df = law.force(3 * H - 1e-9)
    assert 0.0 < f < 1e-10 and df < 0.0  # C1 at the range
    assert law.force(2 * H)[0] == pytest.approx(0.5 * 2.0)  # k s^2 / (1 - s), s = 1/2
    # dF/dg by central differences, in the barrier and in its linear continuation
    for g in (2.7 * H, 2 * H, 1.3 * H, 1.05 * H, 1.01 * H, 0.8 * H, 0.0):
        e = 1e-6 * H
        fd = (law.force(g + e)[0] - law.force(g - e)[0]) / (2 * e)
        assert law.force(g)[1] == pytest.approx(fd, rel=1e-5), g
    # continuous and monotone through the switch to the linear continuation
    gs = np.linspace(0.0, 3 * H, 3001)
    fs = np.array([law.force(g)[0] for g in gs])
    assert np.all(np.diff(fs) <= 0.0)
    with pytest.raises(ValueError):
        contact.RepulsiveLaw(H, H, 1.0)


def test_wrench_and_jacobian():
    """Fc = F(g) dg/dq (g by finite differences of the geometry), K = dFc/dq along the
    normal exactly, and for any direction to within the left-out geometric term."""
    model = contact.ContactModel(contact.RepulsiveLaw(3 * H, H, 2.0), 0.01)
    g0 = 1.6 * H
    # (polygons: turned by a third of an edge, so that one vertex is nearest, not two)
    a = circle((-0.5 * (D + g0), 0.0002))
    b = circle((0.5 * (D + g0), -0.0002), phase=0.37)
    dy = 0.0004 / (D + g0)  # a slanted line of centres
    q = np.array([-0.5 * (D + g0), 0.0002, 0.3, 0.5 * (D + g0), -0.0002, -0.1])
    w = model.rigid_wrench([a, b], [0, 1], q)
    Fc, K = w(q)

    def gap(qq: np.ndarray) -> float:
        moved = [contact._moved(lp, q[3 * i:3 * i + 3], qq[3 * i:3 * i + 3])
                 for i, lp in enumerate((a, b))]
        return polygon.distance(*moved)

    f, df = model.law.force(gap(q))
    e = 1e-9
    grad = np.array([(gap(q + e * u) - gap(q - e * u)) / (2 * e) for u in np.eye(6)])
    assert np.allclose(Fc, f * grad, rtol=1e-4, atol=1e-6 * f)
    assert Fc[0] < 0 < Fc[3] and Fc[0] == pytest.approx(-Fc[3])  # pushed apart
    assert np.allclose(K, df * np.outer(grad, grad), rtol=1e-3, atol=1e-6 * abs(df))
    # along the line of centres (b moving away from a) K is the exact derivative
    n = np.array([1.0, -dy]) / np.hypot(1.0, dy)
    u = np.array([0, 0, 0, n[0], n[1], 0])
    e = 1e-8
    fd = (w(q + e * u)[0] - w(q - e * u)[0]) / (2 * e)
    assert np.allclose(fd, K @ u, rtol=1e-3, atol=1e-4 * np.abs(K @ u).max())
    # the wall: a circle 1.5 h above the bottom wall y = -0.01
    c = circle((0.0, -0.01 + 0.5 * D + 1.5 * H))
    ww = model.rigid_wrench([c], [0], np.array([0.0, -0.01 + 0.5 * D + 1.5 * H, 0.0]))
    Fw, Kw = ww(np.array([0.0, -0.01 + 0.5 * D + 1.5 * H, 0.0]))
    assert Fw[1] == pytest.approx(model.law.force(1.5 * H)[0], rel=1e-6)
    assert Kw[1, 1] == pytest.approx(model.law.force(1.5 * H)[1], rel=1e-6)
    assert abs(Fw[0]) < 1e-12 * Fw[1]
    # out of range: nothing; nodal loads on a deformable particle sum to the force
    assert model.rigid_wrench([circle((-0.006, 0)), circle((0.006, 0))], [0, 1],
                              np.zeros(6))(np.zeros(6)) is None
    loads = model.nodal_loads([a, b], [1])
    assert loads is not None
    # as large as the rigid body's force, along the line between the two shares'
    # centroids (here 4.0e-4 rad from the closest points' normal)
    n, _ = model.spread([a, b], model.touches([a, b])[0], [1])
    assert np.allclose(loads[0].sum(axis=0), f * n, rtol=1e-12, atol=0.0)
    assert np.linalg.norm(loads[0].sum(axis=0)) == pytest.approx(np.linalg.norm(Fc[3:5]),
                                                                  rel=1e-4)
    assert np.arccos(n @ Fc[3:5] / np.linalg.norm(Fc[3:5])) < 1e-3


def test_step_contact_at_the_substeps_and_its_stiffness():
    """The deformables' contact within a step: at t_n, with the rigid bodies at their
    substep poses and the deformables where the coupling puts them; equal and opposite
    between two deformables; its stiffness the derivative of the loads in the
    particle's own positions (exact along the normal, where the closest nodes stay)."""
    model = contact.ContactModel(contact.RepulsiveLaw(3 * H, H, 2.0), 0.01)
    g0 = 1.6 * H
    a = circle((-0.5 * (D + g0), 0.0002))
    b = circle((0.5 * (D + g0), -0.0002), phase=0.37)
    q0 = np.array([-0.5 * (D + g0), 0.0002, 0.3])
    # particle 0 rigid, 1 deformable
    sc = contact.StepContact(model, [a, b], [1], [0], q0)
    assert np.array_equal(sc.loads()[0], model.nodal_loads([a, b], [1])[0])
    qh, q1 = q0 + (0.1 * H, 0.0, 0.01), q0 + (0.25 * H, 0.0, 0.02)
    sc.rigid_moved(qh, q1)
    bm = b + (-0.05 * H, 0.0)
    for frac, q in ((0.5, qh), (1.0, q1)):
        want = model.nodal_loads([contact._moved(a, q0, q), bm], [1])
        assert np.array_equal(sc.loads(frac, [bm])[0], want[0])
    assert np.abs(sc.loads(1.0, [bm])[0]).sum() > np.abs(sc.loads()[0]).sum()  # closer
    # two deformables: equal and opposite
    both = contact.StepContact(model, [a, b], [0, 1], [], np.zeros(0))
    la, lb = both.loads()
    assert np.allclose(la.sum(axis=0), -lb.sum(axis=0), rtol=1e-12, atol=0.0)
    assert la.sum(axis=0)[0] < 0.0 < lb.sum(axis=0)[0]  # pushed apart
    # stiffness: b translated along the normal, its closest nodes kept
    [K] = model.nodal_stiffness([a, b], [1])
    c = model.touches([a, b])[0]
    e = 1e-9
    fd = ((model.nodal_loads([a, b + e * c.n], [1])[0]
           - model.nodal_loads([a, b - e * c.n], [1])[0]) / (2 * e))
    u = np.tile(c.n, len(b))
    # the touch's total force (each node's share and the direction move too, by
    # 1.4e-5 of it here, which K holds); lumped on the nodes' own blocks
    tot = (K @ u).reshape(-1, 2).sum(axis=0)
    assert np.linalg.norm(fd.sum(axis=0) - tot) < 1e-4 * np.linalg.norm(tot)
    assert np.all(np.linalg.eigvalsh(0.5 * (K + K.T)) <= 1e-12 * np.abs(K).max())
    assert np.count_nonzero(K.reshape(len(b), 2, len(b), 2).sum(axis=(1, 3))
                            - np.diag(np.diag(K.reshape(len(b), 2, len(b), 2)
                                              .sum(axis=(1, 3))))) == 0
    # the pair's forces on one line: no net torque
    cross = [float(np.sum(lp[:, 0] * ld[:, 1] - lp[:, 1] * ld[:, 0]))
             for lp, ld in ((a, la), (b, lb))]
    assert abs(sum(cross)) < 1e-12 * np.abs(la).sum() * D
    assert model.nodal_stiffness([circle((-0.006, 0)), circle((0.006, 0))], [0, 1]) is None
    # the force is shared by the nodes near the touch, continuously: b turned through
    # a whole loop spacing, its loads change by a small step each time
    shares = [np.count_nonzero(np.abs(lb).sum(axis=1))]
    prev, jumps = lb, []
    for ph in np.linspace(0.37, 1.37, 41)[1:]:
        la2, lb2 = contact.StepContact(model, [a, circle((0.5 * (D + g0), -0.0002), phase=ph)],
                                       [0, 1], [], np.zeros(0)).loads()
        jumps.append(np.abs(lb2 - prev).max() / np.abs(lb2).max())
        prev = lb2
    assert shares[0] >= 3 and max(jumps) < 0.2, (shares, max(jumps))


def test_strong_coupling_takes_the_contact_where_the_iterate_moves_the_loops():
    """StrongScheme.contact_at: with every velocity constant in time (t_n, the half
    step and the end all v) the Bathe substeps put the loops at x_n + v dt/2 and
    x_n + v dt, and the loads are those of these configurations, the rigid body at its
    substep poses."""
    from types import SimpleNamespace

    from fsi.coupling.strong import StrongScheme

    model = contact.ContactModel(contact.RepulsiveLaw(3 * H, H, 2.0), 0.01)
    g0, dt = 2.4 * H, 0.5
    a = circle((-0.5 * (D + g0), 0.0))  # deformable 0
    b = circle((0.5 * (D + g0), 0.0002), phase=0.37)  # deformable 1
    r = circle((0.0, -0.5 * D - 0.5 * (D + g0) + 6e-4))  # rigid 2, below, in range
    q0 = np.array([0.0, -0.5 * D - 0.5 * (D + g0) + 6e-4, 0.0])
    va, vb = np.tile([1e-4, 0.0], (len(a), 1)), np.tile([-1e-4, 0.0], (len(b), 1))
    sc = contact.StepContact(model, [a, b, r], [0, 1], [2], q0)
    assert [(c.a, c.b) for c in model.touches([a, b, r])] == [(0, 1), (0, 2), (1, 2)]
    qh, q1 = q0 + (0.0, -2e-5, 0.0), q0 + (0.0, -4e-5, 0.0)
    sc.rigid_moved(qh, q1)
    transfer = SimpleNamespace(v_now=[va, vb], from_mesh=lambda j, vh, v1: (vh, v1))
    context = SimpleNamespace(step=SimpleNamespace(dt=dt, contact=sc), transfer=transfer)
    fake = SimpleNamespace(idx=[0, 1], solids=[None, None])
    ch, c1 = StrongScheme.contact_at(fake, context, [va, vb], [va, vb])  # type: ignore[arg-type]
    for frac, got, q in ((0.5, ch, qh), (1.0, c1, q1)):
        want = model.nodal_loads([a + frac * dt * va, b + frac * dt * vb,
                                  contact._moved(r, q0, q)], [0, 1])
        assert want is not None
        for g, w in zip(got, want, strict=True):
            assert np.allclose(g, w, rtol=1e-9, atol=1e-12 * np.abs(w).max())
    # the end configuration is closer than the half step's: larger loads
    assert np.abs(c1[0]).sum() > np.abs(ch[0]).sum() > 0.0
    # from rest to v at the half step and the end: x_h = x_n + dt v / 4 (trapezoid)
    # and x_1 = x_n + 2 dt v / 3 (three-point backward)
    transfer.v_now = [0.0 * va, 0.0 * vb]
    ch, c1 = StrongScheme.contact_at(fake, context, [va, vb], [va, vb])  # type: ignore[arg-type]
    for got, (frac, q) in ((ch, (0.25, qh)), (c1, (2.0 / 3.0, q1))):
        want = model.nodal_loads([a + frac * dt * va, b + frac * dt * vb,
                                  contact._moved(r, q0, q)], [0, 1])
        assert want is not None
        for g, w in zip(got, want, strict=True):
            assert np.allclose(g, w, rtol=1e-9, atol=1e-12 * np.abs(w).max())
    # no contact model: nothing
    none = SimpleNamespace(step=SimpleNamespace(dt=dt, contact=None), transfer=transfer)
    assert StrongScheme.contact_at(fake, none, [va, vb], [va, vb]) == ([0.0, 0.0],  # type: ignore[arg-type]
                                                                        [0.0, 0.0])


COUETTE = textwrap.dedent(f"""
    [flow]
    kind = "double_couette"
    viscosity = 17.0
    wall_speed = {{wall}}
    [channel]
    length = 0.04
    height = 0.02
    [[particles]]
    shape = "ellipse"
    length = {D}
    aspect_ratio = 1.0
    center = [{{x0}}, {{y0}}]
    density = {{rho}}
    velocity = [{{v0}}, 0.0]
    [[particles]]
    shape = "ellipse"
    length = {D}
    aspect_ratio = 1.0
    center = [{{x1}}, {{y1}}]
    density = {{rho}}
    velocity = [{{v1}}, 0.0]
    [time]
    dt = {{dt}}
    end = {{end}}
    [mesh]
    size_near = {H}
    size_far = 0.002
    refine_distance = 0.01
    [contact]
    model = "{{model}}"
    [output]
    every = 0
    figures = false
    progress = false
""")


def couette(tmp_path: Path, model: str, x0: float, y0: float, end: float, dt: float = 0.5,
            wall: float = 0.0015, rho: float = 1300.0, v0: float = 0.0) -> str:
    """Two circles at (-x0, y0), (x0, -y0) (velocities (v0, 0), (-v0, 0))."""
    return COUETTE.format(wall=wall, x0=-x0, y0=y0, x1=x0, y1=-y0, rho=rho, v0=v0, v1=-v0,
                          dt=dt, end=end, model=model)


def run(sim: Simulation) -> tuple[np.ndarray, list]:
    """Run to the end: rows (t, x0, y0, x1, y1, gap, angle0, angle1)."""
    rows = []

    def on(rec, s):
        lps = [p.loop_points() for p in s.particles]
        gap = polygon.distance(lps[0], lps[1]) if len(lps) == 2 else lps[0][:, 1].min() + 0.01
        rows.append([rec.time, *np.ravel(rec.center), gap, *rec.angle])

    try:
        sim.run(on)
    finally:
        sim.close()
    return np.array(rows), rows


def test_two_circles_collide_in_shear(tmp_path: Path):
    """Equal circles on approaching streamlines (offset 2 y0 = D/2) in bounded Couette
    flow: they meet, roll over each other kept apart by the force (the gap's minimum
    1.26 h, above min_gap = h), and part on streamlines further apart (y 1.0 -> 1.78 mm,
    the irreversible shift of a collision); point symmetric to < 2e-4 D. About 30 s."""
    y0 = 0.001
    case = load_case(tmp_path, couette(tmp_path, "repulsive", 0.004, y0, 60.0))
    sim = Simulation(case, MPI.COMM_WORLD)
    assert sim.contact is not None
    assert (sim.contact.law.range, sim.contact.law.min_gap) == (3 * H, H)
    r, _ = run(sim)
    t, x0, y0s, x1, y1, gap = r[:, :6].T
    print("min gap / h", gap.min() / H, "final y", y0s[-1], y1[-1],
          "symmetry", np.abs(x0 + x1).max() / D, np.abs(y0s + y1).max() / D)
    assert t[-1] == pytest.approx(60.0)  # did not stop
    assert H <= gap.min() < 3 * H  # the force acted, and kept the gap above min_gap
    assert x0[-1] > x1[-1]  # passed each other
    assert y0s[-1] > 1.5 * y0 and -y1[-1] > 1.5 * y0  # shifted apart
    assert np.abs(x0 + x1).max() < 1e-3 * D and np.abs(y0s + y1).max() < 1e-3 * D


def test_none_stops_as_before(tmp_path: Path):
    """Two heavy circles thrown at each other in fluid at rest: with model = "none" the
    run stops with today's message; with the force they stop short (gap > min_gap)."""
    text = couette(tmp_path, "none", 0.004, 0.0, 3.0, dt=0.1, wall=0.0, rho=1e9, v0=0.002)
    sim = Simulation(load_case(tmp_path, text), MPI.COMM_WORLD)
    with pytest.raises(SimulationStopped, match=r"particles 0 and 1 are closer than "
                       r"0.0002 m \(half of mesh.size_near\); contact is not modelled"):
        run(sim)
    text = couette(tmp_path, "repulsive", 0.004, 0.0, 3.0, dt=0.1, wall=0.0, rho=1e9,
                   v0=0.002)
    r, _ = run(Simulation(load_case(tmp_path, text), MPI.COMM_WORLD))
    print("thrown together: min gap / h", r[:, 5].min() / H, "final velocity away")
    assert r[-1, 0] == pytest.approx(3.0)
    assert r[:, 5].min() > H  # stopped short of min_gap
    assert r[-1, 5] > r[:, 5].min()  # and pushed back apart (the force is elastic)


def one_particle(model: str, rho: float, vy: float, end: float, dt: float) -> str:
    """One circle at (0, -5 mm), 3 mm above the bottom wall, in fluid at rest."""
    text = couette(Path(), model, 0.0, -0.005, end, dt=dt, wall=0.0, rho=rho)
    first = text.index("[[particles]]")
    second = text.index("[[particles]]", first + 1)
    text = text[:second] + text[text.index("[time]"):]
    return text.replace("velocity = [0.0, 0.0]", f"velocity = [0.0, {vy}]")


def squirmer_module():
    spec = importlib.util.spec_from_file_location("fsi_demo_squirmer_contact",
                                                  DEMOS / "custom_particle" / "squirmer.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_driven_particle_stops_short_of_the_wall(tmp_path: Path):
    """A heavy squirmer (density 1e7, m/R ~ 0.4 s) swimming at the bottom wall from 3 mm
    away stops short of it (gap 1.66 h, above min_gap = h) and stays there; without the
    force a heavier body thrown at the wall stops the run with today's message."""
    case = load_case(tmp_path, one_particle("repulsive", 1e7, 0.0, 8.0, 0.2))
    shape = case.particles[0].shape_object()
    sq = squirmer_module().Squirmer(shape, 1e7, n_boundary(shape.perimeter(), H),
                                    np.array([0.0, -0.005, -0.5 * np.pi]), b1=0.002)
    r, _ = run(Simulation(case, MPI.COMM_WORLD, particles=[sq]))
    gap = r[:, 3]
    print("squirmer: min gap / h", gap.min() / H, "last", gap[-1] / H)
    assert r[-1, 0] == pytest.approx(8.0)
    assert gap[0] == pytest.approx(0.003)
    assert H < gap.min() < 3 * H  # in the force's range, above min_gap
    late = r[:, 0] >= 5.0
    assert np.ptp(gap[late]) < 1e-3 * H  # and stays there
    # model = "none": a heavy body coasting at the wall reaches it
    wall = one_particle("none", 1e9, -0.002, 3.0, 0.1)
    with pytest.raises(SimulationStopped, match=r"particle 0 reached a wall \(gap < 0.0002"):
        run(Simulation(load_case(tmp_path, wall), MPI.COMM_WORLD))


def test_out_of_range_is_bit_identical(tmp_path: Path):
    """Far apart (and from the walls): model "repulsive" and "none" give the same
    numbers to the last bit."""
    out = {}
    for model in ("repulsive", "none"):
        text = couette(tmp_path, model, 0.01, 0.004, 2.0, dt=0.5)
        out[model], _ = run(Simulation(load_case(tmp_path, text), MPI.COMM_WORLD))
    assert len(out["none"]) == 5
    assert np.array_equal(out["repulsive"], out["none"])


@pytest.mark.validate  # about 70 s
def test_svk_circles_collide_in_shear(tmp_path: Path):
    """The two circles made svk (E = 2 kPa, strong coupling, motion split, dt 0.5 s):
    the contact, implicit in the coupling iterations and shared by the nodes near the
    touch, keeps them apart (least gap 1.267 h; benchmarks/svk_collision.py for
    other dt) and they part shifted (y 1.744 and -1.747 mm). With the force on the
    one closest point held from t_n the coupling diverged in the collision
    (t = 32 s); with it on the one closest point at the iterate, at t = 22 s."""
    y0 = 0.001
    sets = [f"particles.{k}.{key}" for k in (0, 1)
            for key in ('model="svk"', "youngs_modulus=2000")]
    sets += ["coupling.scheme=strong", "coupling.split=motion"]
    case = load_case(tmp_path, couette(tmp_path, "repulsive", 0.004, y0, 60.0), sets)
    r, _ = run(Simulation(case, MPI.COMM_WORLD))
    t, x0, y0s, x1, y1, gap = r[:, :6].T
    print("min gap / h", gap.min() / H, "final y", y0s[-1], y1[-1])
    assert t[-1] == pytest.approx(60.0)  # did not stop
    assert gap.min() / H == pytest.approx(1.267, abs=0.005)
    assert x0[-1] > x1[-1]  # passed each other
    assert y0s[-1] == pytest.approx(0.0017442, abs=2e-6)
    assert -y1[-1] == pytest.approx(0.0017473, abs=2e-6)


def test_case_keys(tmp_path: Path):
    text = couette(tmp_path, "repulsive", 0.004, 0.001, 1.0)
    with pytest.raises(CaseError, match="contact.range"):
        load_case(tmp_path, text, ["contact.range=0.0003"])
    with pytest.raises(CaseError, match="contact.min_gap"):
        load_case(tmp_path, text, ["contact.min_gap=0.002"])
    with pytest.raises(CaseError, match="only a rigid particle can start moving"):
        load_case(tmp_path, text, ["particles.0.velocity=[0.001, 0.0]",
                                   "particles.0.model=svk"])
    c = load_case(tmp_path, text, ["contact.stiffness=3.0", "contact.range=0.002"])
    m = contact.from_case(c, [1.0, 1.0])
    assert m is not None and m.law == contact.RepulsiveLaw(0.002, H, 3.0)
    # default stiffness: mu x shear rate x diameter here
    m = contact.from_case(load_case(tmp_path, text), [0.016, 0.016])
    assert m is not None and m.law.stiffness == pytest.approx(17.0 * 0.15 * D)


@pytest.mark.validate  # two 14 s collisions (make test < 10 min)
def test_collision_with_the_schur_complement(tmp_path: Path):
    """The same collision with the bodies' resistance from the Schur complement
    (solver.rigid_resistance = "schur"; two bodies alone would use the mode solves): the
    gap down to 1.26 h, the implicit contact Jacobian on A = -S. Measured: the
    trajectories agree to 3e-15 D over the 120 steps."""
    from dataclasses import replace

    out = {}
    for how in ("solves", "schur"):
        case = load_case(tmp_path, couette(tmp_path, "repulsive", 0.004, 0.001, 60.0))
        case = replace(case, solver=replace(case.solver, rigid_resistance=how))
        out[how], _ = run(Simulation(case, MPI.COMM_WORLD))
    a, b = out["solves"], out["schur"]
    assert a[:, 5].min() < 1.5 * H  # they came close
    assert np.abs(a[:, 1:6] - b[:, 1:6]).max() < 1e-10 * D
