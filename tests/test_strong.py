"""Strong coupling (IQN-ILS + implicit rigid-mode resistance) for svk particles."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fsi.app.runner import run_case
from fsi.config import case as case_mod
from fsi.coupling.rigid_modes import mode_problems
from fsi.fluid.interface import loop_flux, loop_length
from fsi.geometry.kinematics import wrench
from fsi.io import plots
from fsi.simulation.simulation import Simulation

from conftest import BOUNDED_COUETTE, DEMOS, load_case, run_cli, run_to_end

# the bounded-Couette ellipse at its physical density, strongly coupled
STRONG = ["particles.0.density=1300.0", "coupling.scheme=strong", "time.dt=0.25"]


def load(tmp_path: Path, overrides: list[str]) -> case_mod.Case:
    return load_case(tmp_path, BOUNDED_COUETTE, [*STRONG, *overrides])


# the rigid particle's interface vertices (n_boundary of size_near 0.4 mm): compare
# like with like (with solid_size 0.8 mm the svk loop has 26 vertices against 50, a
# +2 % resolution offset that once cancelled a -3.5 % time lag)
SAME_LOOP = "mesh.solid_size=0.0004"


def explicit_stable_step(case: case_mod.Case) -> float:
    """The explicit scheme's estimated stable step for ``case`` on its first mesh."""
    explicit = dataclasses.replace(case, coupling=dataclasses.replace(case.coupling,
                                                                      scheme="explicit"))
    probe = Simulation(explicit, MPI.COMM_WORLD)
    try:
        probe.prepare()
        assert probe.dt_stable is not None
        return probe.dt_stable
    finally:
        probe.close()


def angle_at_end(tmp_path: Path, model: str, dt: float, end: float) -> float:
    case = load(tmp_path, [f"particles.0.model={model}", f"time.dt={dt}",
                           f"time.end={end}", SAME_LOOP])
    _, ts = run_to_end(case, tmp_path / f"{model}-{dt}")
    assert ts["time"][-1] == pytest.approx(end)
    return float(ts["angle"][-1])


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_strong_svk_turns_with_the_rigid_model(tmp_path: Path):
    """Bounded Couette, dt = 0.5 s, the same interface vertices: the stiff svk ellipse's
    angle at t = 50 s (past the fast turn through the vertical) is the rigid model's
    within 0.1 % (measured +0.023 %; before the velocities reached the fluid as the
    loop's rigid motion, the nodal secant velocities' O(omega^2 dt) dilation left it
    15 % behind). And the interface data the fluid took in the last step has no net
    flux (the dilation's signature: 2e-3 of |v| x perimeter before)."""
    svk = angle_at_end(tmp_path, "svk", 0.5, 50.0)
    rigid = angle_at_end(tmp_path, "rigid", 0.5, 50.0)
    case = load(tmp_path, ["particles.0.model=svk", "time.dt=0.5", SAME_LOOP])
    sim = Simulation(case, MPI.COMM_WORLD)
    try:
        for _ in range(20):
            sim.advance(sim.prepare())
        v, loop = sim.last_coupling.fluid_velocity[0], sim.loops_now[0]
        flux = loop_flux(loop, v) / (np.abs(v).max() * loop_length(loop))
    finally:
        sim.close()
    print(f"angle at 50 s: svk {svk:.6f}, rigid {rigid:.6f} ({100 * (svk / rigid - 1):+.4f} %);"
          f" relative net interface flux {flux:.2e}")
    assert abs(svk / rigid - 1) < 1e-3
    assert abs(flux) < 1e-7


@pytest.mark.validate  # 3 runs, 700 strongly coupled steps, ~3 min
def test_strong_svk_is_second_order_bounded(tmp_path: Path):
    """Angle at t = 50 s for dt 0.5, 0.25, 0.125 s (fixed interface resolution): the
    observed order log2(d1 / d2) of the successive differences is at least 1.8
    (measured 2.04); the rigid model's, for comparison, 2.04."""
    angles = [angle_at_end(tmp_path, "svk", dt, 50.0) for dt in (0.5, 0.25, 0.125)]
    d1, d2 = angles[0] - angles[1], angles[1] - angles[2]
    order = float(np.log2(d1 / d2))
    print("svk angles at 50 s", angles, "observed order", order)
    assert order >= 1.8


@pytest.mark.validate  # 4 half turns, ~4 min
@pytest.mark.parametrize("dt", [0.5, 0.25])
def test_strong_svk_at_physical_density_matches_rigid(tmp_path: Path, dt: float):
    """Density 1300 and dt = 0.5 / 0.25 s, over 1500 times the explicit scheme's stable
    step: the strongly coupled svk ellipse turns like the rigid one with the same
    interface vertices (half turn within 0.05 %; measured -0.011 % and -0.003 %)."""
    times, iters = {}, None
    for model in ("svk", "rigid"):
        case = load(tmp_path, [f"particles.0.model={model}", f"time.dt={dt}", SAME_LOOP])
        out = tmp_path / model
        summary, ts = run_to_end(case, out)
        times[model] = plots.half_turn_time(ts["time"], ts["angle"])
        if model == "svk":
            assert summary.dt_stable is None  # a strong run estimates m/R only
            assert case.time.dt > 1000 * explicit_stable_step(case)
            log = np.loadtxt(out / "coupling.csv", delimiter=",", skiprows=1)
            iters = log[:, 1]
            assert np.all(log[:, 2] <= 1e-6)
    diff = times["svk"] / times["rigid"] - 1
    print("half-turn", times, f"{100 * diff:+.3f} %", "iterations mean", iters.mean(),
          "max", iters.max())
    assert abs(diff) < 0.0005
    assert iters.mean() <= 10


def rigid_loads(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    """Nodal forces on particle 0 on the current mesh: held still (walls moving), and
    per unit rigid mode (U, V, Omega) about its current centre (walls still)."""
    p = sim.particles[0]
    res = sim.fluid.solve_many([([None], True), *mode_problems([(0, p)], sim.loops_now)])
    return res[0][0], np.stack([r[0] for r in res[1:]])


def steps_to(tmp_path: Path, dt: float, t_end: float, extra: tuple[str, ...] = ()
             ) -> tuple[Simulation, tuple[np.ndarray, np.ndarray]]:
    """The strongly coupled ellipse (angle 40) stepped to t_end; the rigid loads on the
    last step's mesh (at t_end - dt)."""
    work = tmp_path / f"dt{dt}"
    work.mkdir()
    case = load_case(work, BOUNDED_COUETTE,
                     [*STRONG, "particles.0.angle=40", f"time.dt={dt}", *extra])
    sim = Simulation(case, MPI.COMM_WORLD)
    for _ in range(round(t_end / dt)):
        loads = sim.prepare()
        last_mesh = rigid_loads(sim)
        sim.advance(loads)
    return sim, last_mesh


def test_geometric_term_is_the_change_between_meshes(tmp_path: Path):
    """The strong scheme's geometric term (the change of the fluid load over the step
    from the change of configuration, extrapolated from the last two meshes) against
    the change itself: the force at the solid's rigid velocity at t + dt on a fresh mesh
    of the t + dt configuration minus that on the step's mesh (held still plus rigid
    modes, independent solves). The ellipse 2 mm above the centre line, so that it
    translates and the net force changes too; third step, dt = 0.25 s. The change is
    1.8 % of the held-still torque and 0.42 % of the force scale; measured error 4.7 %
    of the change (torque), 12.7 % (force; 2.7 % / 16 % and 0.12 % / 2.6 % at
    dt = 0.125, 0.0625 s: remeshing noise, not a clean order). A dropped term is a
    100 % error, half of it 44-48 %."""
    sim, (bg0, m0) = steps_to(tmp_path, 0.25, 0.75, ("particles.0.center=[0.0, 0.002]",))
    try:
        geo = sim.last_coupling.geometric[0]
        sim.prepare()  # the t + dt configuration's own mesh
        bg1, m1 = rigid_loads(sim)
        p = sim.particles[0]
        q = p.v  # the solid's rigid velocity at t + dt
        actual = bg1 + np.tensordot(q, m1, axes=1) - (bg0 + np.tensordot(q, m0, axes=1))
        loop, c = p.loop_points(), p.center
        Wa, Wg = wrench(actual, loop, c), wrench(geo, loop, c)
        Tb = abs(wrench(bg1, loop, c)[2])
        err_f = np.linalg.norm(Wg[:2] - Wa[:2]) / np.linalg.norm(Wa[:2])
        err_t = abs(Wg[2] - Wa[2]) / abs(Wa[2])
        print("actual change", Wa, "geometric term", Wg, "held-still torque", Tb,
              "errors: force", err_f, "torque", err_t)
        assert abs(Wa[2]) > 0.01 * Tb  # the configuration does change the load
        assert err_t < 0.1
        assert err_f < 0.25
    finally:
        sim.close()


def test_strong_step_ends_force_free_on_a_fresh_mesh(tmp_path: Path):
    """Density 1300 (m/R ~ 5e-5 s): the particle is force- and torque-free, so at t + dt
    the fluid's force at the solid's velocity on a mesh rebuilt at the t + dt
    configuration (not the step's mesh, its factorisation or the geometric term) is
    m a ~ 0, up to the extrapolation error (second order) and remeshing noise. Scale:
    the held-still torque / (L / 2). Measured at t = 0.75 s: force 1.25e-4 (dt = 0.25 s),
    3.2e-5 (0.125 s), falling 3.9 x; torque 5.1e-4, 7.6e-4 (noise). With the solid's
    nodal secant velocities put on the t_n nodes as they are (the code before 06265c2):
    force 1.5e-2, 8.0e-3 (first order), torque 2.3e-2; without the geometric term:
    torque 1.6e-2, 7.7e-3."""
    err = {}
    for dt in (0.25, 0.125):
        sim, _ = steps_to(tmp_path, dt, 0.75)
        try:
            p = sim.particles[0]
            Tb = abs(wrench(sim.last_coupling.background[0], sim.loops_now[0], p.center)[2])
            fresh = sim.prepare().forces[0]
            W = wrench(fresh, p.loop_points(), p.center)
            ma = np.array([p.mass * p.a[0], p.mass * p.a[1], p.inertia * p.a[2]])
            scale = Tb / (0.5 * p.shape.length)
            err[dt] = (np.linalg.norm(W[:2] - ma[:2]) / scale, abs(W[2] - ma[2]) / Tb)
        finally:
            sim.close()
    print("force, torque imbalance on a fresh mesh at t + dt:", err)
    for dt in err:
        assert err[dt][0] < 5e-4
        assert err[dt][1] < 2e-3
    assert err[0.125][0] < err[0.25][0] / 3.0  # second order (first: / 2)


def test_unconverged_step_stops_cleanly(tmp_path: Path, capsys):
    """A step that does not converge stops the run with the step, the residual and
    what to change; the results so far are kept (exit status 1)."""
    sets = [a for o in [*STRONG, "coupling.max_iterations=1", "time.end=2.0"] for a in ("--set", o)]
    rc, out, text = run_cli(tmp_path, BOUNDED_COUETTE, capsys, *sets)
    assert rc == 1
    assert "strong coupling did not converge in 1 iterations" in text
    assert "lower time.dt or raise coupling.max_iterations" in text
    assert (out / "timeseries.csv").read_text().count("\n") == 2  # header + t = 0


def test_slow_step_says_where_it_is(tmp_path: Path, capsys):
    """With the slow-step threshold at 0 s every coupling iteration is 'slow': the run
    prints the iteration, residual and the solid's Newton work (as a stuck step would
    every minute)."""
    case = load(tmp_path, ["time.end=0.5"])
    summary = run_case(case, tmp_path / "out", MPI.COMM_WORLD, progress=False, slow_step=0.0)
    assert summary.stopped is None
    said = [ln for ln in capsys.readouterr().out.splitlines() if "this step has run" in ln]
    log = np.loadtxt(tmp_path / "out" / "coupling.csv", delimiter=",", skiprows=1)
    assert len(said) == int(log[:, 1].sum())  # one line per coupling iteration
    assert "coupling iteration 1 (max" in said[0] and "Newton took" in said[0]


def test_two_deformable_particles_feel_each_others_motion(tmp_path: Path):
    """Two nearly rigid svk disks (E = 2.55e5 Pa, load split) 1.5 diameters apart move
    as the same two rigid bodies: each one's geometric load change includes how the
    forces the other's rigid modes put on it change with the configuration, and they
    are released together (each force free with the other moving). Measured at
    t = 1.5 s, dt = 0.5 s: particle 0's vx 0.095 % off the rigid bodies' (0.028 % at
    dt = 0.25 s); released one at a time, each with the other held still, 1.8 %
    (0.9 %), and without the cross terms as well 10.8 % (5.7 %)."""
    runs = {}
    for model in ("svk", "rigid"):
        case = case_mod.load(DEMOS / "suspension" / "soft.toml", [
            "suspension.count=2", "particles.youngs_modulus=2.55e5", "time.end=1.5",
            f"particles.model={model}", "output.figures=false", "output.progress=false"])
        sim = Simulation(case, MPI.COMM_WORLD)
        rows: list = []
        try:
            sim.run(lambda rec, s, rows=rows: rows.append(rec.rows[0].velocity[0]))
        finally:
            sim.close()
        runs[model] = rows[-1]
    err = abs(runs["svk"] - runs["rigid"]) / abs(runs["rigid"])
    print("svk against rigid, vx at t = 1.5 s:", runs, err)
    assert 5e-4 < err < 1.5e-3
