"""New particle models are one file each (demos/custom_particle): a rotor with a
prescribed angular velocity and a 2D squirmer, run through the ordinary Simulation,
checked against exact Stokes results. Also: forces scale with mu and velocity."""

from __future__ import annotations

import importlib.util
import sys
import textwrap
from pathlib import Path
from types import ModuleType

from mpi4py import MPI

import numpy as np
import pytest

from fsi.config import case as case_mod
from fsi.particles.deformable import n_boundary
from fsi.particles.protocols import Particle
from fsi.simulation.simulation import Simulation

DEMO = Path(__file__).parents[1] / "demos" / "custom_particle"
A = 1e-3  # circle radius [m]


def module(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"fsi_demo_{name}", DEMO / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def quiescent(tmp_path: Path, height: float, mu: float = 17.0) -> case_mod.Case:
    """A 2 mm circle at the centre of a still channel of the given height."""
    f = tmp_path / "case.toml"
    f.write_text(textwrap.dedent(f"""
        [flow]
        kind = "double_couette"
        viscosity = {mu}
        wall_speed = 0.0
        [channel]
        length = {2 * height}
        height = {height}
        [[particles]]
        shape = "ellipse"
        length = {2 * A}
        aspect_ratio = 1.0
        angle = 30.0
        [time]
        dt = 1.0
        end = 3.0
        [mesh]
        size_near = 1e-4
        size_far = {height / 20}
        refine_distance = {height / 4}
        [output]
        every = 0
        figures = false
        progress = false
    """))
    return case_mod.load(f)


def run(case: case_mod.Case, particle: Particle) -> list:
    sim = Simulation(case, MPI.COMM_WORLD, particles=[particle])
    rows: list = []
    try:
        sim.run(lambda rec, s: rows.append((rec.time, rec.center[0], rec.angle[0],
                                            rec.velocity[0], rec.force[0])))
    finally:
        sim.close()
    return rows


def placed(case: case_mod.Case) -> tuple:
    shape = case.particles[0].shape_object()
    n = n_boundary(shape.perimeter(), case.mesh.size_near)
    return shape, 1300.0, n, np.array([0.0, 0.0, np.radians(30.0)])


def rotor_torque_excess(tmp_path: Path, height: float, omega: float = 0.01,
                        mu: float = 17.0) -> tuple[float, list]:
    Rotor = module("rotor").Rotor
    case = quiescent(tmp_path, height, mu)
    rows = run(case, Rotor(*placed(case), omega=omega))
    exact = -4.0 * np.pi * mu * A**2 * omega  # torque of a rotlet in unbounded fluid
    return rows[0][4][2] / exact - 1.0, rows


def test_rotor_torque_is_the_rotlets(tmp_path: Path):
    """A circle turned at Omega in still fluid takes the torque -4 pi mu a^2 Omega
    (unbounded); the walls add O((a/h)^2): measured +0.196 % at h = 20 a and +0.051 %
    at h = 40 a. The centre stays, the angle is Omega t exactly (prescribed)."""
    near, rows = rotor_torque_excess(tmp_path, 0.04)
    far, _ = rotor_torque_excess(tmp_path, 0.08)
    print("torque excess", near, far)
    assert 0.0 < near < 0.003
    assert 0.0 < far < near / 3.0  # the confinement term falls like (a/h)^2
    for t, c, angle, v, _ in rows:
        assert np.abs(c).max() < 1e-9 * A  # force-free, symmetric: stays put
        assert v[2] == 0.01
        assert angle == pytest.approx(np.radians(30.0) + 0.01 * t, abs=1e-14)


def test_forces_scale_with_viscosity_and_velocity(tmp_path: Path):
    """Stokes flow is linear in mu and in the boundary velocity: twice the viscosity and
    three times the rate give six times the torque, on the same mesh (t = 0); measured
    to 2e-14. (This is the rigid-mode path, walls still; the imposed flow's, walls and
    outlet pressure, is tests/test_fluid.py::test_forces_scale_with_viscosity_and_flow_speed.)"""
    _, base = rotor_torque_excess(tmp_path, 0.04, omega=0.01, mu=17.0)
    _, scaled = rotor_torque_excess(tmp_path, 0.04, omega=0.03, mu=34.0)
    t0, t1 = base[0][4], scaled[0][4]
    print("torque", t0[2], t1[2])
    assert t1[2] == pytest.approx(6.0 * t0[2], rel=1e-10)
    assert abs(t0[2]) > 1e-7


def squirmer_speed(tmp_path: Path, height: float) -> np.ndarray:
    Squirmer = module("squirmer").Squirmer
    case = quiescent(tmp_path, height)
    b1 = 1e-5
    rows = run(case, Squirmer(*placed(case), b1=b1))
    return rows[-1][3] / (0.5 * b1)


def test_squirmer_swims_at_half_b1(tmp_path: Path):
    """A 2D squirmer (slip B1 sin(theta)) swims at B1/2 along its axis when unbounded
    (Blake 1971); the walls slow it by O((a/h)^2): measured -0.39 % at h = 20 a and
    -0.10 % at h = 40 a."""
    near = squirmer_speed(tmp_path, 0.04)
    far = squirmer_speed(tmp_path, 0.08)
    print("U / (B1/2)", near, far)
    for v, tol in ((near, 0.006), (far, 0.0015)):
        speed = np.hypot(v[0], v[1])
        assert abs(speed - 1.0) < tol
        assert np.degrees(np.arctan2(v[1], v[0])) == pytest.approx(30.0, abs=0.1)
    assert 1.0 - np.hypot(*far[:2]) < (1.0 - np.hypot(*near[:2])) / 3.0


def test_squirmer_slip_is_kept_by_the_schur_complement(tmp_path: Path):
    """A body's own surface velocity rides on its Dirichlet data with its velocities
    the unknowns (solver.rigid_resistance = "schur", fsi.fluid.rigid_unknowns): the
    squirmer swims as with one solve per mode, to round-off."""
    from dataclasses import replace

    Squirmer = module("squirmer").Squirmer
    out = {}
    for how in ("solves", "schur"):
        case = quiescent(tmp_path, 0.04)
        case = replace(case, solver=replace(case.solver, rigid_resistance=how))
        out[how] = np.array([r[3] for r in run(case, Squirmer(*placed(case), b1=1e-5))])
    a, b = out["solves"], out["schur"]
    print("velocities, solves against schur:", np.abs(a - b).max(), np.abs(a).max())
    assert np.abs(a[-1, :2]).max() > 1e-6  # it swims
    assert np.abs(a - b).max() < 1e-10 * np.abs(a).max()
