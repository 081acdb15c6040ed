"""Strong coupling (IQN-ILS + implicit rigid-mode resistance) for svk particles."""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fsi import case as case_mod
from fsi import plots
from fsi.coupler import Simulation
from fsi.fluid import total_force_torque
from fsi.runner import run_case

from conftest import BOUNDED_COUETTE, load_case, run_cli, run_to_end

# the bounded-Couette ellipse at its physical density, strongly coupled
STRONG = ["particles.0.density=1300.0", "coupling.scheme=strong", "time.dt=0.25"]


def load(tmp_path: Path, overrides: list[str]) -> case_mod.Case:
    return load_case(tmp_path, BOUNDED_COUETTE, [*STRONG, *overrides])


# the rigid particle's interface vertices (n_boundary of size_near 0.4 mm): compare
# like with like (with solid_size 0.8 mm the svk loop has 26 vertices against 50, a
# +2 % resolution offset that once cancelled a -3.5 % time lag)
SAME_LOOP = "mesh.solid_size=0.0004"


def angle_at_end(tmp_path: Path, model: str, dt: float, end: float) -> float:
    case = load(tmp_path, [f"particles.0.model={model}", f"time.dt={dt}",
                           f"time.end={end}", SAME_LOOP])
    _, ts = run_to_end(case, tmp_path / f"{model}-{dt}")
    assert ts["time"][-1] == pytest.approx(end)
    return float(ts["angle"][-1])


def loop_flux(points: np.ndarray, v: np.ndarray) -> float:
    """int v . n ds over a closed P2 loop (vertex, midside, ...), counter-clockwise."""
    g, w = np.polynomial.legendre.leggauss(4)
    s, w = 0.5 * (g + 1.0), 0.5 * w
    N = np.stack([2 * (s - 0.5) * (s - 1), -4 * s * (s - 1), 2 * s * (s - 0.5)])
    dN = np.stack([4 * s - 3, 4 - 8 * s, 4 * s - 1])
    total = 0.0
    for e in range(len(points) // 2):
        idx = [2 * e, 2 * e + 1, (2 * e + 2) % len(points)]
        dx, vq = dN.T @ points[idx], N.T @ v[idx]
        total += float(np.sum(w * (vq[:, 0] * dx[:, 1] - vq[:, 1] * dx[:, 0])))
    return total


def test_strong_svk_turns_with_the_rigid_model(tmp_path: Path):
    """Bounded Couette, dt = 0.5 s, the same interface vertices: the stiff svk ellipse's
    angle at t = 50 s (past the fast turn through the vertical) is the rigid model's
    within 0.1 % (measured 0.021 %; before the velocities reached the fluid as the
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
        perimeter = float(np.sum(np.linalg.norm(np.diff(loop[::2], axis=0, append=loop[:1]),
                                                axis=1)))
        flux = loop_flux(loop, v) / (np.abs(v).max() * perimeter)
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
    (measured 2.04; 1.94 with dt 0.0625 too); the rigid model's, for comparison, 2.04."""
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
    interface vertices (half turn within 0.2 %)."""
    times, iters = {}, None
    for model in ("svk", "rigid"):
        case = load(tmp_path, [f"particles.0.model={model}", f"time.dt={dt}", SAME_LOOP])
        out = tmp_path / model
        summary, ts = run_to_end(case, out)
        times[model] = plots.half_turn_time(ts["time"], ts["angle"])
        if model == "svk":
            assert case.time.dt > 1000 * summary.dt_stable
            log = np.loadtxt(out / "coupling.csv", delimiter=",", skiprows=1)
            iters = log[:, 1]
            assert np.all(log[:, 2] <= 1e-6)
    diff = times["svk"] / times["rigid"] - 1
    print("half-turn", times, f"{100 * diff:+.3f} %", "iterations mean", iters.mean(),
          "max", iters.max())
    assert abs(diff) < 0.002
    assert iters.mean() <= 10


def test_strong_step_hands_the_fluid_force_to_the_solid(tmp_path: Path):
    """After a converged coupled step, the load the solid received at t + dt equals the
    coupled fluid model's force for the solid's final interface velocity (the Stokes
    response on this step's mesh plus the extrapolated change of geometry), to the
    coupling tolerance. Scale: the force and torque on the particle held still."""
    case = load(tmp_path, ["particles.0.angle=40", "time.dt=0.25"])
    sim = Simulation(case, MPI.COMM_WORLD)
    try:
        for _ in range(3):
            sim.advance(sim.prepare())
        last = sim.last_coupling
        loop = sim.loops_now[0]
        c = sim.particles[0].center
        true = sim.fluid.solve([last.fluid_velocity[0]])[0] + last.geometric[0]
        Ft, Tt = total_force_torque(true, loop, c)
        Fa, Ta = total_force_torque(last.applied[0], loop, c)
        Fb, Tb = total_force_torque(last.background[0], loop, c)
        print("fluid", Ft, Tt, "applied", Fa, Ta, "held still", Fb, Tb,
              "iterations", sim.coupling_log)
        assert abs(Tb) > 0
        assert np.abs(Fa - Ft).max() < 1e-5 * abs(Tb) / 0.0045
        assert abs(Ta - Tt) < 1e-5 * abs(Tb)
    finally:
        sim.close()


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
