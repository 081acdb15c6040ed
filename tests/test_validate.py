"""Long validations (make validate): the paper's resolution, the unbounded svk case."""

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

DEMO = Path(__file__).parents[1] / "demos" / "jeffery"


def half_turn(tmp_path: Path, case_file: Path, overrides: list[str]) -> tuple[float, dict]:
    case = case_mod.load(case_file, ["output.fields=false", "output.figures=false",
                                     "output.progress=false", *overrides])
    summary = run_case(case, tmp_path, MPI.COMM_WORLD, progress=False)
    assert summary.stopped is None
    ts = read_timeseries(tmp_path / "timeseries.csv")
    return plots.half_turn_time(ts["time"], ts["angle"]), {"ts": ts, "summary": summary}


@pytest.mark.validate
def test_jeffery_fine(tmp_path: Path):
    """demos/jeffery/case.toml (size_near 0.2 mm, size_far 10 mm) at dt = 0.1 s."""
    got, info = half_turn(tmp_path, DEMO / "case.toml", ["time.dt=0.1"])
    ts = info["ts"]
    exact = theory.jeffery_half_period(3.0, 0.15)
    dev = np.degrees(np.abs(ts["angle"] - theory.jeffery_angle(ts["time"], 3.0, 0.15)).max())
    print(f"fine Jeffery: half turn {got:.4f} s vs {exact:.4f} s "
          f"({100 * (got / exact - 1):+.3f} %), max deviation {dev:.3f} deg")
    assert abs(got / exact - 1) < 0.005
    assert dev < 1.0


@pytest.mark.validate
def test_svk_explicit_matches_rigid_unbounded(tmp_path: Path):
    """Unbounded case, density 1300 x 1e4 (explicit scheme stable at dt = 0.25 s):
    svk and rigid half-turn times agree within 1 %."""
    common = ["particles.0.density=1.3e7", "time.dt=0.25", "time.end=80.0",
              "mesh.solid_size=0.0004"]
    t_svk, info = half_turn(tmp_path / "svk", DEMO / "coarse.toml",
                            [*common, "particles.0.model=svk", "coupling.scheme=explicit"])
    assert info["summary"].dt_stable > 0.25
    t_rigid, _ = half_turn(tmp_path / "rigid", DEMO / "coarse.toml", common)
    print(f"unbounded heavy ellipse: svk {t_svk:.4f} s, rigid {t_rigid:.4f} s, "
          f"difference {100 * (t_svk / t_rigid - 1):+.3f} %, "
          f"stable dt {info['summary'].dt_stable:.3f} s")
    assert abs(t_svk / t_rigid - 1) < 0.01


@pytest.mark.validate
@pytest.mark.parametrize("dt", [0.5, 0.25])
def test_strong_svk_rigid_limit_unbounded(tmp_path: Path, dt: float):
    """An svk ellipse, E = 37 GPa, density 1300, strongly coupled, in the unbounded case
    turns by pi within 0.05 % of the rigid model's time (same interface vertices;
    measured -0.036 % and -0.009 %)."""
    common = [f"time.dt={dt}", "time.end=72.0", "mesh.solid_size=0.0004"]
    t_svk, info = half_turn(tmp_path / "svk", DEMO / "coarse.toml",
                            [*common, "particles.0.model=svk", "coupling.scheme=strong"])
    t_rigid, _ = half_turn(tmp_path / "rigid", DEMO / "coarse.toml", common)
    exact = theory.jeffery_half_period(3.0, 0.15)
    print(f"dt {dt}: svk strong {t_svk:.4f} s, rigid {t_rigid:.4f} s "
          f"({100 * (t_svk / t_rigid - 1):+.3f} %), Jeffery {exact:.4f} s")
    assert abs(t_svk / t_rigid - 1) < 0.0005


@pytest.mark.validate
def test_held_out_ellipses_with_the_automatic_mesh(tmp_path: Path):
    """The cases not used to choose fsi/config/mesh_sizes.py, at dt = 0.5 s: aspect ratio 2 from
    30 degrees in the 1.44 m channel against Jeffery, and the bounded 2h = 0.02 m channel
    against dt = 0.025 s on the same mesh (docs/performance.md: +0.037 %, +0.049 %)."""
    from fsi.io.timeseries import half_turn_time

    def turn(name: str, sets: list[str]) -> float:
        _, info = half_turn(tmp_path / f"{name}-{len(sets)}", DEMO / name, sets)
        ts = info["ts"]
        return half_turn_time(ts["time"], ts["angle"], ts["angular_velocity"])

    r2 = turn("held_out_r2.toml", []) / theory.jeffery_half_period(2.0, 0.15) - 1
    bounded = turn("bounded.toml", []) / turn("bounded.toml", ["time.dt=0.025"]) - 1
    print(f"aspect ratio 2: {100 * r2:+.3f} %; bounded: {100 * bounded:+.3f} %")
    assert abs(r2) < 0.002
    assert abs(bounded) < 0.002
