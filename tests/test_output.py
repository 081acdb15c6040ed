"""Results directory: case as run, time series, ParaView index, figures, fsi plot."""

from __future__ import annotations

import re
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest

import geometries
from fsi.app.cli import main
from fsi.config.case import load
from fsi.io.output import COLUMNS, read_header, read_timeseries
from fsi.simulation.simulation import with_solver_defaults

from conftest import run_cli

CASE = textwrap.dedent("""
    [flow]
    kind = "double_couette"
    viscosity = 17.0
    wall_speed = 0.0015
    [channel]
    length = 0.03
    height = 0.02
    [[particles]]
    shape = "rectangle"
    length = 0.006
    aspect_ratio = 3.0
    angle = 45.0
    model = "svk"
    density = 1.3e7
    [time]
    dt = 0.5
    end = 2.0
    [mesh]
    size_near = 0.0005
    size_far = 0.002
    refine_distance = 0.01
    [output]
    every = 2
""")


def test_results_directory(tmp_path: Path, capsys):
    rc, out, printed = run_cli(tmp_path, CASE, capsys)
    assert rc == 0
    # a strong run says its split and the rigid-mode inertia time (no stable-step estimate)
    assert "strong coupling, split 'load' (rigid-mode inertia time m/R" in printed
    run = tomllib.loads((out / "case.toml").read_text())
    assert run["particles"][0]["poisson_ratio"] == 0.3  # defaults filled in
    assert {"fsi", "dolfinx", "petsc", "gmsh"} <= set(read_header(out / "case.toml")["versions"])
    # the case as run is a case: it loads back to the case that ran (with the solvers'
    # default PETSc options written out)
    ran = with_solver_defaults(load(tmp_path / "case.toml"))
    assert load(out / "case.toml").to_dict() == ran.to_dict()
    assert run["solver"]["stokes"]["pc_factor_mat_solver_type"] == "mumps"
    ts = read_timeseries(out / "timeseries.csv")
    assert list(ts) == COLUMNS
    assert np.allclose(ts["time"], [0.0, 0.5, 1.0, 1.5, 2.0])
    assert np.all(ts["angle"] < np.radians(45.0))  # clockwise
    # ParaView index: one entry per output step, every file present
    index = (out / "fields" / "fluid.pvd").read_text()
    files = re.findall(r'file="([^"]+)"', index)
    times = [float(t) for t in re.findall(r'timestep="([^"]+)"', index)]
    assert times == [0.0, 1.0, 2.0]
    assert all((out / "fields" / name).is_file() for name in files)
    assert (out / "fields" / "solid_0.pvd").is_file()
    # the written fields are the solution: wall nodes carry the wall speeds
    import pyvista as pv

    grid = pv.read(out / "fields" / files[-1])
    y = grid.points[:, 1]
    vx = grid.point_data["velocity"][:, 0]
    top, bottom = np.isclose(y, 0.01), np.isclose(y, -0.01)
    assert top.sum() > 10 and bottom.sum() > 10
    assert np.allclose(vx[top], 0.0015) and np.allclose(vx[bottom], -0.0015)
    pres = grid.point_data["pressure"]
    assert np.isfinite(pres).all() and np.ptp(pres) > 0
    # the pressure is fixed to 0 at the corner (outlet, bottom wall)
    corner = np.argmin(np.linalg.norm(grid.points[:, :2] - [0.015, -0.01], axis=1))
    assert abs(pres[corner]) < 1e-12 * np.abs(pres).max()
    figs = {p.name for p in (out / "figures").glob("*.png")}
    assert {"angle.png", "angular_velocity.png", "trajectory.png", "pressure.png"} <= figs
    # fsi plot redraws from the saved results
    for p in (out / "figures").glob("*.png"):
        p.unlink()
    assert main(["plot", str(out)]) == 0
    assert {p.name for p in (out / "figures").glob("*.png")} == figs
    assert main(["plot", str(tmp_path / "nothing")]) == 2


def test_shapes_catalogue():
    shapes = geometries.catalogue()
    assert {"ellipse", "rectangle", "square"} <= set(shapes)
    e = geometries.make("ellipse", 0.009, 3.0)
    a, b = 0.0045, 0.0015
    assert abs(e.area() / (np.pi * a * b) - 1) < 1e-6
    assert abs(e.polar_moment() / (np.pi * a * b * (a * a + b * b) / 4) - 1) < 1e-6
    r = geometries.make("rectangle", 0.009, 3.0)
    assert abs(r.polar_moment() / (0.009 * 0.003 * (0.009**2 + 0.003**2) / 12) - 1) < 1e-12
    v, m = r.sample(48)
    # corners are vertices, midpoints are on the outline half-way along each edge
    for corner in ([0.0045, 0.0015], [-0.0045, 0.0015], [-0.0045, -0.0015], [0.0045, -0.0015]):
        assert np.min(np.linalg.norm(v - corner, axis=1)) < 1e-15
    chord = 0.5 * (v + np.roll(v, -1, axis=0))
    assert np.allclose(m, chord, atol=1e-15)


def test_stop_after_turn(tmp_path: Path, capsys):
    """time.stop_after_turn ends the run normally once particle 0 has turned that far."""
    text = CASE.replace('model = "svk"\ndensity = 1.3e7', 'model = "rigid"').replace(
        "end = 2.0", "end = 200.0\nstop_after_turn = 20.0")
    assert "stop_after_turn" in text and 'model = "rigid"' in text
    rc, out, printed = run_cli(tmp_path, text, capsys)
    assert rc == 0
    assert "done: particle 0 has turned by" in printed
    ts = read_timeseries(out / "timeseries.csv")
    turned = np.degrees(ts["angle"][-1] - ts["angle"][0])
    before = np.degrees(ts["angle"][-2] - ts["angle"][0])
    print("turned", turned, "one step before", before, "at t =", ts["time"][-1])
    assert abs(turned) >= 20.0 > abs(before)
    assert ts["time"][-1] < 200.0


def test_older_time_series_gains_the_new_columns(tmp_path: Path):
    """Resuming results of an older fsi (no `dt` column): the header gains the new
    columns and the old rows nan in them, so resumed rows line up; a time series that
    is not fsi's is refused."""
    from fsi.io.output import _upgrade_columns

    ts = tmp_path / "timeseries.csv"
    old = COLUMNS[:-1]
    ts.write_text(",".join(old) + "\r\n" + ",".join(["1"] * len(old)) + "\r\n")
    _upgrade_columns(ts)
    lines = ts.read_text().splitlines()
    assert lines[0].split(",") == COLUMNS
    assert lines[1].split(",") == ["1"] * len(old) + ["nan"]
    _upgrade_columns(ts)  # already current: unchanged
    assert ts.read_text().splitlines() == lines
    ts.write_text("time,x,y\r\n0,1,2\r\n")
    with pytest.raises(ValueError, match="not fsi's"):
        _upgrade_columns(ts)
