"""Wall-clock limits and full disks end a run cleanly: the "stopped" line with the
reason, exit 1, whole rows, a checkpoint that resumes to the uninterrupted run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fsi.app.runner import run_case
from fsi.io.output import read_timeseries
from fsi.runtime.guard import Guard

from conftest import BOUNDED_COUETTE, load_case

ROOT = Path(__file__).parents[1]


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_step_limit_automatic_and_given():
    clock = Clock()
    g = Guard(MPI.COMM_SELF, clock=clock)
    assert g.step_limit() == Guard.UNMEASURED
    for dt in (2.0, 3.0, 2.5):  # the first three steps
        g.start_step()
        clock.t += dt
    g.start_step()
    assert g.step_limit() == max(Guard.AUTO_MIN, 50 * 2.5)
    clock.t += 124.0
    assert not g.expired()
    clock.t += 2.0
    assert g.expired() and "automatic step limit" in g.reason()
    given = Guard(MPI.COMM_SELF, per_step=10.0, whole_run=100.0, clock=clock)
    given.start_step()
    clock.t += 11.0
    assert given.expired() and "time.max_wall_per_step = 10 s" in given.reason()
    given.start_step()
    clock.t += 95.0
    assert given.expired() and "--max-wall = 100 s" in given.reason()
    asked = Guard(MPI.COMM_SELF, clock=clock)
    asked.request = "SIGTERM"
    assert asked.expired() and asked.reason() == "interrupted (SIGTERM)"


SVK = ["particles.0.model=svk", "particles.0.density=1.3e7", "coupling.scheme=strong",
       "time.dt=0.5", "time.end=3.0"]


def test_max_wall_stops_cleanly_and_resumes(tmp_path: Path):
    """--max-wall past which the run stops at a step start (checkpoint kept); the
    resumed run ends with the uninterrupted run's rows."""
    case = load_case(tmp_path, BOUNDED_COUETTE, SVK)
    ref = run_case(case, tmp_path / "ref", MPI.COMM_WORLD, progress=False)
    assert ref.stopped is None
    s = run_case(case, tmp_path / "cut", MPI.COMM_WORLD, progress=False,
                 max_wall=0.4 * ref.wall)
    assert s.stopped is not None and "wall-clock limit --max-wall" in s.stopped
    assert s.time < 3.0
    done = run_case(case, tmp_path / "cut", MPI.COMM_WORLD, progress=False, resume=True)
    assert done.stopped is None
    a, b = ((tmp_path / d / "timeseries.csv").read_bytes() for d in ("ref", "cut"))
    assert a == b


def test_step_limit_stops_a_spinning_solve(tmp_path: Path):
    """time.max_wall_per_step: a step over it (here: any) is abandoned inside the
    solid's Newton / the coupling iterations, the particles stay at t_n."""
    case = load_case(tmp_path, BOUNDED_COUETTE, [*SVK, "time.max_wall_per_step=1e-4"])
    s = run_case(case, tmp_path / "r", MPI.COMM_WORLD, progress=False)
    assert s.stopped is not None and "over time.max_wall_per_step" in s.stopped, s.stopped
    assert s.time == 0.0 and s.steps == 0
    ts = read_timeseries(tmp_path / "r" / "timeseries.csv")
    assert list(ts["time"]) == [0.0]
    assert (tmp_path / "r" / "checkpoint.npz").is_file()


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_disk_full_keeps_whole_rows(tmp_path: Path):
    """A file-size limit (what a full disk does to a write) mid-run: the run stops with
    the message, timeseries.csv holds whole rows only and `fsi plot` reads it."""
    f = tmp_path / "case.toml"
    f.write_text(BOUNDED_COUETTE)
    out = tmp_path / "r"
    env = dict(os.environ, OMP_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    rigid = ["--set", "particles.0.model=rigid"]
    first = subprocess.run([sys.executable, "-m", "fsi.app.cli", "run", str(f), "-o",
                            str(tmp_path / "size"), "--quiet", "--set", "time.end=0.5",
                            *rigid], env=env, timeout=600)
    assert first.returncode == 0
    # room for the checkpoint and about ten rows of timeseries.csv
    limit = (tmp_path / "size" / "checkpoint.npz").stat().st_size + 2500

    # the limit is set after MPI's start-up (which needs shared-memory files)
    script = ("import resource, sys; from mpi4py import MPI; "
              f"resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit})); "
              "from fsi.app.cli import main; sys.exit(main(sys.argv[1:]))")
    res = subprocess.run(
        [sys.executable, "-c", script, "run", str(f), "-o", str(out), "--quiet",
         "--set", "time.end=100", *rigid],
        capture_output=True, text=True, env=env, timeout=600)
    text = res.stdout + res.stderr
    assert res.returncode == 1, text
    assert "could not write the results" in text and "Traceback" not in text, text
    raw = (out / "timeseries.csv").read_bytes()
    assert raw.endswith(b"\r\n")
    ts = read_timeseries(out / "timeseries.csv")
    assert 0 < len(ts["time"]) < 201
    assert np.all(np.isfinite(ts["x"]))
    plot = subprocess.run([sys.executable, "-m", "fsi.app.cli", "plot", str(out)],
                          capture_output=True, text=True, env=env, timeout=600)
    assert plot.returncode == 0, plot.stdout + plot.stderr


def test_nearly_full_disk_stops_before_the_fields(tmp_path: Path, monkeypatch):
    """Fields are not written onto a nearly full disk (the VTK writer crashed on a full
    one): the run stops with the message, its rows and checkpoint kept."""
    import shutil

    import fsi.app.runner

    real = shutil.disk_usage
    calls = {"n": 0}

    def nearly_full(path):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        total, used, free = real(path)
        return type(real(path))(total, used, free if calls["n"] < 2 else 10_000_000)

    monkeypatch.setattr(fsi.app.runner.shutil, "disk_usage", nearly_full)
    case = load_case(tmp_path, BOUNDED_COUETTE, [*SVK, "output.every=1", "output.fields=true"])
    s = run_case(case, tmp_path / "r", MPI.COMM_WORLD, progress=False)
    assert s.stopped is not None and "10 MB free" in s.stopped, s.stopped
    ts = read_timeseries(tmp_path / "r" / "timeseries.csv")
    assert list(ts["time"]) == [0.0, 0.5]
    assert (tmp_path / "r" / "checkpoint.npz").is_file()


def test_last_step_lands_on_time_end(tmp_path: Path):
    """dt = 0.3 s, end = 1 s: steps at 0.3, 0.6, 0.9 and a last one of 0.1 s to 1.0 s
    (not 1.2 s); the rigid model's F0, A extrapolated over the unequal steps."""
    case = load_case(tmp_path, BOUNDED_COUETTE, ["particles.0.model=rigid", "time.dt=0.3",
                                                 "time.end=1.0"])
    s = run_case(case, tmp_path / "r", MPI.COMM_WORLD, progress=False)
    assert s.stopped is None and s.time == 1.0
    ts = read_timeseries(tmp_path / "r" / "timeseries.csv")
    assert np.allclose(ts["time"], [0.0, 0.3, 0.6, 0.9, 1.0], rtol=0, atol=1e-12)
    # the shorter step continues the same smooth rotation (ellipse aligned: slowest)
    w = ts["angular_velocity"]
    assert np.all(w[1:] < 0) and abs(w[-1] - w[-2]) < abs(w[-2] - w[-3])
