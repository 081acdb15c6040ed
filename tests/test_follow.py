"""follow = true: an infinitely long Poiseuille channel at the cost of a short window."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from fsi.io.output import read_timeseries

from conftest import load_case, run_cli, run_to_end

CASE = textwrap.dedent("""
    # paper Table 4.6, case 1: square 0.5 mm released 5 mm off the axis
    [flow]
    kind = "poiseuille"
    viscosity = 17.0
    max_speed = 0.006
    [channel]
    length = 0.04
    height = 0.02
    follow = true
    [[particles]]
    shape = "square"
    length = 0.0005
    center = [0.0, 0.005]
    density = 26000.0
    [time]
    dt = 0.5
    end = 20.0
    [mesh]
    size_near = 0.00005
    size_far = 0.001
    refine_distance = 0.003
    [output]
    every = 0
    figures = false
    progress = false
""")


def run(tmp_path: Path, overrides: list[str]) -> dict[str, np.ndarray]:
    out = tmp_path / "_".join(o.replace("=", "") for o in overrides)
    return run_to_end(load_case(tmp_path, CASE, overrides), out)[1]


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_window_length_does_not_change_the_result(tmp_path: Path):
    short = run(tmp_path, ["channel.length=0.04"])
    long = run(tmp_path, ["channel.length=0.08"])
    travel = short["x"][-1] - short["x"][0]
    print("travel", travel, "dx", np.abs(short["x"] - long["x"]).max(),
          "dy", np.abs(short["y"] - long["y"]).max(),
          "dangle", np.abs(short["angle"] - long["angle"]).max())
    # the square travels ~9 cm, twice the short window
    assert travel > 2 * 0.04
    assert np.abs(short["x"] - long["x"]).max() < 1e-3 * travel
    assert np.abs(short["angle"] - long["angle"]).max() < 1e-3 * np.abs(long["angle"]).max()
    # no lateral migration in Stokes flow (paper §4.6): y only wobbles with the
    # rotation (measured ~0.5 % of the side), it does not drift
    assert np.abs(long["y"] - 0.005).max() < 1e-2 * 0.0005
    assert abs(long["y"][-1] - 0.005) < 1e-2 * 0.0005
    # the square's speed is the local flow speed, 6 (1 - 0.25) = 4.5 mm/s (to 1 %)
    speed = np.median(long["vx"][long["time"] > 2])
    assert abs(speed / 0.0045 - 1) < 0.01


def test_fixed_window_stops_cleanly_and_keeps_results(tmp_path: Path, capsys):
    rc, out, text = run_cli(tmp_path, CASE, capsys, "--set", "channel.follow=false")
    assert rc == 1
    assert "left the channel window" in text and "channel.follow = true" in text
    ts = read_timeseries(out / "timeseries.csv")
    assert len(ts["time"]) > 2 and ts["time"].max() < 20.0
