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


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_boundary_effect_notebook(tmp_path: Path):
    """The walls slow the ellipse: unbounded / bounded angular velocity > 1.2 (at the
    aligned start Jeffery's unbounded rate is G / (r^2 + 1) = 0.015 rad/s)."""
    nb, out = _run("boundary_effect", tmp_path)
    assert len(images(nb)) >= 2
    assert _number(r"unbounded / bounded = ([0-9.]+)", out) > 1.2


# The coarse runs' measured values (deterministic: the same mesh and steps every run),
# asserted to within a tolerance each, a fraction of a percent of the value
MEASURED = {
    "shape": (1.69745, 0.005),  # rectangle / ellipse mean angular velocity, 0-3 s
    "aspect_ratio": (8.30153, 0.005),  # aspect 3 / aspect 9 mean angular velocity, 0-3 s
    "density": (0.06862, 0.02),  # deg: 0-6 s max |angle(1300 x 1000) - angle(1300)|
    # x speed / u(r0) - 1 and mean angular velocity / (G(r0) / 2) - 1 over 0-0.6 s, r0 = 5, 7 mm
    "lateral_speed": ((-0.0011749, -0.0034996), 2e-4),
    "lateral_rate": ((-0.0021990, -0.0085054), 5e-4),
    "two_dy": (-1.93705e-4, 0.01),  # m: dy(3 s) - dy(0) of the side-by-side pair
    "two_rate": (1.186882, 0.005),  # particle 2 / the square alone, mean angular velocity
}


def near(name: str, value: float, index: int | None = None) -> None:
    """``value`` is MEASURED[name] to its tolerance (relative; absolute for a pair)."""
    expected, tol = MEASURED[name]
    if index is not None:
        assert abs(value - expected[index]) < tol, (name, index, value)  # type: ignore[index]
    else:
        assert abs(value / expected - 1) < tol, (name, value)  # type: ignore[operator]


def _rates(tmp_path: Path, study: str, key: str) -> dict[object, float]:
    """Each case's mean angular velocity (summary.csv, full precision) by ``key``."""
    rows = read_summary(tmp_path / study / "summary.csv")
    return {_key(r[key]): float(r["mean_angular_velocity"]) for r in rows}


def _key(v: object) -> object:
    """A varied value as a float when it is a number (summary.csv holds text)."""
    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return v


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_shape_notebook(tmp_path: Path):
    """The aligned rectangle turns faster than the aligned ellipse: the coarse run's
    mean angular velocities over 0-3 s in the ratio 1.697 (the full run's half-turn
    times: 1.249, docs/paper-reproduction.md)."""
    nb, out = _run("shape", tmp_path)
    w_e = _number(r"ellipse (-[0-9.e-]+), rectangle", out)
    w_r = _number(r"rectangle (-[0-9.e-]+) rad/s", out)
    assert w_r < w_e < 0
    rate = _rates(tmp_path, "shape-coarse", "particles.0.shape")
    ratio = rate["rectangle"] / rate["ellipse"]
    print(f"rectangle / ellipse mean angular velocity {ratio!r}")
    near("shape", ratio)


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_aspect_ratio_notebook(tmp_path: Path):
    """Aligned with the flow, the aspect-9 ellipse turns < half as fast as the aspect-3
    one (Jeffery: 10 times slower): over the coarse run's 0-3 s 8.30 times slower
    (the full run's half-turn times: 2.811)."""
    nb, out = _run("aspect_ratio", tmp_path)
    w3 = _number(r"ellipse 3: (-[0-9.e-]+)", out)
    w9 = _number(r"ellipse 9: (-[0-9.e-]+)", out)
    assert 0 > w9 > 0.5 * w3
    rate = _rates(tmp_path, "aspect_ratio-coarse", "particles.0.aspect_ratio")
    ratio = rate[3.0] / rate[9.0]
    print(f"aspect 3 / aspect 9 mean angular velocity {ratio!r}")
    near("aspect_ratio", ratio)


def test_density_notebook(tmp_path: Path):
    """Over the paper's 0-6 s the 1300 x 1000 rectangle's angle differs from the 1300
    one's by at most 0.0686 degrees (the full run, dt = 0.03 s and a finer mesh: 0.069),
    and at 6 s it turns as the 1300 one, within 2 %; the paper's explicit scheme at its
    dt = 0.03 s stops at 1300 kg/m^3 (3 m/R = 2e-4 s), the strong one does not."""
    nb, out = _run("density", tmp_path)
    w1 = _number(r"w\(1300\) = (-[0-9.e-]+)", out)
    w1000 = _number(r"w\(1300 x 1000\) = (-[0-9.e-]+)", out)
    assert abs(w1000 / w1 - 1) < 0.02
    rows = {r["case"]: r for r in read_summary(tmp_path / "density-svk-coarse" / "summary.csv")}
    assert rows["scheme=explicit,density=1300"]["status"] == "stopped"
    assert rows["scheme=strong,density=1300"]["status"] == "done"
    d = tmp_path / "density-coarse"
    ts = {float(r["particles.0.density"]): read_timeseries(d / "cases" / r["case"]
                                                           / "timeseries.csv")
          for r in read_summary(d / "summary.csv")}
    light, heavy = ts[1300.0], ts[1300000.0]
    assert light["time"][-1] == pytest.approx(6.0)
    dphi = float(np.degrees(np.abs(heavy["angle"] - light["angle"]).max()))
    print(f"0-6 s max |angle(1300 x 1000) - angle(1300)| {dphi!r} deg")
    near("density", dphi)


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_lateral_migration_notebook(tmp_path: Path):
    """No lateral migration: the square's max |y - y0| < 1 % of its side; it moves with
    the flow, at u(r0) - 0.12 % (r0 = 5 mm) and - 0.35 % (7 mm), and turns at half the
    local shear rate - 0.22 % and - 0.85 % (over the coarse run's 0.6 s)."""
    nb, out = _run("lateral_migration", tmp_path)
    rows = read_summary(tmp_path / "lateral_migration-coarse" / "summary.csv")
    assert len(rows) == 2
    assert max(float(r["max_lateral_drift"]) for r in rows) < 0.01 * 0.0005
    for r in rows:
        ts = read_timeseries(tmp_path / "lateral_migration-coarse" / "cases" / r["case"]
                             / "timeseries.csv")
        r0 = ts["y"][0]
        u = 0.006 * (1 - (r0 / 0.01) ** 2)  # Poiseuille, max_speed 6 mm/s, h = 10 mm
        g = 0.006 * 2 * r0 / 0.01 ** 2  # its shear rate -du/dy
        speed = (ts["x"][-1] - ts["x"][0]) / (ts["time"][-1] - ts["time"][0]) / u - 1
        rate = ts["angular_velocity"][1:].mean() / (g / 2) - 1
        print(f"r0 {r0:g}: x speed / u(r0) - 1 {speed!r}, angular velocity / (G / 2) - 1 "
              f"{rate!r}, max drift {r['max_lateral_drift']}")
        i = [0.005, 0.007].index(round(float(r0), 6))
        near("lateral_speed", speed, i)
        near("lateral_rate", rate, i)


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_two_particles_notebook(tmp_path: Path):
    """Point symmetry of the two squares in double Couette flow: y1 + y2 stays at its
    initial 0 to 1e-3 of the side over the run (the notebook asserts it too); side by
    side they close in, dy -0.194 mm over the first 3 s, and the upper one turns 1.187
    times as fast as the square alone."""
    nb, out = _run("two_particles", tmp_path)
    d = tmp_path / "two_particles-coarse" / "cases"
    (case,) = list(d.iterdir())
    ts = read_timeseries(case / "timeseries.csv")
    y1, y2 = ts["y"][ts["particle"] == 0], ts["y"][ts["particle"] == 1]
    assert len(y1) == len(y2) == 4
    assert np.abs(y1 + y2).max() < 1e-3 * 0.003
    assert abs((y2 - y1)[-1] - 0.005) > 1e-6  # they did interact (dy moved)
    x1, x2 = ts["x"][ts["particle"] == 0], ts["x"][ts["particle"] == 1]
    w2 = ts["angular_velocity"][ts["particle"] == 1]
    single = tmp_path / "two_particles-single-coarse" / "cases"
    (one,) = list(single.iterdir())
    alone = read_timeseries(one / "timeseries.csv")
    ratio = w2[1:].mean() / alone["angular_velocity"][1:].mean()
    print("dy(3 s) - dy(0)", repr((y2 - y1)[-1] - 0.005), "dx", x2 - x1,
          "particle 2 / alone angular velocity", repr(ratio))
    near("two_dy", (y2 - y1)[-1] - (y2 - y1)[0])
    near("two_rate", ratio)
