"""Every demo case file loads and runs its first step (a smoke test of the shipped
cases; the full runs are in docs/ with their commands)."""

from __future__ import annotations

import py_compile
from pathlib import Path

from mpi4py import MPI

import pytest

from fsi import case as case_mod
from fsi.output import read_timeseries
from fsi.runner import run_case

from conftest import DEMOS

CASES = sorted(DEMOS.glob("*/*.toml"))


def test_there_are_demo_cases():
    assert len(CASES) >= 6


@pytest.mark.parametrize("path", CASES, ids=[f"{p.parent.name}/{p.name}" for p in CASES])
def test_demo_case_runs_a_step(tmp_path: Path, path: Path):
    case = case_mod.load(path, ["output.figures=false", "output.progress=false"])
    dt = case.time.dt
    case = case_mod.load(path, ["output.figures=false", "output.progress=false",
                                f"time.end={dt!r}", "time.stop_after_turn=0"])
    summary = run_case(case, tmp_path / "out", MPI.COMM_WORLD, progress=False)
    assert summary.stopped is None, summary.stopped
    ts = read_timeseries(tmp_path / "out" / "timeseries.csv")
    assert sorted(set(ts["time"])) == [0.0, dt]


@pytest.mark.parametrize("path", sorted(DEMOS.glob("*/*.py")), ids=lambda p: p.name)
def test_demo_script_compiles(path: Path):
    py_compile.compile(str(path), doraise=True)
