"""The paper-section-4 demo studies (docs/paper-reproduction.md): every study file
expands and validates, and each demo notebook runs top to bottom in its coarse version
(tests/notebooks.py sets FSI_DEMO_COARSE=1), asserting one physical number from its
results. The full runs and their numbers are in docs/paper-reproduction.md."""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest
from notebooks import execute_notebook, images, text

from fsi.app.study import expand, load_study, read_summary, read_timeseries

DEMOS = Path(__file__).parents[1] / "demos"
PAPER = ("boundary_effect", "shape", "aspect_ratio", "density", "lateral_migration",
         "two_particles")
STUDIES = sorted(p for d in PAPER for p in (DEMOS / d).glob("study*.toml"))


def test_there_is_a_study_per_section():
    assert {p.parent.name for p in STUDIES} == set(PAPER)


@pytest.mark.parametrize("path", STUDIES, ids=[f"{p.parent.name}/{p.name}" for p in STUDIES])
def test_paper_study_expands(path: Path):
    """Every case of every paper study builds and validates (fsi.app.study.expand)."""
    cases = expand(load_study(path))
    assert len(cases) >= 2
    assert len({c.name for c in cases}) == len(cases)


def _run(name: str, tmp_path: Path):
    t0 = time.perf_counter()
    nb = execute_notebook(DEMOS / name / f"{name}.py", output_dir=tmp_path,
                          save=tmp_path / f"{name}.ipynb")
    print(f"{name} notebook: {time.perf_counter() - t0:.1f} s")
    return nb, text(nb)


def _number(pattern: str, out: str) -> float:
    m = re.search(pattern, out)
    assert m, f"{pattern!r} not in the notebook's output:\n{out}"
    return float(m.group(1))


def test_boundary_effect_notebook(tmp_path: Path):
    """The walls slow the ellipse: unbounded / bounded angular velocity > 1.2 (at the
    aligned start Jeffery's unbounded rate is G / (r^2 + 1) = 0.015 rad/s)."""
    nb, out = _run("boundary_effect", tmp_path)
    assert len(images(nb)) >= 2
    assert _number(r"unbounded / bounded = ([0-9.]+)", out) > 1.2


def test_shape_notebook(tmp_path: Path):
    """The aligned rectangle turns faster than the aligned ellipse."""
    nb, out = _run("shape", tmp_path)
    w_e = _number(r"ellipse (-[0-9.e-]+), rectangle", out)
    w_r = _number(r"rectangle (-[0-9.e-]+) rad/s", out)
    assert w_r < w_e < 0


def test_aspect_ratio_notebook(tmp_path: Path):
    """Aligned with the flow, the aspect-9 ellipse turns < half as fast as the aspect-3
    one (Jeffery: 10 times slower)."""
    nb, out = _run("aspect_ratio", tmp_path)
    w3 = _number(r"ellipse 3: (-[0-9.e-]+)", out)
    w9 = _number(r"ellipse 9: (-[0-9.e-]+)", out)
    assert 0 > w9 > 0.5 * w3


def test_density_notebook(tmp_path: Path):
    """Once relaxed (t = 0.3 s, > 4 m/R) the 1300 x 1000 rectangle turns as the
    1300 one, within 2 %; the paper's explicit scheme at its dt = 0.03 s stops at
    1300 kg/m^3 (3 m/R = 2e-4 s), the strong one does not."""
    nb, out = _run("density", tmp_path)
    w1 = _number(r"w\(1300\) = (-[0-9.e-]+)", out)
    w1000 = _number(r"w\(1300 x 1000\) = (-[0-9.e-]+)", out)
    assert abs(w1000 / w1 - 1) < 0.02
    rows = {r["case"]: r for r in read_summary(tmp_path / "density-svk-coarse" / "summary.csv")}
    assert rows["scheme=explicit,density=1300"]["status"] == "stopped"
    assert rows["scheme=strong,density=1300"]["status"] == "done"


def test_lateral_migration_notebook(tmp_path: Path):
    """No lateral migration: the square's max |y - y0| < 1 % of its side."""
    nb, out = _run("lateral_migration", tmp_path)
    rows = read_summary(tmp_path / "lateral_migration-coarse" / "summary.csv")
    assert len(rows) == 2
    assert max(float(r["max_lateral_drift"]) for r in rows) < 0.01 * 0.0005


def test_two_particles_notebook(tmp_path: Path):
    """Point symmetry of the two squares in double Couette flow: y1 + y2 stays at its
    initial 0 to 1e-3 of the side over the run (the notebook asserts it too)."""
    nb, out = _run("two_particles", tmp_path)
    d = tmp_path / "two_particles-coarse" / "cases"
    (case,) = list(d.iterdir())
    ts = read_timeseries(case / "timeseries.csv")
    y1, y2 = ts["y"][ts["particle"] == 0], ts["y"][ts["particle"] == 1]
    assert len(y1) == len(y2) == 4
    assert np.abs(y1 + y2).max() < 1e-3 * 0.003
    assert abs((y2 - y1)[-1] - 0.005) > 1e-6  # they did interact (dy moved)
