"""Demo notebooks (jupytext .py files) executed as notebooks, coarse (tests/notebooks.py)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from notebooks import execute_notebook, images, text

from fsi.app.study import read_summary
from fsi.config.case import load

DEMOS = Path(__file__).parents[1] / "demos"
CIRCLE = -0.023684  # the coarse study's circle: mean angular velocity / (-G/2) - 1


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_study_example_notebook(tmp_path: Path):
    """The 2-case study runs from the notebook, its pyvista snapshot and figure are
    kept as images, its rotation-rate check (asserted in the notebook) passes, and the
    circle turns at its measured rate, -G/2 (1 - 0.02368), to 1e-3."""
    t0 = time.perf_counter()
    nb = execute_notebook(DEMOS / "study_example" / "study_example.py", output_dir=tmp_path,
                          save=tmp_path / "study_example.ipynb")
    print(f"notebook: {time.perf_counter() - t0:.1f} s")
    assert len(images(nb)) >= 2  # the pyvista snapshot (static backend) and angle.png
    out = text(nb)
    assert "circle -0.0" in out and "ellipse -0.0" in out
    rows = read_summary(tmp_path / "study_example-coarse" / "summary.csv")
    rate = {float(r["particles.0.aspect_ratio"]): float(r["mean_angular_velocity"])
            for r in rows}
    half = -load(DEMOS / "study_example" / "case.toml").shear_rate / 2
    print(f"circle {rate[1.0]!r} rad/s, relative to -G/2 {rate[1.0] / half - 1!r}; "
          f"ellipse {rate[2.0]!r}")
    # the walls (2h = 5 particle lengths) slow the circle by 2.37 % (three 0.5 s steps)
    assert abs((rate[1.0] / half - 1) - CIRCLE) < 1e-3
    assert "| aspect_ratio=1 | done | 3 |" in out
    summary = tmp_path / "study_example-coarse" / "summary.csv"
    assert summary.read_text().count(",done,") == 2


def test_driven_run_notebook(tmp_path: Path):
    """fsi.Simulation driven in pieces from a notebook: the wall speed doubled between two
    run() calls doubles the turn over the next step (2.01x; the notebook asserts 2 +-
    0.03), a live figure and the fluid's pyvista scene are shown as images."""
    t0 = time.perf_counter()
    nb = execute_notebook(DEMOS / "jeffery" / "driven.py", output_dir=tmp_path)
    print(f"notebook: {time.perf_counter() - t0:.1f} s")
    out = text(nb)
    assert "turn over the step x 2.0" in out, out
    assert len(images(nb)) >= 2  # the live figure and the fluid's scene
