"""A run driven from Python: ``sim.run(end=...)`` in pieces, ``sim.state``, ``sim.fields()``
and a wall speed changed between calls (Stokes flow is linear in it)."""

from __future__ import annotations

import numpy as np
import pytest

import fsi

from conftest import DEMOS

SMALL = ["channel.length=0.04", "channel.height=0.02", "mesh.size_near=0.0008",
         "mesh.size_far=0.004", "mesh.refine_distance=0.004", "time.dt=0.5",
         "output.progress=false"]


def test_a_run_in_pieces_with_the_wall_speed_doubled_between_them():
    case = fsi.load(DEMOS / "jeffery" / "coarse.toml", SMALL)
    v = case.flow.wall_speed
    sim = fsi.Simulation(case)
    ref = fsi.Simulation(case)
    try:
        sim.run(end=0.0)  # the state at t = 0 only, its fluid solved
        s0 = sim.state
        assert (s0.t, s0.step) == (0.0, 0) and len(s0.particles) == 1
        assert s0.particles[0].force is not None
        grid = sim.fields()
        assert {"velocity", "pressure"} <= set(grid.point_data.keys())
        top = np.isclose(grid.points[:, 1], 0.01)
        assert top.sum() > 10
        np.testing.assert_allclose(grid.point_data["velocity"][top, 0], v, rtol=1e-12)
        # the particle held still (F0): its force is linear in the wall speed
        held = sim.prepare().F0.copy()
        sim.set_flow(wall_speed=2 * v)
        assert sim.case.flow.wall_speed == 2 * v
        np.testing.assert_allclose(sim.prepare().F0, 2 * held, rtol=1e-9,
                                   atol=1e-12 * np.abs(held).max())
        # the next step moves it twice as fast as the same step at the old speed
        sim.run(end=0.5)
        ref.run(end=0.5)
        s1, r1 = sim.state, ref.state
        assert (s1.t, s1.step) == (0.5, 1)
        np.testing.assert_allclose(s1.particles[0].velocity[2], 2 * r1.particles[0].velocity[2],
                                   rtol=1e-3)
        assert abs(r1.particles[0].velocity[2]) > 0.01  # it turns: omega ~ -gamma/2 (flat)
        grid = sim.fields()
        top = np.isclose(grid.points[:, 1], 0.01)
        np.testing.assert_allclose(grid.point_data["velocity"][top, 0], 2 * v, rtol=1e-12)
        with pytest.raises(ValueError, match="no max speed"):
            sim.set_flow(max_speed=1.0)
    finally:
        sim.close()
        ref.close()


def test_a_changed_flow_is_a_fresh_start_at_the_new_speed():
    """set_flow between run() calls: the next step is the one a simulation restored from
    the same state at the new speed, without extrapolation history, takes (to every
    digit). Extrapolating the rigid body's F0 from the slower flow's mesh instead turned
    the ellipse of demos/jeffery/driven.py 2.5x as far as the step before the doubling,
    against 2.01x now (fails without ``forget_history``)."""
    from dataclasses import replace

    case = fsi.load(DEMOS / "jeffery" / "coarse.toml", SMALL)
    v = case.flow.wall_speed
    faster = replace(case, flow=replace(case.flow, wall_speed=2 * v))
    sim, fresh = fsi.Simulation(case), fsi.Simulation(faster)
    try:
        sim.run(end=1.0)
        state = sim.checkpoint()
        state["integrator"] = {}
        sim.set_flow(wall_speed=2 * v)
        sim.run(end=1.5)
        fresh.restore(state)
        fresh.run(end=1.5)
        a, b = sim.state.particles[0], fresh.state.particles[0]
        assert (a.angle, *a.velocity) == (b.angle, *b.velocity)
    finally:
        sim.close()
        fresh.close()

