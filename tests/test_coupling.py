"""Coupling: force transfer is exact, svk (explicit) agrees with rigid, several particles."""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

import numpy as np

from fsi import case as case_mod
from fsi import plots
from fsi.coupler import Simulation
from fsi.fluid import total_force_torque
from fsi.runner import run_case

from conftest import BOUNDED_COUETTE, COUETTE_CHANNEL, DEMOS, QUIET_OUTPUT, load_case, run_to_end


def test_force_and_torque_handed_to_solid_equal_fluids(tmp_path: Path):
    case = load_case(tmp_path, BOUNDED_COUETTE, ["particles.0.angle=30"])
    sim = Simulation(case, MPI.COMM_WORLD)
    try:
        forces, _, _ = sim.prepare()
        p = sim.particles[0]
        f_ext = p.embed(forces[0]).reshape(-1, 2)  # the solid's nodal load
        x = p.positions()
        c = p.center
        F_solid = f_ext.sum(axis=0)
        T_solid = float(np.sum((x[:, 0] - c[0]) * f_ext[:, 1] - (x[:, 1] - c[1]) * f_ext[:, 0]))
        # the fluid's nodal forces at the solid's loop nodes: exactly the solid's load
        # (so its power on any solid velocity, which is what the fluid is given, too)
        F_fluid, T_fluid = total_force_torque(forces[0], p.loop_points(), c)
        print("fluid", F_fluid, T_fluid, "solid", F_solid, T_solid)
        scale = abs(T_fluid) / 0.0045
        assert np.abs(F_solid - F_fluid).max() < 1e-12 * scale
        assert abs(T_solid - T_fluid) < 1e-12 * abs(T_fluid)
        # the fluid mesh's loop is the solid's rounded to q (Simulation._snap): its
        # lever arms differ by at most q / sqrt(2)
        q = 1e-5 * case.mesh.size_near
        snapped = np.abs(sim.loops_now[0] - p.loop_points())
        assert snapped.max() <= 0.5 * q * (1 + 1e-9)
        _, T_mesh = total_force_torque(forces[0], sim.loops_now[0], c)
        bound = q / np.sqrt(2) * np.linalg.norm(forces[0], axis=1).sum()
        print("torque on the fluid mesh", T_mesh, "bound", bound)
        assert abs(T_mesh - T_solid) <= bound
        assert abs(T_fluid) > 0  # a torque is actually transferred
    finally:
        sim.close()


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
