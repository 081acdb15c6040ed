"""The periodic channel: the constrained Stokes system exact on the undisturbed flows,
a circle crossing the periodic ends at a constant velocity with x continuous, the
periodic array's 1/L approach to the isolated circle of a long window, contact and
layout through the ends, and the refused combinations."""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fsi.fluid.stokes import StokesSolver
from fsi.geometry import layout
from fsi.geometry.cut import PeriodicCut
from fsi.io.output import read_timeseries
from fsi.mesh.remesh import MeshSizes, Remesher
from fsi.particles import contact
from fsi.physics.flows import DoubleCouette, Poiseuille
from fsi.simulation.domain import clearance, widest_gap
from fsi.simulation.simulation import Simulation

from conftest import COUETTE_CHANNEL, QUIET_OUTPUT, load_case, run_to_end

H, MU = 0.01, 17.0


def circle(cx: float, cy: float, r: float = 0.002, n: int = 32) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, 2 * n + 1)[:-1]
    return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])


@pytest.mark.parametrize("flow", [DoubleCouette(0.0015, H, MU, True),
                                  Poiseuille(0.003, H, MU, True)],
                         ids=["couette", "poiseuille"])
def test_undisturbed_periodic_flow_is_exact(flow):
    """No particle: the periodic system (Q^T K Q, the pressure's jump -G L and the
    traction it leaves on the ends) reproduces the quadratic velocity and the linear
    pressure to round-off; without the traction Poiseuille is off by O(1)."""
    comm = MPI.COMM_WORLD
    L = 0.04
    with Remesher(comm, MeshSizes(0.002, 0.002, 0.004)) as rm:
        mesh = rm.build(-0.5 * L, 0.5 * L, H, [], periodic=True)
    st = StokesSolver(comm, flow)
    try:
        st.set_mesh(mesh, [], (-0.5 * L, 0.5 * L), pressure_datum=0.003)
        assert st.pairs is not None and st.pairs.count > 0
        st.solve([])
        u, p = st.velocity_pressure()
        xu = u.function_space.tabulate_dof_coordinates()[:, :2]
        err_u = np.abs(u.x.array.reshape(-1, 2) - flow.velocity(xu.T).T).max()
        xp = p.function_space.tabulate_dof_coordinates()[:, :2]
        p_exact = flow.pressure_gradient * (0.003 - xp[:, 0])
        err_p = np.abs(p.x.array - p_exact).max()
        # the viscous stress scale mu U / h plus the drop over the period
        scale_p = MU * 0.003 / H + flow.pressure_gradient * L
        assert comm.allreduce(err_u, MPI.MAX) < 1e-10 * 0.003
        assert comm.allreduce(err_p, MPI.MAX) < 1e-8 * scale_p
        if flow.pressure_gradient:  # the ends' traction is what makes it exact
            st.pairs.load.set(0.0)
            st.solve([])
            u, _ = st.velocity_pressure()
            off = np.abs(u.x.array.reshape(-1, 2) - flow.velocity(xu.T).T).max()
            assert comm.allreduce(off, MPI.MAX) > 0.1 * flow.max_speed
    finally:
        st.close()


PERIODIC = COUETTE_CHANNEL.replace("length = 0.04", "length = LENGTH") + """periodic = true
[[particles]]
shape = "ellipse"
length = 0.002
aspect_ratio = 1.0
center = [0.012, 0.005]
density = 1300.0
model = "rigid"
[time]
dt = DT
end = END
[mesh]
size_near = 0.0001
""" + QUIET_OUTPUT


def periodic_case(length: float, dt: float, end: float) -> str:
    return (PERIODIC.replace("LENGTH", repr(length)).replace("DT", repr(dt))
            .replace("END", repr(end)))


def test_circle_crosses_the_periodic_ends_at_a_constant_velocity(tmp_path: Path):
    """A circle off the centreline (y = h/2) travels 1.4 periods of a 0.04 m channel:
    the channel is translation invariant, so its velocity is constant through every
    cut and crossing (to the remeshing noise, 1.2e-5), and x is continuous."""
    case = load_case(tmp_path, periodic_case(0.04, 2.0, 74.0))
    _, ts = run_to_end(case, tmp_path / "out")
    x, vx = ts["x"], ts["vx"]
    assert x[-1] - x[0] > 1.4 * 0.04  # crossed the ends: moved into the window twice
    v = vx[2:]  # past the start from rest
    assert np.ptp(v) < 3e-5 * v.mean()  # measured 1.2e-5 (a 0.16 m window: 7.5e-6)
    w = ts["angular_velocity"][2:]
    assert np.ptp(w) < 1e-4 * abs(w.mean())
    # continuous: every step past the first travels v dt (no jump of a period)
    travel = np.diff(x)[1:]
    assert np.allclose(travel, v.mean() * 2.0, rtol=1e-4, atol=0)
    assert np.abs(ts["y"] - 0.005).max() < 1e-7  # measured 1.7e-8 m, noise in vy


def test_periodic_array_tends_to_the_isolated_circle_as_one_over_length(tmp_path: Path):
    """With no mean pressure gradient a periodic array of circles carries its own
    flux, so its speed differs from an isolated circle's by O(1/L): +0.905 %,
    +0.453 %, +0.227 % at L = 0.04, 0.08, 0.16 m against a 0.16 m window following
    the circle (ratio 2.00 per doubling), and the 1/L extrapolation from the last two
    equals the isolated circle's to 1e-5."""
    speeds = []
    for length in (0.04, 0.08, 0.16):
        case = load_case(tmp_path, periodic_case(length, 1.0, 3.0))
        _, ts = run_to_end(case, tmp_path / f"p{length}")
        speeds.append(ts["vx"][1:].mean())
    long = periodic_case(0.16, 1.0, 3.0).replace("periodic = true", "follow = true")
    _, ts = run_to_end(load_case(tmp_path, long), tmp_path / "long")
    isolated = ts["vx"][1:].mean()
    excess = np.array(speeds) / isolated - 1.0
    assert np.all(excess > 0.0)
    ratios = excess[:-1] / excess[1:]
    assert np.allclose(ratios, 2.0, atol=0.03), ratios
    extrapolated = 2.0 * speeds[2] - speeds[1]
    assert abs(extrapolated / isolated - 1.0) < 1e-5


def test_cut_goes_through_the_widest_gap():
    L = 0.1
    lo, hi = np.array([-0.05, 0.01, 0.03]), np.array([-0.04, 0.02, 0.045])
    # free: (-0.04, 0.01) 0.05 wide, (0.02, 0.03), (0.045, 0.05 = -0.05 + L)
    assert np.mod(widest_gap(lo, hi, L), L) == pytest.approx(-0.015 + L)
    assert clearance(-0.015, lo, hi, L) == pytest.approx(0.025)
    assert clearance(0.015, lo, hi, L) < 0.0  # through the second particle
    # a particle straddling the ends: [0.045, 0.055] is [0.045, 0.05] and [-0.05, -0.045]
    assert clearance(0.0, np.array([0.045]), np.array([0.055]), L) == pytest.approx(0.045)


def test_contact_and_layout_see_through_the_periodic_ends():
    """Two circles at the two ends of a 0.04 m period are 0.0005 m apart through them:
    the layout check and the contact force find the pair (and not without the period);
    the rigid contact wrench on them is equal and opposite along x, with no torque."""
    L, r = 0.04, 0.002
    a, b = circle(-0.02 + r + 0.00025, 0.0), circle(0.02 - r - 0.00025, 0.0)
    assert not layout.problems([a, b], H, -0.03, 0.03, 0.001)
    found = layout.problems([a, b], H, -0.02, 0.02, 0.001, period=L)
    assert [q.kind for q in found] == ["too_close"]
    law = contact.RepulsiveLaw(range=0.001, min_gap=0.0001, stiffness=1e-3)
    assert not contact.ContactModel(law, H).touches([a, b])
    model = contact.ContactModel(law, H, period=L)
    (touch,) = model.touches([a, b])
    assert touch.g == pytest.approx(0.0005, rel=1e-3)
    q = np.array([-0.02 + r + 0.00025, 0.0, 0.0, 0.02 - r - 0.00025, 0.0, 0.0])
    Fc, _ = model.rigid_wrench([a, b], [0, 1], q)(q)
    assert Fc[0] > 0.0 and Fc[3] == pytest.approx(-Fc[0])  # a pushed to +x, b to -x
    assert np.abs(Fc[[1, 2, 4, 5]]).max() < 1e-9 * Fc[0]


def test_periodic_with_follow_is_refused(tmp_path: Path, capsys):
    text = periodic_case(0.04, 1.0, 2.0).replace("periodic = true",
                                                 "periodic = true\nfollow = true")
    from fsi.app.cli import main

    f = tmp_path / "case.toml"
    f.write_text(text)
    code = main(["run", str(f), "-o", str(tmp_path / "r"), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert "channel.follow" in err and "periodic" in err, err


def test_resume_through_the_periodic_ends_is_exact(tmp_path: Path):
    """Run to 40 s (the circle moved into the window once), resume to 76 s (dt 4 s):
    the same time series, byte for byte, as one run (the window and the offsets
    checkpointed)."""
    from fsi.app.cli import main
    from fsi.simulation import checkpoint

    f = tmp_path / "case.toml"
    f.write_text(periodic_case(0.04, 4.0, 76.0))
    assert main(["run", str(f), "-o", str(tmp_path / "one"), "--quiet"]) == 0
    assert main(["run", str(f), "-o", str(tmp_path / "two"), "--quiet",
                 "--set", "time.end=40.0"]) == 0
    saved = checkpoint.read(tmp_path / "two" / checkpoint.NAME)["simulation"]
    assert saved["offsets"] == [pytest.approx(0.04)]  # moved back by one period
    assert main(["resume", str(tmp_path / "two"), "--quiet", "--set", "time.end=76.0"]) == 0
    one = (tmp_path / "one" / "timeseries.csv").read_bytes()
    assert one == (tmp_path / "two" / "timeseries.csv").read_bytes()


def test_wall_shear_of_undisturbed_couette_is_mu_times_the_shear_rate():
    """The walls' consistent reactions give mu G on both walls, periodic or not, to
    round-off."""
    comm = MPI.COMM_WORLD
    for periodic in (True, False):
        flow = DoubleCouette(0.0015, H, MU, periodic)
        with Remesher(comm, MeshSizes(0.002, 0.002, 0.004)) as rm:
            mesh = rm.build(-0.02, 0.02, H, [], periodic=periodic)
        st = StokesSolver(comm, flow)
        try:
            st.set_mesh(mesh, [], (-0.02, 0.02))
            st.solve([])
            top, bottom = st.wall_shear()
            assert top == pytest.approx(MU * flow.shear_rate, rel=1e-10)
            assert bottom == pytest.approx(MU * flow.shear_rate, rel=1e-10)
        finally:
            st.close()


# a cut of three slanted segments (|dx/dy| up to 0.22) from wall to wall, at x ~ -0.02
ZIGZAG = np.array([[-0.0200, -H], [-0.0178, -0.3 * H], [-0.0214, 0.4 * H], [-0.0196, H]])


@pytest.mark.parametrize("flow", [DoubleCouette(0.0015, H, MU, True),
                                  Poiseuille(0.003, H, MU, True)],
                         ids=["couette", "poiseuille"])
def test_undisturbed_flow_is_exact_through_a_polyline_cut(flow):
    """No particle, the window's ends a zigzag and its copy one period on: the nodes
    paired along slanted edges and the pressure jump's traction G L n ds (n ds =
    (dy, -dx)) give the undisturbed flow to round-off (7e-15 and 3e-15 m/s); with
    the traction's y part left out Poiseuille is off by 0.31 of its speed."""
    comm = MPI.COMM_WORLD
    L = 0.04
    cut = PeriodicCut(ZIGZAG, L)
    with Remesher(comm, MeshSizes(0.002, 0.002, 0.004)) as rm:
        mesh = rm.build(cut.x0, cut.x0 + L, H, [], periodic=True, cut=cut)
    st = StokesSolver(comm, flow)
    try:
        st.set_mesh(mesh, [], (cut.x0, cut.x0 + L), pressure_datum=0.003, cut=cut)
        assert st.pairs is not None and st.pairs.count > 0
        u, p = _undisturbed_errors(st, flow, L)
        assert u < 1e-10 * 0.003
        assert p < 1e-8 * (MU * 0.003 / H + flow.pressure_gradient * L)
        if flow.pressure_gradient:
            ydofs = st.vel_dofs[1][st.vel_dofs[1] < st.n_owned]
            st.pairs.load.array[ydofs] = 0.0
            u, _ = _undisturbed_errors(st, flow, L)
            assert u > 0.1 * flow.max_speed  # measured 0.31
    finally:
        st.close()


def _undisturbed_errors(st: StokesSolver, flow, L: float) -> tuple[float, float]:
    """The largest velocity and pressure errors against the undisturbed flow."""
    comm = MPI.COMM_WORLD
    st.solve([])
    u, p = st.velocity_pressure()
    xu = u.function_space.tabulate_dof_coordinates()[:, :2]
    err_u = np.abs(u.x.array.reshape(-1, 2) - flow.velocity(xu.T).T).max()
    xp = p.function_space.tabulate_dof_coordinates()[:, :2]
    err_p = np.abs(p.x.array - flow.pressure_gradient * (0.003 - xp[:, 0])).max()
    return comm.allreduce(err_u, MPI.MAX), comm.allreduce(err_p, MPI.MAX)


def test_free_circle_moves_the_same_with_a_polyline_cut(tmp_path: Path):
    """The periodic channel is translation invariant, so where its window is cut does
    not move a free circle: a zigzag cut passing 0.63 mm from it gives its velocity
    and spin as the vertical cut does, to the two meshes' difference (measured
    2.0e-6 and 2.6e-6 relative)."""
    case = load_case(tmp_path, periodic_case(0.04, 1.0, 1.0).replace(
        "center = [0.012, 0.005]", "center = [-0.012, 0.005]"))
    out = {}
    for name, cut in (("straight", None), ("zigzag", PeriodicCut(ZIGZAG + (0.0074, 0.0),
                                                                0.04))):
        sim = Simulation(case, MPI.COMM_WORLD)
        try:
            sim.domain.cut = cut
            loads = sim.prepare()
            assert (sim.domain.cut is None) == (cut is None)  # the zigzag was kept
            out[name] = -np.linalg.solve(loads.A, loads.F0)
        finally:
            sim.close()
    a, b = out["straight"], out["zigzag"]
    assert abs(b[0] - a[0]) < 1e-5 * abs(a[0])
    assert abs(b[2] - a[2]) < 1e-5 * abs(a[2])


def brick_wall_case(end: float, shift: float = 2.5e-3 / 3) -> str:
    """Twelve 2 mm disks in three rows (y = -3, 0, 3 mm), four a row in a 0.01 m
    period, each row shifted by ``shift`` (a third of their spacing): no vertical line
    misses them all, so the window is cut by a polyline through the gaps
    (tests/test_cut.py)."""
    disks = "".join(f"""
[[particles]]
shape = "ellipse"
length = 0.002
aspect_ratio = 1.0
center = [{(i * 2.5e-3 + k * shift) % 0.01 - 0.005!r}, {y!r}]
model = "rigid"
""" for k, y in enumerate((-3e-3, 0.0, 3e-3)) for i in range(4))
    return f"""
[flow]
kind = "double_couette"
viscosity = 17.0
wall_speed = 0.00075
[channel]
length = 0.01
height = 0.01
periodic = true
{disks}
[time]
dt = 1.0
end = {end!r}
[mesh]
size_near = 0.0001
""" + QUIET_OUTPUT


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_a_brick_wall_is_sheared_through_a_polyline_cut(tmp_path: Path):
    """The brick wall sheared for 3 s: the window is a polyline cut (no vertical line
    is free), the walls' viscosity equals stresslets + contacts to round-off (the
    shear test function (y, 0) is periodic through any cut, so this holds only if the
    nodes are paired along the slanted ends), and a run resumed at 2 s writes the
    same bytes."""
    from fsi.app.cli import main
    from fsi.simulation import checkpoint

    f = tmp_path / "case.toml"
    f.write_text(brick_wall_case(3.0))
    assert main(["run", str(f), "-o", str(tmp_path / "one"), "--quiet"]) == 0
    saved = checkpoint.read(tmp_path / "one" / checkpoint.NAME)["simulation"]
    assert saved["cut"] is not None and len(saved["cut"]) > 2
    r = read_timeseries(tmp_path / "one" / "rheology.csv")
    balance = (r["relative_viscosity"] - r["relative_viscosity_stresslet"]
               - r["relative_viscosity_contact"])[r["time"] > 0.0]
    assert np.abs(balance).max() < 1e-8
    f.write_text(brick_wall_case(2.0))
    assert main(["run", str(f), "-o", str(tmp_path / "two"), "--quiet"]) == 0
    assert main(["resume", str(tmp_path / "two"), "--quiet", "--set", "time.end=3.0"]) == 0
    for name in ("timeseries.csv", "rheology.csv"):
        assert ((tmp_path / "one" / name).read_bytes()
                == (tmp_path / "two" / name).read_bytes()), name
