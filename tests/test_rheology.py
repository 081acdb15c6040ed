"""rheology.csv of the periodic double Couette channel: the intrinsic viscosity of
rigid disks in 2D, [eta] = (eta_r - 1) / phi = 2 (Brady's (n + 2) / 2 in n = 2
dimensions), from single disks at two confinements a / h extrapolated to none; the
walls' and the stresslets' viscosities agreeing; and the batch means."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fsi.io.statistics import averages
from fsi.io.timeseries import read_timeseries
from fsi.simulation.rheology import orientation, stresslet

from conftest import QUIET_OUTPUT, load_case, run_to_end

# a 2 mm disk in a periodic channel of height H and length 2 H, shear rate 0.15 1/s
DISK = """
[flow]
kind = "double_couette"
viscosity = 17.0
wall_speed = WALL
[channel]
length = LENGTH
height = HEIGHT
periodic = true
[[particles]]
shape = "ellipse"
length = 0.002
aspect_ratio = 1.0
center = [0.0, Y]
model = "rigid"
[time]
dt = 1.0
end = 2.0
""" + QUIET_OUTPUT


def disk_viscosity(tmp_path: Path, height: float, y: float = 0.0) -> dict[str, np.ndarray]:
    text = (DISK.replace("WALL", repr(0.075 * height)).replace("LENGTH", repr(2 * height))
            .replace("HEIGHT", repr(height)).replace("Y", repr(y)))
    out = tmp_path / f"h{height}-y{y}"
    run_to_end(load_case(tmp_path, text), out)
    return read_timeseries(out / "rheology.csv")


def intrinsic(r: dict[str, np.ndarray], height: float, column: str) -> float:
    phi = np.pi * 0.001**2 / (height * 2 * height)
    return float((r[column][-1] - 1.0) / phi)


@pytest.mark.parametrize("y_over_h", [0.0, 0.25], ids=["centre", "off-centre"])
def test_intrinsic_viscosity_of_disks_is_two(tmp_path: Path, y_over_h: float):
    """a / h = 0.1, 0.05 (H = 0.02, 0.04 m, L = 2 H): [eta] 2.0397, 2.0102 at the
    centre line, 2.0477, 2.0122 at y = h/4 (2.1617 at a / h = 0.2 and 2.0029 at 0.025
    on the centre line: the excess falls 4 x per halving, O((a/h)^2)); extrapolated
    with order 2: 2.0004 and 2.0004. The stresslets give the same to 1e-5."""
    values = []
    for height in (0.02, 0.04):
        r = disk_viscosity(tmp_path, height, y_over_h * 0.5 * height)
        eta = intrinsic(r, height, "relative_viscosity")
        assert intrinsic(r, height, "relative_viscosity_stresslet") == pytest.approx(
            eta, abs=1e-4)
        # momentum balance: the walls feel the same stress (2e-6 apart: the force on the
        # particle, m a, is not quite zero)
        assert abs(r["relative_viscosity_top"][-1] - r["relative_viscosity_bottom"][-1]) < 1e-5
        assert abs(r["normal_stress_difference"][-1]) < 1e-6  # a disk has no N1
        values.append(eta)
    excess = (values[0] - 2.0) / (values[1] - 2.0)
    assert 3.5 < excess < 4.5, values
    extrapolated = values[1] + (values[1] - values[0]) / 3.0
    assert extrapolated == pytest.approx(2.0, abs=2e-3), values


def test_stresslet_of_a_rigid_rotation_and_of_a_uniform_pressure():
    """A rigidly moving loop's velocity adds nothing; a uniform pressure p on a loop of
    area A gives S = -p A I (the nodal forces -p g_i); a pure strain-rate field inside
    a deformable particle's boundary gives -2 mu e A."""
    from fsi.fluid.interface import loop_normals

    t = np.linspace(0.0, 2 * np.pi, 129)[:-1]
    loop = np.column_stack([0.002 * np.cos(t), 0.001 * np.sin(t)])
    area = np.pi * 0.002 * 0.001
    rigid = np.column_stack([-0.3 * loop[:, 1] + 1e-3, 0.3 * loop[:, 0]])
    zero = np.zeros_like(loop)
    assert np.abs(stresslet(loop, zero, np.zeros(2), rigid, 17.0)).max() < 1e-15
    S = stresslet(loop, -5.0 * loop_normals(loop), np.zeros(2), zero, 17.0)
    np.testing.assert_allclose(S, -5.0 * area * np.eye(2), rtol=1e-4, atol=1e-12)
    e = np.array([[0.0, 0.1], [0.1, 0.0]])
    S = stresslet(loop, zero, np.zeros(2), loop @ e.T, 2.0)
    np.testing.assert_allclose(S, -2 * 2.0 * e * area, rtol=1e-4, atol=1e-12)


def test_orientation_and_batch_means():
    assert orientation([0.0, np.pi / 2]) == pytest.approx(np.diag([0.5, 0.5]))
    assert orientation([np.pi / 4])[0, 1] == pytest.approx(0.5)
    rng = np.random.default_rng(0)
    strain = np.linspace(0.0, 50.0, 2001)
    values = 1.2 + 0.5 * np.exp(-strain) + 0.01 * rng.standard_normal(len(strain))
    avg = averages(strain, values)
    assert avg.since == pytest.approx(10.0)
    assert avg.mean == pytest.approx(1.2, abs=3 * avg.error)
    # white noise: the batch means' error is sigma / sqrt(samples)
    assert avg.error == pytest.approx(0.01 / np.sqrt(1601), rel=0.6)


@pytest.mark.validate  # (10 s: make test < 10 minutes; the suspension demo checks it too)
def test_walls_equal_stresslets_plus_contacts_in_a_collision(tmp_path: Path):
    """Two 4 mm disks colliding in the periodic channel (the bounded collision of
    tests/test_contact.py made periodic): while the repulsive force holds them, their
    net hydrodynamic force and torque carry the contacts' share of the stress
    (up to 0.063 of mu G), and the walls' viscosity equals stresslets + contacts to
    round-off (the discrete momentum equations under the shear test function (y, 0)),
    to 9.5e-10 here."""
    from test_contact import couette

    text = couette(tmp_path, "repulsive", 0.004, 0.001, 40.0).replace(
        "height = 0.02\n", "height = 0.02\nperiodic = true\n")
    assert "periodic = true" in text
    out = tmp_path / "out"
    run_to_end(load_case(tmp_path, text), out)
    r = read_timeseries(out / "rheology.csv")
    later = r["time"] > 0.0  # at t = 0 the disks are held still
    balance = (r["relative_viscosity"] - r["relative_viscosity_stresslet"]
               - r["relative_viscosity_contact"])[later]
    touching = r["contacts"][later] > 0
    assert touching.any()
    share = np.abs(r["relative_viscosity_contact"][later])
    print("contact share max", share.max(), "balance", np.abs(balance).max())
    assert share[touching].max() > 1e-3
    assert np.abs(balance).max() < 1e-8
    assert np.all(r["min_gap"][later] > 0.0)
