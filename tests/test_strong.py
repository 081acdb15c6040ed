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


@pytest.mark.validate  # 400 strongly coupled steps, ~90 s: make validate
def test_strong_svk_at_physical_density_matches_rigid(tmp_path: Path):
    """Density 1300 and dt = 0.25 s, over 1500 times the explicit scheme's stable step:
    the strongly coupled svk ellipse turns like the rigid one (half turn within 1 %)."""
    times, iters = {}, None
    for model in ("svk", "rigid"):
        case = load(tmp_path, [f"particles.0.model={model}"])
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
    assert abs(diff) < 0.01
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
