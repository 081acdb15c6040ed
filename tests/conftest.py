"""Shared fixtures and helpers: ``from conftest import ...`` (pytest puts tests/ on
sys.path). Import mpi4py.MPI before dolfinx everywhere."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path
from typing import TYPE_CHECKING

os.environ.setdefault("OMP_NUM_THREADS", "1")

from mpi4py import MPI  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

if TYPE_CHECKING:
    from fsi.app.runner import RunSummary
    from fsi.config.case import Case

DEMOS = Path(__file__).parents[1] / "demos"

# double Couette flow (shear rate 0.15 1/s) in the bounded channel 0.04 m x 0.02 m
COUETTE_CHANNEL = """
[flow]
kind = "double_couette"
viscosity = 17.0
wall_speed = 0.0015
[channel]
length = 0.04
height = 0.02
"""

# two particles (the second rigid) in Couette or Poiseuille flow (KIND), the window
# following them, fields every 4 steps: 9 time levels (tests/test_mpi.py,
# tests/test_restart.py); see two_particles
_TWO_PARTICLES = textwrap.dedent("""
    [flow]
    kind = "KIND"
    viscosity = 17.0
    wall_speed = 0.0015
    max_speed = 0.003
    [channel]
    length = 0.04
    height = 0.02
    follow = true
    [[particles]]
    shape = "ellipse"
    length = 0.009
    aspect_ratio = 3.0
    angle = 20.0
    center = [0.0, 0.002]
    DENSITY
    model = "MODEL"
    [[particles]]
    shape = "rectangle"
    length = 0.004
    aspect_ratio = 2.0
    center = [0.004, -0.005]
    density = 1.3e7
    model = "rigid"
""")
_TWO_PARTICLES_TAIL = textwrap.dedent("""\
    [time]
    dt = 0.25
    end = 2.0
    [mesh]
    size_near = 0.0004
    size_far = 0.002
    refine_distance = 0.01
    solid_size = 0.0008
    [output]
    every = 4
    figures = false
""")


def two_particles(kind: str, model: str, density: str = "density = 1.3e7",
                  scheme: str | None = None) -> str:
    """The two-particle case: flow ``kind``, the first particle's ``model`` and its
    density line(s), and a ``[coupling] scheme`` when given (else the default)."""
    coupling = f'[coupling]\nscheme = "{scheme}"\n' if scheme is not None else ""
    head = _TWO_PARTICLES.replace("KIND", kind).replace("MODEL", model)
    return head.replace("DENSITY", density) + coupling + _TWO_PARTICLES_TAIL


QUIET_OUTPUT = """
[output]
every = 0
figures = false
progress = false
"""

# the paper's ellipse (9 mm, aspect 3) in the bounded channel: svk at density 1.3e7,
# where dt = 0.5 s is below the explicit scheme's stable step
BOUNDED_COUETTE = COUETTE_CHANNEL + """
[[particles]]
shape = "ellipse"
length = 0.009
aspect_ratio = 3.0
density = 1.3e7
model = "svk"
[coupling]
scheme = "explicit"
[time]
dt = 0.5
end = 100.0
[mesh]
size_near = 0.0004
size_far = 0.002
refine_distance = 0.01
solid_size = 0.0008
""" + QUIET_OUTPUT


def load_case(tmp_path: Path, text: str, overrides: list[str] | None = None) -> Case:
    """``text`` written to tmp_path/case.toml, loaded with the ``--set`` overrides."""
    from fsi.config import case as case_mod

    f = tmp_path / "case.toml"
    f.write_text(text)
    return case_mod.load(f, overrides or [])


def run_to_end(case: Case, out: Path) -> tuple[RunSummary, dict[str, np.ndarray]]:
    """Run ``case`` (serial, quiet) into ``out``; it must not stop early. The summary and
    the time series."""
    from fsi.app.runner import run_case
    from fsi.io.output import read_timeseries

    summary = run_case(case, out, MPI.COMM_WORLD, progress=False)
    assert summary.stopped is None, summary.stopped
    return summary, read_timeseries(out / "timeseries.csv")


def run_cli(tmp_path: Path, text: str, capsys: pytest.CaptureFixture[str],
            *options: str) -> tuple[int, Path, str]:
    """``fsi run case.toml -o tmp_path/r --quiet [options]`` on ``text``: the exit status,
    the results directory and what it printed."""
    from fsi.app.cli import main

    f = tmp_path / "case.toml"
    f.write_text(text)
    out = tmp_path / "r"
    rc = main(["run", str(f), "-o", str(out), "--quiet", *options])
    return rc, out, capsys.readouterr().out
