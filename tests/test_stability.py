"""The explicit scheme's stable step (fsi.coupling.stability): the held-force Bathe step's
stability region, and a soft particle run at 0.9 and 1.1 times the printed step (the
stiff one: tests/test_coupling.py::test_explicit_limit_is_the_printed_3m_over_R)."""

from __future__ import annotations

import time

from mpi4py import MPI

import numpy as np
import pytest

from fsi.config import case as case_mod
from fsi.coupling import stability
from fsi.fluid.stokes import StokesSolver
from fsi.geometry.kinematics import rigid_modes
from fsi.simulation.simulation import Simulation

from conftest import DEMOS

# the paper's E = 3.7 Pa fibre material, coarsened
SOFT = DEMOS / "flexible_fibre" / "explicit_coarse.toml"


def test_held_force_region():
    """The Jury conditions of the characteristic polynomial agree with the
    amplification matrix's eigenvalues; y = 0 is stable iff x < 3; no y makes a mode
    with x below SAFE_X unstable (the minimum over y, 1.3727 at y = 5.44)."""
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(0, 8, 3000), rng.uniform(0, 300, 1000), rng.uniform(0, 8, 500)])
    y = np.concatenate([rng.uniform(0, 40, 3000), rng.uniform(0, 300, 1000), np.zeros(500)])
    eig = np.array([np.abs(np.linalg.eigvals(stability.held_force_amplification(a, b))).max()
                    for a, b in zip(x, y, strict=True)])
    jury = stability.held_force_stable(x, y)
    clear = np.abs(eig - 1.0) > 1e-9  # not on the boundary to round-off
    assert np.array_equal(jury[clear], eig[clear] <= 1.0)
    assert stability.held_force_stable(2.999, 0.0) and not stability.held_force_stable(3.001, 0.0)
    ys = np.linspace(0.0, 100.0, 20001)
    assert stability.held_force_stable(np.full_like(ys, stability.SAFE_X), ys).all()
    assert not stability.held_force_stable(1.3728, 5.441)
    # a massless or very stiff mode stays finite: stable iff r < k dt (y >> 1)
    assert stability.held_force_stable(0.9e30, 1e30, 1.0)
    assert not stability.held_force_stable(1.2e30, 1e30, 1.0)


def _oscillation(dt: float, steps: int) -> tuple[float, float, np.ndarray]:
    """The soft case run explicitly at ``dt``: its printed stable step, 3 m/R, and the
    step-to-step oscillation |v_n+1 - 2 v_n + v_n-1| of its loop velocities (max over
    the loop, per step)."""
    case = case_mod.load(SOFT, [f"time.dt={dt!r}", f"time.end={steps * dt!r}"])
    sim = Simulation(case, MPI.COMM_WORLD)
    v: list[np.ndarray] = []
    try:
        sim.run(lambda rec, s: v.append(s.flexible[0].loop_velocity().ravel()))
    finally:
        sim.close()
    assert sim.dt_stable is not None
    d2 = np.abs(np.diff(np.array(v), 2, axis=0)).max(axis=1)
    return sim.dt_stable, 3.0 * sim.inertia_time, d2


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_soft_explicit_limit_is_the_printed_step():
    """E = 3.7 Pa: the printed step is set by the loop's mesh-scale modes, not the
    rigid ones (3 m/R is ~1000 times larger). At 0.9 times it the start-up oscillation
    of the loop velocities decays over 80 steps, at 1.1 times it grows (by sqrt(1.1) a
    step in the linear analysis)."""
    t0 = time.perf_counter()
    dt_stable, rigid, _ = _oscillation(1e-9, 1)
    print(f"printed stable step {dt_stable:.4g} s, 3 m/R {rigid:.4g} s")
    assert dt_stable < 2e-3 * rigid
    growth = {}
    for f in (0.9, 1.1):
        d2 = _oscillation(f * dt_stable, 80)[2]
        assert len(d2) == 79  # all 80 steps ran
        growth[f] = d2[-10:].max() / d2[:10].max()
    print("growth over 80 steps", growth, f"({time.perf_counter() - t0:.0f} s)")
    assert growth[0.9] < 0.5
    assert growth[1.1] > 2.0


def test_strong_run_estimates_only_m_over_R(monkeypatch):
    """A strong run's first mesh solves the loads' problem and the three rigid modes of
    its deformable particle, no problem per loop dof, and prints no stable step; its m/R
    (from the rigid modes' wrenches) is the explicit estimate's (phi^T R_f phi) to
    round-off (measured relative difference 1.3e-15)."""
    counts: list[int] = []
    solve_many = StokesSolver.solve_many

    def counting(self, problems, keep=False):  # type: ignore[no-untyped-def]
        counts.append(len(problems))
        return solve_many(self, problems, keep)

    monkeypatch.setattr(StokesSolver, "solve_many", counting)
    strong = Simulation(case_mod.load(SOFT, ["coupling.scheme=strong", "coupling.split=motion"]),
                        MPI.COMM_WORLD)
    try:
        strong.prepare()
        assert strong.strong and strong.dt_stable is None
        assert sum(counts) == 1 + 3 * len(strong.flexible)
        R = stability.resistance(strong.fluid, strong.flexible_idx, strong.loops_now)
        p, loop = strong.flexible[0], strong.loops_now[strong.flexible_idx[0]]
        from_R = stability.inertia_time(R, rigid_modes(loop, p.center), p.mass, p.inertia)
        print(f"m/R {strong.inertia_time!r}, from R_f {from_R!r}, "
              f"relative {strong.inertia_time / from_R - 1:.1e}")
        assert strong.inertia_time == pytest.approx(from_R, rel=1e-12)
    finally:
        strong.close()
