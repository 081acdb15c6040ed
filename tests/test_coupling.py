"""Coupling: the force the solid takes is the fluid's, svk (explicit) agrees with rigid,
several particles."""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fsi.app.runner import run_case
from fsi.config import case as case_mod
from fsi.fluid.stokes import StokesSolver
from fsi.geometry.kinematics import rotation, wrench
from fsi.io import plots
from fsi.mesh.remesh import MeshSizes, Remesher
from fsi.particles.protocols import InterfaceLoads
from fsi.simulation.simulation import Simulation

from conftest import BOUNDED_COUETTE, COUETTE_CHANNEL, DEMOS, QUIET_OUTPUT, load_case, run_to_end


def held_still_reference(case: case_mod.Case, center: np.ndarray, angle: float,
                         size: float) -> np.ndarray:
    """Force and torque on the case's particle held still at (center, angle), from a
    fluid mesh of its own: the exact outline sampled at ``size`` (no solid, no coupler)."""
    shape = case.particles[0].shape_object()
    n = int(np.ceil(shape.perimeter() / size))
    v, m = shape.sample(n + n % 2)
    R = rotation(angle)
    loop = np.empty((2 * len(v), 2))
    loop[0::2], loop[1::2] = v @ R.T + center, m @ R.T + center
    flow = case.background_flow()
    half, h = 0.5 * case.channel.length, 0.5 * case.channel.height
    st = StokesSolver(MPI.COMM_WORLD, flow)
    try:
        with Remesher(MPI.COMM_WORLD, MeshSizes(size, case.mesh.size_far,
                                                case.mesh.refine_distance)) as rm:
            st.set_mesh(rm.build(-half, half, h, [loop]), [loop], (-half, half))
        return wrench(st.solve([None])[0], loop, center)
    finally:
        st.close()


def test_force_and_torque_handed_to_solid_are_the_fluids(tmp_path: Path):
    """The load the explicit scheme hands the svk solid in its first step (captured at
    the particle's ``step``), its force and torque against an independent fluid solve:
    the particle's exact outline held still on a fine mesh of its own (size 0.05 mm).
    The ellipse sits off the channel's centre so that the net force is not zero by
    symmetry. Measured (scale: max(|F|, |T| / (L/2)) = 0.168 N/m): 7.4e-5 of the scale
    (force), torque 4.5e-5 relative, at size_near 0.2 mm and solid_size 0.4 mm (the
    solid's boundary edges are the fluid's); 7.1e-4 at 0.4/0.8 mm, 9.6e-6 at 0.1/0.2 mm
    (discretisation, third order); the reference itself is within 1e-5 (0.1 mm vs
    0.05 mm). The solid takes it: after the step m dv/dt of its rigid fit is that
    force to 1e-15 (Bathe conserves momentum exactly for a held load), and I d omega/dt
    is the torque of the captured load about its nodes at t + dt to 1e-9."""
    center, angle = np.array([0.0, 0.003]), 30.0
    case = load_case(tmp_path, BOUNDED_COUETTE, [
        f"particles.0.angle={angle}", f"particles.0.center=[{center[0]}, {center[1]}]",
        "mesh.size_near=0.0002", "mesh.solid_size=0.0004"])
    ref = held_still_reference(case, center, np.radians(angle), 5e-5)
    sim = Simulation(case, MPI.COMM_WORLD)
    try:
        p = sim.particles[0]
        got: list[InterfaceLoads] = []
        step = p.step

        def recording_step(dt, loads=None, motion=None):
            got.append(loads)
            return step(dt, loads=loads, motion=motion)

        p.step = recording_step  # type: ignore[method-assign]
        loads = sim.prepare()
        x0, c0 = p.loop_points(), p.center
        assert np.abs(c0 - center).max() < 1e-12
        sim.advance(loads)
        (received,) = got
        assert received is not None and received.rigid_modes is None
        assert np.array_equal(received.half, received.full)  # held over the step
        W = wrench(received.full, x0, c0)
        scale = max(np.abs(ref[:2]).max(), abs(ref[2]) / (0.5 * p.shape.length))
        err = (W - ref) / np.array([scale, scale, 0.5 * p.shape.length * scale])
        print("received", W, "independent", ref, "error / scale", err,
              "torque relative", W[2] / ref[2] - 1)
        assert np.abs(err).max() < 2.5e-4
        assert abs(W[2] / ref[2] - 1) < 2.5e-4
        # the solid moved by it: momentum (exact) and angular acceleration at t + dt
        dt = case.time.dt
        assert np.abs(p.mass * p.v[:2] / dt - W[:2]).max() < 1e-12 * scale
        assert np.abs(p.mass * p.a[:2] - W[:2]).max() < 1e-12 * scale
        T1 = wrench(received.full, p.loop_points(), p.center)[2]
        print("I alpha", p.inertia * p.a[2], "torque at t + dt", T1)
        assert abs(p.inertia * p.a[2] / T1 - 1) < 1e-6
    finally:
        sim.close()


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_svk_explicit_agrees_with_rigid(tmp_path: Path):
    """Heavy ellipse (density 1.3e7, where dt = 0.5 s < 3 m/R ~ 1.4 s is stable) in the
    bounded channel: the half-turn times of the svk and rigid models agree within 1 %."""
    times = {}
    for model in ("svk", "rigid"):
        case = load_case(tmp_path, BOUNDED_COUETTE, [f"particles.0.model={model}"])
        summary, ts = run_to_end(case, tmp_path / model)
        if model == "svk":
            assert case.time.dt < summary.dt_stable
        times[model] = plots.half_turn_time(ts["time"], ts["angle"])
    diff = times["svk"] / times["rigid"] - 1
    print("half-turn times", times, f"difference {100 * diff:+.3f} %")
    assert abs(diff) < 0.01


TWO = COUETTE_CHANNEL + """
[[particles]]
shape = "square"
length = 0.003
center = [-0.002, 0.002]
density = 1300.0
model = "MODEL"
[[particles]]
shape = "square"
length = 0.003
center = [0.002, -0.002]
density = 1300.0
model = "MODEL"
[coupling]
scheme = "explicit"
[time]
dt = 0.5
end = 10.0
[mesh]
size_near = 0.0003
size_far = 0.002
refine_distance = 0.01
""" + QUIET_OUTPUT


def run_two(tmp_path: Path, model: str, density: float,
            overrides: list[str] | None = None) -> dict[str, np.ndarray]:
    text = TWO.replace("MODEL", model).replace("density = 1300.0", f"density = {density}")
    case = load_case(tmp_path, text, overrides)
    summary, ts = run_to_end(case, tmp_path / f"{model}-{density:g}")
    if model == "svk":
        assert case.time.dt < summary.dt_stable, summary.dt_stable
    return ts


def test_two_particles_point_symmetric(tmp_path: Path):
    """Two squares placed point-symmetrically (paper Table 4.7 layout): the motion stays
    point-symmetric (x2 = -x1, y2 = -y1, equal angles) and they drift apart in y."""
    ts = run_two(tmp_path, "rigid", 1300.0)
    a, b = ts["particle"] == 0, ts["particle"] == 1
    L = 0.003
    assert np.abs(ts["x"][a] + ts["x"][b]).max() < 1e-3 * L
    assert np.abs(ts["y"][a] + ts["y"][b]).max() < 1e-3 * L
    assert np.abs(ts["angle"][a] - ts["angle"][b]).max() < 1e-3
    # the upper particle moves right with the top wall; both rotate clockwise
    assert ts["x"][a][-1] > -0.002 and ts["angle"][a][-1] < -0.3
    gap = ts["y"][a] - ts["y"][b]
    print("vertical gap from", gap[0], "to", gap[-1])
    assert gap[-1] > gap[0]


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_two_svk_particles_converge_to_rigid(tmp_path: Path):
    """The same pair as svk particles (Eq. 3.16; heavy, so the explicit scheme is stable)
    approaches the rigid pair as dt shrinks: the explicit scheme lags the drag by one
    step, a first-order error (the rigid model is second order)."""
    end = ["time.end=4.0"]
    rig = run_two(tmp_path, "rigid", 1.3e8, ["time.dt=0.1", *end])
    errs = []
    for dt in (0.2, 0.1):
        svk = run_two(tmp_path, "svk", 1.3e8, [f"time.dt={dt}", *end])
        err = 0.0
        for k in (0, 1):
            s, r = svk["particle"] == k, rig["particle"] == k
            t_s, t_r = svk["time"][s], rig["time"][r]
            ang = np.interp(t_s, t_r, rig["angle"][r])
            err = max(err, np.abs(svk["angle"][s] - ang).max() / np.abs(ang).max())
        errs.append(err)
    print("relative angle difference svk vs rigid at dt = 0.2, 0.1:", errs)
    assert errs[1] < 0.02
    assert errs[1] < 0.6 * errs[0]


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_explicit_limit_is_the_printed_3m_over_R(tmp_path: Path):
    """The stability study's rectangle at density 1.3e6, explicit: at 0.9 times the
    printed stable step (3 m/R, derived for Bathe with the load held over the step)
    the start-up oscillation of the angular velocity decays over 40 steps, at 1.1
    times it grows."""
    demo = DEMOS / "coupling_stability" / "case.toml"
    base = ["coupling.scheme=explicit", "particles.0.density=1.3e6"]
    first = run_case(case_mod.load(demo, [*base, "time.end=0.001", "time.dt=0.001"]),
                     tmp_path / "probe", MPI.COMM_WORLD, progress=False)
    growth = {}
    for f in (0.9, 1.1):
        dt = f * first.dt_stable
        case = case_mod.load(demo, [*base, f"time.dt={dt!r}", f"time.end={40 * dt!r}"])
        w = run_to_end(case, tmp_path / f"x{f}")[1]["angular_velocity"]
        d2 = np.abs(np.diff(w, 2))  # the numerical mode alternates from step to step
        growth[f] = d2[-10:].max() / d2[:10].max()
    print("dt_stable", first.dt_stable, "growth over 40 steps", growth)
    assert growth[0.9] < 0.5
    assert growth[1.1] > 2.0
