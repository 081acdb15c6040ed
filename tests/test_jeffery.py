"""Jeffery's orbit with the rigid model (paper Table 4.1, unbounded case), and a circle."""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fsi.app.runner import run_case
from fsi.config import case as case_mod
from fsi.io import plots
from fsi.io.output import read_timeseries
from fsi.physics import theory

DEMO = Path(__file__).parents[1] / "demos" / "jeffery" / "coarse.toml"


def run(tmp_path: Path, overrides: list[str]) -> dict[str, np.ndarray]:
    case = case_mod.load(DEMO, ["output.fields=false", "output.figures=false", *overrides])
    summary = run_case(case, tmp_path, MPI.COMM_WORLD, progress=False)
    assert summary.stopped is None
    return read_timeseries(tmp_path / "timeseries.csv")


@pytest.mark.validate  # (long; test_demos runs the coarse Jeffery demo in make test)
def test_jeffery_half_turn_and_angle(tmp_path: Path):
    ts = run(tmp_path, [])
    r, shear = 3.0, 0.15
    exact = theory.jeffery_half_period(r, shear)
    got = plots.half_turn_time(ts["time"], ts["angle"])
    err = (got - exact) / exact
    dev = np.degrees(np.abs(ts["angle"] - theory.jeffery_angle(ts["time"], r, shear)).max())
    print(f"half-turn {got:.4f} s vs {exact:.4f} s ({100 * err:+.3f} %), max dev {dev:.3f} deg")
    assert abs(err) < 0.005
    assert dev < 1.0
    # clockwise in u = (shear y, 0), unwrapped past -pi
    assert ts["angle"][-1] < -np.pi


def test_circle_rotates_at_half_the_shear_rate(tmp_path: Path):
    """A circle (the coarse case's 9 mm ellipse at aspect ratio 1) turns at -G/2.
    Measured over t = 2 ... 10 s: mean angular velocity -1.5e-6 relative (size_near
    0.4 mm; -2.5e-7 at 0.2 mm, -1.0e-6 at 0.1 mm, +1.3e-6 at dt = 0.25 s: remeshing
    noise of the far mesh, -3.9e-9 with size_far halved), spread 3.3e-5 (2.2e-5 to
    4.1e-5 in those variants), the angle's slope -2.1e-6. A resistance 0.1 % off
    gives 1e-3."""
    ts = run(tmp_path, ["particles.0.aspect_ratio=1.0", "time.end=10.0"])
    late = ts["time"] >= 2.0
    omega = ts["angular_velocity"][late]
    expected = theory.circle_rate(0.15)
    rate = np.polyfit(ts["time"][late], ts["angle"][late], 1)[0]
    print("circle omega", omega.mean(), expected, "relative", omega.mean() / expected - 1,
          "spread", np.ptp(omega) / abs(expected), "slope", rate / expected - 1)
    assert omega.mean() == pytest.approx(expected, rel=1e-5)
    assert np.ptp(omega) < 1e-4 * abs(expected)
    # the angle grows at the same rate
    assert rate == pytest.approx(expected, rel=1e-5)
