"""The rigid bodies' resistance from the Schur complement of the factorisation
(solver.rigid_resistance = "schur") against one solve per unit mode ("solves"): the
same F0, A and nodal forces on one mesh, the same Dirichlet solutions at any
velocities, the same run; and "auto" picks it from four bodies on one rank."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fsi.config import case as case_mod
from fsi.config.schema import CaseError
from fsi.fluid.stokes import StokesSolver
from fsi.simulation import loads as fluid_loads
from fsi.simulation.simulation import Simulation

from conftest import COUETTE_CHANNEL, QUIET_OUTPUT, load_case

RIGID = """
[[particles]]
shape = "ellipse"
length = 0.002
aspect_ratio = 3.0
model = "rigid"
fraction = 0.8
"""
SVK = """
[[particles]]
shape = "ellipse"
length = 0.002
aspect_ratio = 2.0
model = "svk"
youngs_modulus = 3000.0
density = 1300.0
fraction = 0.2
"""
REST = """
[suspension]
count = 5
seed = 2
[time]
dt = 0.5
end = 1.0
[mesh]
size_near = 0.0003
""" + QUIET_OUTPUT


def suspension(periodic: bool, kind: str = "double_couette", svk: bool = False) -> str:
    """Five ellipses (one of them svk with ``svk``) in the channel 0.04 m x 0.02 m."""
    flow = COUETTE_CHANNEL.replace('"double_couette"', f'"{kind}"')
    if kind == "poiseuille":
        flow = flow.replace("wall_speed", "max_speed")
    return (flow + f"periodic = {'true' if periodic else 'false'}\n" + RIGID
            + (SVK if svk else "") + REST)


def both(case: case_mod.Case) -> dict[str, tuple[Simulation, fluid_loads.FluidLoads]]:
    """The first mesh's loads of ``case`` with each way of forming the resistance (the
    simulations are left open: close them)."""
    out = {}
    for how in ("solves", "schur"):
        sim = Simulation(replace(case, solver=replace(case.solver, rigid_resistance=how)),
                         MPI.COMM_WORLD)
        out[how] = (sim, sim.prepare())
    assert out["solves"][0].fluid.rigid_u is None
    assert out["schur"][0].fluid.rigid_u is not None
    return out


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(a).max())


@pytest.mark.parametrize("periodic,kind,svk", [
    (True, "double_couette", False),  # closed: LDL^T, the pressure pinned, Q^T K Q
    (True, "poiseuille", True),  # the pressure's jump and load; an svk particle
    (False, "poiseuille", False),  # an outlet: LU
])
def test_schur_complement_is_the_resistance(tmp_path: Path, periodic: bool, kind: str,
                                            svk: bool):
    """F0, A (F = F0 + A v) and every particle's nodal forces at the bodies' velocities
    agree to round-off, and A is dissipative (-A symmetric positive definite)."""
    case = load_case(tmp_path, suspension(periodic, kind, svk))
    runs = both(case)
    try:
        (sa, a), (sb, b) = runs["solves"], runs["schur"]
        assert len(sa.rigid_idx) == (4 if svk else 5)
        assert a.F0 is not None and b.F0 is not None and a.A is not None and b.A is not None
        print("F0", relative(a.F0, b.F0), "A", relative(a.A, b.A))
        # measured: 1e-15 (F0), 4e-15 (A), 5e-14 (forces)
        assert relative(a.F0, b.F0) < 1e-11
        assert relative(a.A, b.A) < 1e-11
        scale = max(np.abs(f).max() for f in a.forces)
        assert max(np.abs(f - g).max() for f, g in zip(a.forces, b.forces, strict=True)
                   ) < 1e-11 * scale
        assert np.linalg.eigvalsh(-0.5 * (b.A + b.A.T)).min() > 0
        if periodic:  # Lorentz reciprocity; the do-nothing outlet's form is not symmetric
            assert relative(b.A, b.A.T) < 1e-10
        # any other velocities of the bodies: the same Dirichlet solution
        rng = np.random.default_rng(0)
        v = rng.standard_normal(3 * len(sa.rigid_idx)) * 1e-4
        for sim in (sa, sb):
            sim.fluid.combine(np.concatenate([[1.0], v]))
        xa, xb = sa.fluid.x.x.array, sb.fluid.x.x.array
        assert relative(xa, xb) < 1e-11
    finally:
        for sim, _ in runs.values():
            sim.close()


@pytest.mark.parametrize("kind,svk", [("double_couette", False), ("poiseuille", True)])
def test_schur_run_matches_solves(tmp_path: Path, kind: str, svk: bool):
    """Two steps of the five bodies in the periodic channel, or of four and an svk
    ellipse (strong coupling: its Dirichlet solves inside the coupling iterations, the
    bodies at given velocities): the time series agree to solver tolerance."""
    case = load_case(tmp_path, suspension(True, kind, svk))
    series = {}
    for how in ("solves", "schur"):
        sim = Simulation(replace(case, solver=replace(case.solver, rigid_resistance=how)),
                         MPI.COMM_WORLD)
        rows: list[np.ndarray] = []

        def keep(rec, s, rows=rows):  # noqa: ANN001
            rows.append(np.array([[*r.center, r.angle, *r.velocity, *f]
                                  for r, f in zip(rec.rows, rec.force, strict=True)]))

        try:
            sim.run(keep)
        finally:
            sim.close()
        series[how] = np.array(rows)
    a, b = series["solves"], series["schur"]
    assert a.shape == b.shape == (3, 5, 9)
    moved = np.abs(a[-1, :, :3] - a[0, :, :3]).max()
    assert moved > 1e-5  # the bodies moved
    err = np.abs(a - b).max(axis=(0, 1)) / np.abs(a).max(axis=(0, 1))
    print("relative differences x, y, angle, vx, vy, omega, fx, fy, torque:", err)
    assert err.max() < 1e-9


def test_auto_picks_schur_from_four_bodies():
    flow = case_mod.from_dict({"particles": [{}]}).background_flow()
    solver = StokesSolver(MPI.COMM_WORLD, flow)
    try:
        assert [solver.uses_schur(n) for n in (0, 1, 3, 4, 50)] == [
            False, False, False, MPI.COMM_WORLD.size == 1, MPI.COMM_WORLD.size == 1]
        solver.rigid_resistance = "solves"
        assert not solver.uses_schur(50)
        solver.rigid_resistance = "schur"
        assert solver.uses_schur(1)
    finally:
        solver.close()
    with pytest.raises(ValueError, match="allowed: auto, solves, schur"):
        StokesSolver(MPI.COMM_WORLD, flow, rigid_resistance="schurr")


def test_bad_resistance_is_refused(tmp_path: Path):
    with pytest.raises(CaseError, match="rigid_resistance.*auto.*solves.*schur"):
        load_case(tmp_path, suspension(True) + '[solver]\nrigid_resistance = "lu"\n')
