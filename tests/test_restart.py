"""Checkpoint and exact restart: a run killed (kill -9), interrupted (SIGINT, SIGTERM)
or finished and extended continues from its checkpoint to the uninterrupted run's
time series, to every printed digit. A checkpoint of another case or version is
refused."""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fsi.simulation import checkpoint

from conftest import two_particles

BIN = Path(sys.executable).parent
MPIRUN = shutil.which("mpirun", path=str(BIN)) or shutil.which("mpirun")
ROOT = Path(__file__).parents[1]

# conftest.two_particles: (kind, model, density line(s), coupling scheme)
VARIANTS = {
    "rigid": ("poiseuille", "rigid", "density = 1.3e7", "strong"),
    "explicit": ("double_couette", "svk", "density = 1.3e7", "explicit"),
    "load": ("double_couette", "svk", "density = 1.3e7", "strong"),
    # soft (E = 20 Pa): the motion split
    "soft": ("poiseuille", "svk", "density = 1300.0\nyoungs_modulus = 20.0\n"
                                  "poisson_ratio = 0.45", "strong"),
    # the periodic Poiseuille channel, the svk ellipse starting across its ends
    "periodic": ("poiseuille", "svk", "density = 1.3e7", "strong"),
}


def case_file(tmp_path: Path, name: str) -> Path:
    kind, model, density, scheme = VARIANTS[name]
    f = tmp_path / f"{name}.toml"
    text = two_particles(kind, model, density, scheme)
    if name == "periodic":
        text = text.replace("follow = true", "periodic = true").replace(
            "center = [0.0, 0.002]", "center = [0.0185, 0.002]")
    f.write_text(text)
    return f


def fsi(*args: str, ranks: int = 1, timeout: float = 600) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "fsi.app.cli", *args]
    if ranks > 1:
        assert MPIRUN is not None
        cmd = [MPIRUN, "-n", str(ranks), *cmd]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=_env())


def _env() -> dict[str, str]:
    return dict(os.environ, OMP_NUM_THREADS="1",
                PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))


def same_results(a: Path, b: Path) -> None:
    """The same CSV files, byte for byte, and the same field index."""
    assert (a / "timeseries.csv").read_bytes() == (b / "timeseries.csv").read_bytes()
    if (a / "coupling.csv").exists():
        assert (a / "coupling.csv").read_bytes() == (b / "coupling.csv").read_bytes()
    assert (a / "fields" / "fluid.pvd").read_text() == (b / "fields" / "fluid.pvd").read_text()


def rows(d: Path) -> int:
    try:
        return max(0, len((d / "timeseries.csv").read_text().splitlines()) - 1)
    except OSError:
        return 0


def start(*args: str, ranks: int = 1) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "fsi.app.cli", *args]
    if ranks > 1:
        assert MPIRUN is not None
        cmd = [MPIRUN, "-n", str(ranks), *cmd]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=_env(), start_new_session=True)


def wait_for_rows(proc: subprocess.Popen, d: Path, n: int, timeout: float = 300) -> None:
    t0 = time.monotonic()
    while rows(d) < n:
        assert proc.poll() is None, "the run ended before it could be interrupted"
        assert time.monotonic() - t0 < timeout
        time.sleep(0.02)


@pytest.mark.parametrize("name", [
    # make test < 10 min: all in make validate (kill -9 below resumes the soft one,
    # tests/test_periodic.py the periodic channel)
    pytest.param(n, marks=pytest.mark.validate) for n in VARIANTS])
def test_finished_run_extended_is_the_longer_run(tmp_path: Path, name: str):
    """Run to t = 1 s, then `fsi resume DIR --set time.end=2`: the same files as one
    run to 2 s (rigid; svk explicit; strong load split; soft, motion split; the
    periodic channel, whose window and offsets the checkpoint keeps)."""
    f = case_file(tmp_path, name)
    assert fsi("run", str(f), "-o", str(tmp_path / "ref"), "--quiet").returncode == 0
    res = fsi("run", str(f), "-o", str(tmp_path / "ext"), "--quiet", "--set", "time.end=1.0")
    assert res.returncode == 0, res.stdout + res.stderr
    res = fsi("resume", str(tmp_path / "ext"), "--quiet", "--set", "time.end=2.0")
    assert res.returncode == 0, res.stdout + res.stderr
    same_results(tmp_path / "ref", tmp_path / "ext")


@pytest.mark.parametrize("name", [
    pytest.param("rigid", marks=pytest.mark.validate),  # long: make test < 10 min
    "soft"])
def test_kill_9_then_resume(tmp_path: Path, name: str):
    """kill -9 at a random step (checkpoint every step), `fsi run ... --resume`: the
    uninterrupted run's files to every digit."""
    f = case_file(tmp_path, name)
    assert fsi("run", str(f), "-o", str(tmp_path / "ref"), "--quiet").returncode == 0
    out = tmp_path / "killed"
    at = random.Random(name).randint(4, 14)  # of the 18 rows (9 times, 2 particles)
    proc = start("run", str(f), "-o", str(out), "--quiet",
                 "--set", "output.checkpoint_every=1")
    wait_for_rows(proc, out, at)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert rows(out) < 18
    res = fsi("run", str(f), "-o", str(out), "--quiet", "--resume",
              "--set", "output.checkpoint_every=1")
    assert res.returncode == 0, res.stdout + res.stderr
    same_results(tmp_path / "ref", out)


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_kill_9_then_resume_soft_fibre(tmp_path: Path):
    """The bending fibre (demos/flexible_fibre/bending.toml: E = 370 Pa, aspect 18,
    neo-Hookean, motion split), coarse, killed with kill -9 at a random step and
    resumed: the uninterrupted run's files to every digit."""
    case = ROOT / "demos" / "flexible_fibre" / "bending.toml"
    opts = ["--quiet", "--set", "time.end=0.5", "--set", "time.dt=0.05",
            "--set", "mesh.size_far=0.003", "--set", "output.every=5",
            "--set", "output.figures=false", "--set", "output.checkpoint_every=1"]
    res = fsi("run", str(case), "-o", str(tmp_path / "ref"), *opts)
    assert res.returncode == 0, res.stdout + res.stderr
    out = tmp_path / "killed"
    at = random.Random("fibre").randint(3, 8)  # of the 11 rows
    proc = start("run", str(case), "-o", str(out), *opts)
    wait_for_rows(proc, out, at)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert rows(out) < 11
    res = fsi("run", str(case), "-o", str(out), "--resume", *opts)
    assert res.returncode == 0, res.stdout + res.stderr
    same_results(tmp_path / "ref", out)


@pytest.mark.parametrize("sig,ranks", [
    # long: make test stays under 10 minutes
    pytest.param(signal.SIGTERM, 1, marks=pytest.mark.validate),
    pytest.param(signal.SIGINT, 1, marks=pytest.mark.validate),
    pytest.param(signal.SIGTERM, 2, marks=pytest.mark.validate)])
def test_signal_stops_cleanly_and_resumes(tmp_path: Path, sig: signal.Signals, ranks: int):
    """SIGTERM (a scheduler's time limit) or SIGINT mid-run: the "stopped" line, exit 1,
    the figures, a checkpoint; resuming gives the uninterrupted time series."""
    if ranks > 1 and MPIRUN is None:
        pytest.skip("no mpirun")
    f = case_file(tmp_path, "load")
    assert fsi("run", str(f), "-o", str(tmp_path / "ref"), "--quiet").returncode == 0
    out = tmp_path / "stopped"
    proc = start("run", str(f), "-o", str(out), "--quiet", "--set", "output.figures=true",
                 ranks=ranks)
    wait_for_rows(proc, out, 6)
    os.killpg(proc.pid, sig)
    text, _ = proc.communicate(timeout=300)
    assert proc.returncode == 1, text
    name = "Ctrl-C" if sig == signal.SIGINT else "SIGTERM"
    assert f"interrupted ({name})" in text and "stopped:" in text, text
    assert "Traceback" not in text, text
    assert (out / "figures" / "angle.png").is_file()
    assert (out / checkpoint.NAME).is_file()
    assert rows(out) < 18
    res = fsi("resume", str(out), "--quiet", ranks=ranks)
    assert res.returncode == 0, res.stdout + res.stderr
    a = np.loadtxt(tmp_path / "ref" / "timeseries.csv", delimiter=",", skiprows=1)
    b = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    assert a.shape == b.shape
    if ranks == 1:
        same_results(tmp_path / "ref", out)
    else:  # two ranks: the serial run to solver tolerance (as in tests/test_mpi.py)
        cols = (np.loadtxt(out / "timeseries.csv", delimiter=",", max_rows=1, dtype=str)
                .tolist())
        for col, scale, tol in (("x", 0.009, 1e-9), ("y", 0.009, 1e-9), ("angle", 1.0, 1e-9),
                                ("angular_velocity", 0.15, 1e-8)):
            j = cols.index(col)
            assert np.abs(a[:, j] - b[:, j]).max() <= tol * scale, col


def test_checkpoint_of_another_case_or_version_is_refused(tmp_path: Path):
    f = case_file(tmp_path, "rigid")
    out = tmp_path / "r"
    assert fsi("run", str(f), "-o", str(out), "--quiet", "--set", "time.end=0.5").returncode == 0
    res = fsi("run", str(f), "-o", str(out), "--quiet", "--resume", "--set", "time.dt=0.125")
    assert res.returncode == 2
    assert "another case (differs in time.dt)" in res.stderr
    state = checkpoint.read(out / checkpoint.NAME)
    state["versions"]["fsi"] = "0.0.1"
    checkpoint.write(out / checkpoint.NAME, state)
    res = fsi("resume", str(out), "--quiet")
    assert res.returncode == 2
    assert "another version (fsi 0.0.1 -> " in res.stderr
    res = fsi("resume", str(tmp_path / "nothing"), "--quiet")
    assert res.returncode == 2 and "no such case file" in res.stderr


def test_a_kill_while_writing_leaves_the_previous_checkpoint(tmp_path: Path):
    """The checkpoint is written to a temporary file and renamed: a torn temporary
    file (a kill during writing) changes nothing."""
    path = tmp_path / checkpoint.NAME
    checkpoint.write(path, {"a": np.arange(3.0), "b": [1, (2.0, None)], "c": float("nan"),
                            **{k: {} for k in checkpoint.REQUIRED}})
    (tmp_path / (checkpoint.NAME + ".tmp")).write_bytes(b"PK\x03\x04 torn")
    state = checkpoint.read(path)
    assert np.array_equal(state["a"], np.arange(3.0)) and state["b"] == [1, (2.0, None)]
    assert np.isnan(state["c"])
    path.write_bytes(b"not a checkpoint")
    with pytest.raises(checkpoint.CheckpointError, match="not a readable checkpoint"):
        checkpoint.read(path)
    checkpoint.write(path, {"a": np.arange(3.0)})  # readable, but not the runner's
    with pytest.raises(checkpoint.CheckpointError, match="no simulation"):
        checkpoint.read(path)


def test_resume_drops_rows_by_their_printed_time(tmp_path: Path):
    """Time summed step by step drifts from the printed time (after ~8,000 steps of
    dt = 1e-3 by more than 1e-9 dt): rows are cut where the printed value says, so the
    row at the checkpoint's time is written once."""
    path = tmp_path / "timeseries.csv"
    t, rows, times = 0.0, ["time,particle\r\n"], []
    for _ in range(8001):
        rows.append(f"{t:.10g},0\r\n")
        times.append(t)
        t += 1e-3
    path.write_text("".join(rows), newline="")
    at = times[7981]  # the checkpoint's (summed) time: 7.981000000001
    assert at - float(f"{at:.10g}") > 1e-9 * 1e-3  # the drift the test is about
    from mpi4py import MPI

    from fsi.io.output import ResultWriter

    from conftest import BOUNDED_COUETTE, load_case

    case = load_case(tmp_path / "case", BOUNDED_COUETTE, ["time.dt=0.001"]) \
        if (tmp_path / "case").mkdir() is None else None
    ResultWriter(tmp_path, case, MPI.COMM_WORLD, resume_at=at).close()
    kept = path.read_text().splitlines()
    assert len(kept) == 1 + 7981 and kept[-1].startswith("7.98,")
