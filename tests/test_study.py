"""fsi study: expansion and names, validation before anything is written, a study that
runs (with a stopped case), resume after kill -9, the same study on a Dask cluster, and
(make validate) Jeffery's half-turn times from a study."""

from __future__ import annotations

import csv
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

from fsi.app import cli, study
from fsi.app.study import case_names, combinations, expand, load_study
from fsi.physics import theory

ROOT = Path(__file__).parents[1]

# a rigid ellipse, coarse mesh, 3 steps: a case runs in about a second
BASE = textwrap.dedent("""
    [flow]
    kind = "double_couette"
    viscosity = 17.0
    wall_speed = 0.0015
    [channel]
    length = 0.03
    height = 0.02
    [[particles]]
    shape = "ellipse"
    length = 0.006
    aspect_ratio = 2.0
    center = [0.0, 0.0]
    model = "rigid"
    [time]
    dt = 0.5
    end = 1.5
    [mesh]
    size_near = 0.001
    size_far = 0.005
    refine_distance = 0.005
    [output]
    every = 0
    fields = false
    figures = false
    progress = false
""")

# the particle 1.05 mm from the window's right end, carried towards it by the flow
# (u = 0.75 mm/s at y = 5 mm): the run stops at t = 1 s, "left the channel window"
STOPS = [0.01095, 0.005]

COLUMNS = ["case", "status", "steps", "end_time", "wall_s", "half_turn_time",
           "mean_angular_velocity", "max_lateral_drift", "mean_coupling_iterations",
           "relative_viscosity", "relative_viscosity_error", "message"]


def write_study(d: Path, body: str) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    (d / "base.toml").write_text(BASE)
    f = d / "study.toml"
    f.write_text(textwrap.dedent(body))
    return f


def summary(path: Path) -> list[dict[str, str]]:
    with open(path / "summary.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def test_product_and_zip_expansion_and_names(tmp_path: Path):
    f = write_study(tmp_path, """
        base = "base.toml"
        [vary]
        "particles.0.aspect_ratio" = [2.0, 3.0, 5]
        "particles.0.shape" = ["ellipse", "rectangle"]
    """)
    spec = load_study(f)
    assert spec.base == (tmp_path / "base.toml").resolve() and spec.mode == "product"
    assert case_names(combinations(spec)) == [
        "aspect_ratio=2,shape=ellipse", "aspect_ratio=2,shape=rectangle",
        "aspect_ratio=3,shape=ellipse", "aspect_ratio=3,shape=rectangle",
        "aspect_ratio=5,shape=ellipse", "aspect_ratio=5,shape=rectangle"]
    zipped = load_study({"base": str(f.parent / "base.toml"), "mode": "zip",
                         "vary": {"particles.0.aspect_ratio": [2.0, 2.5],
                                  "particles.0.center": [[0.0, 0.0], [0.001, -0.0005]]}})
    assert combinations(zipped) == [
        {"particles.0.aspect_ratio": 2.0, "particles.0.center": [0.0, 0.0]},
        {"particles.0.aspect_ratio": 2.5, "particles.0.center": [0.001, -0.0005]}]
    assert case_names(combinations(zipped)) == ["aspect_ratio=2,center=0_0",
                                                "aspect_ratio=2.5,center=0.001_-0.0005"]
    # the varied values reach the resolved cases, each with its own hash
    cases = expand(zipped)
    assert [c.case_dict["particles"][0]["aspect_ratio"] for c in cases] == [2.0, 2.5]
    assert cases[1].case_dict["particles"][0]["center"] == [0.001, -0.0005]
    assert len({c.digest for c in cases}) == 2
    # same last component: the shortest distinguishing tail; equal names made unique;
    # unsafe characters replaced
    assert case_names([{"particles.0.length": 0.004, "particles.1.length": 0.002}]) == [
        "0.length=0.004,1.length=0.002"]
    assert case_names([{"a.k": 1.0000001}, {"a.k": 1.0}, {"a.k": "x/y z"}]) == [
        "k=1", "k=1-2", "k=x_y_z"]
    # [set] and --set reach every case; --set after [set]
    spec = load_study({"base": str(f.parent / "base.toml"), "vary": {"time.dt": [0.25, 0.5]},
                       "set": {"time.end": 2.0, "flow.viscosity": 3.0}},
                      ["flow.viscosity=5.0"])
    for c in expand(spec):
        assert c.case_dict["time"]["end"] == 2.0 and c.case_dict["flow"]["viscosity"] == 5.0


@pytest.mark.parametrize("body,expected", [
    ('base = "base.toml"\nmode = "zip"\n[vary]\n"particles.0.aspect_ratio" = [2.0, 3.0]\n'
     '"particles.0.angle" = [10.0]\n', ["vary", "has 2", "has 1", "equal length"]),
    ('base = "missing.toml"\n[vary]\n"time.dt" = [0.5]\n', ["base", "missing.toml",
                                                           "no such case file"]),
    ('base = "base.toml"\nmode = "cross"\n[vary]\n"time.dt" = [0.5]\n',
     ["mode", "'cross'", "'product', 'zip'"]),
    ('base = "base.toml"\ncolour = 1\n[vary]\n"time.dt" = [0.5]\n',
     ["colour", "unknown key", "base, mode, vary, set"]),
    ('base = "base.toml"\n[vary]\n"particles.0.aspect_ratio" = [2.0, 0.5, 3.0]\n',
     ["case aspect_ratio=0.5:", "particles[0].aspect_ratio = 0.5", "must be >= 1"]),
    ('base = "base.toml"\n[vary]\n"particles.0.colour" = ["red", "blue"]\n',
     ["case colour=red:", "particles[0].colour = 'red'", "unknown key", "aspect_ratio",
      "case colour=blue:"]),
    ('base = "base.toml"\n[vary]\n"particles.0.shape" = ["ellipse", "hexagon"]\n',
     ["case shape=hexagon:", "'hexagon'", "allowed: ", "rectangle"]),
    ('base = "base.toml"\n[vary]\n"time.dt" = [0.5, 0.25]\n[set]\n"time.ends" = 3.0\n',
     ["all 2 cases", "time.ends = 3.0", "unknown key", "stop_after_turn"]),
    ('base = "base.toml"\n[vary]\n"particles.0.center" = [[0.0, 0.0], [0.0, 0.0089]]\n',
     ["case center=0_0.0089:", "particles[0].center", "wall"]),
    ('base = "base.toml"\n[vary]\n"time.dt" = []\n', ["vary.'time.dt'", "non-empty list"]),
], ids=["zip-lengths", "missing-base", "bad-mode", "unknown-study-key", "bad-value",
        "unknown-case-key", "bad-shape", "bad-set", "at-wall", "empty-list"])
def test_bad_study_exits_2_and_writes_nothing(tmp_path: Path, capsys, body: str,
                                              expected: list[str]):
    f = write_study(tmp_path, body)
    out = tmp_path / "out"
    assert cli.main(["study", str(f), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"fsi: {f}") or err.startswith("fsi: ")
    for text in expected:
        assert text in err, (text, err)
    assert not out.exists()


def test_bad_set_and_bad_jobs_exit_2(tmp_path: Path, capsys):
    f = write_study(tmp_path, 'base = "base.toml"\n[vary]\n"time.dt" = [0.5, 0.25]\n')
    out = tmp_path / "out"
    assert cli.main(["study", str(f), "-o", str(out), "--set", "time.end=-1"]) == 2
    assert "all 2 cases" in (err := capsys.readouterr().err) and "time.end = -1" in err
    assert cli.main(["study", str(f), "-o", str(out), "--set", "time"]) == 2
    assert "--set 'time'" in capsys.readouterr().err
    assert cli.main(["study", str(f), "-o", str(out), "--jobs", "0"]) == 2
    assert not out.exists()


def test_study_runs_and_goes_on_past_a_stopped_case(tmp_path: Path, capsys):
    """3 cases side by side: two done, one stopped with its message, exit 1; the summary
    agrees with each case's timeseries.csv; a rerun reruns the stopped case only; another
    study in the same directory is refused without --force."""
    f = write_study(tmp_path, f"""
        base = "base.toml"
        mode = "zip"
        [vary]
        "particles.0.aspect_ratio" = [1.0, 2.0, 2.0]
        "particles.0.center" = [[0.0, 0.0], [0.0, 0.001], {STOPS}]
        [set]
        "time.end" = 1.5
    """)
    out = tmp_path / "out"
    t0 = time.perf_counter()
    assert cli.main(["study", str(f), "-o", str(out), "--jobs", "2"]) == 1
    print(f"3-case study: {time.perf_counter() - t0:.1f} s")
    text = capsys.readouterr()
    assert "study: 2 done, 0 running, 1 failed or stopped" in text.out
    rows = summary(out)
    with open(out / "summary.csv") as fh:
        header = next(csv.reader(fh))
    assert header == ["case", "particles.0.aspect_ratio", "particles.0.center", *COLUMNS[1:]]
    names = ["aspect_ratio=1,center=0_0", "aspect_ratio=2,center=0_0.001",
             "aspect_ratio=2,center=0.01095_0.005"]
    assert [r["case"] for r in rows] == names
    assert [r["status"] for r in rows] == ["done", "done", "stopped"]
    assert rows[2]["message"].startswith("t = 1 s: particle 0 left the channel window")
    assert rows[2]["steps"] == "2" and float(rows[2]["end_time"]) == 1.0
    assert "aspect_ratio=2,center=0.01095_0.005 stopped" in text.err
    gamma = 0.0015 / 0.01
    for r in rows:
        d = out / "cases" / r["case"]
        ts = study.read_timeseries(d / "timeseries.csv")
        case = tomllib.loads((d / "case.toml").read_text())
        assert case["particles"][0]["aspect_ratio"] == float(r["particles.0.aspect_ratio"])
        assert case["time"]["end"] == 1.5
        t, th, y = ts["time"], ts["angle"], ts["y"]
        if r["status"] == "done":
            assert int(r["steps"]) == len(t) - 1 == 3
            assert float(r["end_time"]) == pytest.approx(t[-1]) == 1.5
            assert r["message"] == ""
        assert float(r["mean_angular_velocity"]) == pytest.approx(
            (th[-1] - th[0]) / (t[-1] - t[0]), rel=1e-8)
        assert float(r["max_lateral_drift"]) == pytest.approx(np.abs(y - y[0]).max(),
                                                              rel=1e-8, abs=1e-18)
        assert r["half_turn_time"] == "" and r["mean_coupling_iterations"] == ""
        assert float(r["wall_s"]) > 0
    # a circle in shear turns at about -gamma/2 (the walls slow it a little)
    assert -0.5 * gamma < float(rows[0]["mean_angular_velocity"]) < -0.4 * gamma
    # drifting towards the window's end: y changes, but slightly
    assert 0 < float(rows[2]["max_lateral_drift"]) < 1e-4
    record = tomllib.loads((out / "study.toml").read_text())
    assert record["base"] == str((tmp_path / "base.toml").resolve())
    assert record["mode"] == "zip" and record["set"] == {"time.end": 1.5}
    assert record["vary"]["particles.0.aspect_ratio"] == [1.0, 2.0, 2.0]
    for q in ("angle", "angular_velocity", "y"):
        assert (out / "figures" / f"{q}.png").stat().st_size > 1000
    assert not (out / "figures" / "end_to_end_ratio.png").exists()  # rigid only

    # rerun: the done cases are skipped (their files untouched), the stopped one reruns
    stamps = {n: (out / "cases" / n / "timeseries.csv").stat().st_mtime_ns for n in names}
    assert cli.main(["study", str(f), "-o", str(out), "--jobs", "2", "--quiet"]) == 1
    after = {n: (out / "cases" / n / "timeseries.csv").stat().st_mtime_ns for n in names}
    assert [after[n] == stamps[n] for n in names] == [True, True, False]
    assert [r["status"] for r in summary(out)] == ["done", "done", "stopped"]
    assert summary(out)[:2] == rows[:2]  # the skipped cases' rows as they were

    # another study into the same directory: refused (nothing touched), unless --force
    g = tmp_path / "other.toml"
    g.write_text('base = "base.toml"\n[vary]\n"particles.0.aspect_ratio" = [1.5]\n')
    assert cli.main(["study", str(g), "-o", str(out)]) == 2
    assert "holds a different study" in capsys.readouterr().err
    assert len(summary(out)) == 3
    assert cli.main(["study", str(g), "-o", str(out), "--force", "--quiet"]) == 0
    assert [r["case"] for r in summary(out)] == ["aspect_ratio=1.5"]
    assert sorted(p.name for p in (out / "cases").iterdir()) == ["aspect_ratio=1.5"]
    # a directory that holds something else is refused too
    other = tmp_path / "run"
    other.mkdir()
    (other / "timeseries.csv").write_text("")
    assert cli.main(["study", str(g), "-o", str(other)]) == 2
    assert "holds no study" in capsys.readouterr().err


def test_kill_9_then_resume(tmp_path: Path):
    """SIGKILL the whole study (its case processes too) once a case is done; the same
    command again runs only the cases not done, and all end done."""
    f = write_study(tmp_path, """
        base = "base.toml"
        [vary]
        "particles.0.angle" = [0.0, 10.0, 20.0, 30.0]
        [set]
        "time.end" = 3.0
    """)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "fsi.app.cli", "study", str(f), "-o", str(out), "--jobs", "1"]
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            if (out / "summary.csv").is_file() and any(
                    r["status"] == "done" for r in summary(out)):
                break
            time.sleep(0.05)
        else:
            pytest.fail("no case done within 90 s")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = [r["case"] for r in summary(out) if r["status"] == "done"]
    names = ["angle=0", "angle=10", "angle=20", "angle=30"]
    assert 1 <= len(done) < 4, done
    stamps = {n: (out / "cases" / n / "timeseries.csv").stat().st_mtime_ns for n in done}
    assert cli.main(["study", str(f), "-o", str(out), "--jobs", "2", "--quiet"]) == 0
    rows = summary(out)
    assert [r["case"] for r in rows] == names
    assert all(r["status"] == "done" and r["steps"] == "6" for r in rows)
    for n in done:
        assert (out / "cases" / n / "timeseries.csv").stat().st_mtime_ns == stamps[n]
    for n in set(names) - set(done):  # rerun from scratch: 6 steps, t = 0 .. 3 s
        ts = study.read_timeseries(out / "cases" / n / "timeseries.csv")
        assert list(ts["time"]) == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0]


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_dask_scheduler_gives_the_same_summary(tmp_path: Path):
    """The same study through a Dask LocalCluster (one worker process) and locally."""
    from distributed import LocalCluster

    f = write_study(tmp_path, f"""
        base = "base.toml"
        mode = "zip"
        [vary]
        "particles.0.aspect_ratio" = [2.0, 3.0]
        "particles.0.center" = [[0.0, 0.0], {STOPS}]
    """)
    local = study.run_study(f, tmp_path / "local", jobs=2, progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        assert cli.main(["study", str(f), "-o", str(tmp_path / "dask"), "--quiet",
                         "--scheduler", cluster.scheduler_address]) == 1
        # resume through the scheduler: the done case is not rerun
        ts = tmp_path / "dask" / "cases" / "aspect_ratio=2,center=0_0" / "timeseries.csv"
        stamp = ts.stat().st_mtime_ns
        rows = study.run_study(f, tmp_path / "dask", scheduler=cluster.scheduler_address,
                               progress=False)
        assert ts.stat().st_mtime_ns == stamp
    assert [r["status"] for r in local] == ["done", "stopped"]
    a, b = summary(tmp_path / "local"), summary(tmp_path / "dask")
    assert len(a) == len(b) == 2
    for ra, rb in zip(a, b, strict=True):
        ra.pop("wall_s")
        rb.pop("wall_s")
        assert ra == rb
    for ra, rb in zip(local, rows, strict=True):
        assert {k: v for k, v in ra.items() if k != "wall_s"} == \
            {k: v for k, v in rb.items() if k != "wall_s"}


@pytest.mark.validate
def test_study_of_jeffery_half_turns(tmp_path: Path):
    """Rigid ellipses r = 2 and 3 in the unbounded channel (demos/jeffery/coarse.toml),
    run as a study to a turn of 185 degrees: half-turn times within 0.5 % of Jeffery's
    pi (r + 1/r) / shear rate."""
    f = tmp_path / "study.toml"
    f.write_text(textwrap.dedent(f"""
        base = "{ROOT / 'demos' / 'jeffery' / 'coarse.toml'}"
        [vary]
        "particles.0.aspect_ratio" = [2.0, 3.0]
        [set]
        "time.stop_after_turn" = 185.0
        "time.end" = 120.0
        "output.fields" = false
    """))
    rows = study.run_study(f, tmp_path / "out", jobs=2, progress=False)
    assert [r["status"] for r in rows] == ["done", "done"]
    assert [r["case"] for r in summary(tmp_path / "out")] == ["aspect_ratio=2",
                                                              "aspect_ratio=3"]
    for r, csv_row in zip(rows, summary(tmp_path / "out"), strict=True):
        ratio = r["particles.0.aspect_ratio"]
        exact = theory.jeffery_half_period(ratio, 0.027 / 0.18)
        got = float(csv_row["half_turn_time"])
        print(f"r = {ratio:g}: half turn {got:.4f} s vs {exact:.4f} s "
              f"({100 * (got / exact - 1):+.3f} %)")
        assert math.isfinite(got) and abs(got / exact - 1) < 0.005
        assert float(csv_row["end_time"]) < 120.0  # stopped by the turn, as done


def test_a_crashing_case_is_failed_with_its_error(tmp_path: Path):
    """A case whose process dies (here: an input the child cannot read) is "failed",
    with the error's last line and the log's path."""
    job = study.CaseJob("broken", {"time.dt": 0.5}, "[time]\ndt = 'x'\n", "test: broken",
                        "0" * 64, str(tmp_path / "broken"))
    row = study.run_one(job)
    assert row["status"] == "failed"
    assert "exit status 1" in row["message"] and "time.dt = 'x'" in row["message"]
    assert "log.txt" in row["message"] and row["steps"] is None
    assert (tmp_path / "broken" / "study-case.json").is_file()


def test_svk_case_coupling_iterations_and_figures(tmp_path: Path):
    """A deformable (svk, strongly coupled) rectangle: the mean coupling iterations of
    coupling.csv, the end-to-end figure; its animation draws the solid from the fields."""
    import imageio_ffmpeg

    from fsi.io import animate

    f = write_study(tmp_path, """
        base = "base.toml"
        [vary]
        "particles.0.youngs_modulus" = [1e5]
        [set]
        "particles.0.model" = "svk"
        "particles.0.shape" = "rectangle"
        "particles.0.aspect_ratio" = 3.0
        "time.end" = 1.0
        "output.fields" = true
        "output.every" = 1
    """)
    out = tmp_path / "out"
    [row] = study.run_study(f, out, progress=False)
    assert row["case"] == "youngs_modulus=100000" and row["status"] == "done"
    d = out / "cases" / row["case"]
    its = np.loadtxt(d / "coupling.csv", delimiter=",", skiprows=1, ndmin=2)[:, 1]
    assert len(its) == 2 and row["mean_coupling_iterations"] == pytest.approx(its.mean())
    assert float(summary(out)[0]["mean_coupling_iterations"]) == pytest.approx(its.mean())
    assert (out / "figures" / "end_to_end_ratio.png").is_file()
    [mp4] = animate.animate_dir(out)
    assert imageio_ffmpeg.count_frames_and_secs(str(mp4))[0] == 3
