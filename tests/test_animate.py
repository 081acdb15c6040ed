"""fsi animate: one frame per output step (MP4 and GIF), a study's cases, clear errors."""

from __future__ import annotations

import textwrap
from pathlib import Path

from mpi4py import MPI

import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest

from fsi.app import cli
from fsi.app.runner import run_case
from fsi.config import case as case_mod
from fsi.io import animate

CASE = textwrap.dedent("""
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
    center = [0.0, 0.001]
    angle = 30.0
    model = "rigid"
    [time]
    dt = 0.5
    end = 1.5
    [mesh]
    size_near = 0.001
    size_far = 0.005
    refine_distance = 0.005
    [output]
    every = 1
    figures = false
    progress = false
""")


def run(tmp: Path, name: str, overrides: list[str] | None = None) -> Path:
    f = tmp / "case.toml"
    f.write_text(CASE)
    out = tmp / name
    run_case(case_mod.load(f, overrides or []), out, MPI.COMM_WORLD, progress=False)
    return out


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    """3 steps, fields at every step: 4 output steps (t = 0, 0.5, 1, 1.5 s)."""
    return run(tmp_path_factory.mktemp("anim"), "run")


def mp4_frames(path: Path) -> list[np.ndarray]:
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    return [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in gen]


def test_mp4_has_one_frame_per_output_step(results: Path, capsys):
    assert len(animate.frames(results)) == 4
    assert cli.main(["animate", str(results), "--fps", "4"]) == 0
    out = results / "animation.mp4"
    assert capsys.readouterr().out.strip() == str(out)
    n, secs = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n == 4 and secs == pytest.approx(1.0, abs=0.05)
    imgs = mp4_frames(out)
    assert imgs[0].shape == (576, 960, 3)
    # the particle (dim grey, drawn over the field) sits mid-frame and turns between frames
    grey = [np.abs(im.astype(int) - 105).max(axis=2) < 12 for im in imgs]
    assert all(g[288, 480] for g in grey)
    assert (grey[0] != grey[3]).sum() > 500


def test_one_colour_range_for_all_frames(results: Path):
    """The range covers every frame (the largest frame's), and the animation uses it."""
    lo, hi = animate.colour_range(results, "pressure")
    views = animate._Views(results, full=False, zoom=1.0)
    tops = [float(np.percentile(np.abs(animate._values(views(f)[0], "pressure")), 99))
            for f in animate.frames(results)]
    assert (lo, hi) == (-max(tops), max(tops)) and min(tops) < 0.99 * max(tops)
    assert animate.colour_range(results, "speed", full=True)[0] == 0.0
    a = animate.animate(results, results / "default.gif")
    b = animate.animate(results, results / "fixed.gif", clim=(lo, hi))
    c = animate.animate(results, results / "other.gif", clim=(lo / 2, hi / 2))
    fa, fb, fc = (iio.imread(p) for p in (a, b, c))
    assert np.array_equal(fa, fb) and not np.array_equal(fa, fc)


def test_gif_and_full_window_and_speed(results: Path):
    gif = results / "speed.gif"
    assert cli.main(["animate", str(results), "-o", str(gif), "--field", "speed",
                     "--full"]) == 0
    frames = iio.imread(gif)
    assert frames.shape[0] == 4 and frames.shape[1:3] == (576, 960)
    # --full: the whole 30 mm x 20 mm window, the white background around it
    zoom = animate.animate(results, results / "zoom.gif", field="speed")
    z = iio.imread(zoom)
    white = [(np.asarray(f[..., :3]) > 245).all(axis=2).mean() for f in (frames[0], z[0])]
    assert white[0] > 0.1 > white[1]


def test_errors_exit_2(results: Path, tmp_path: Path, capsys):
    assert cli.main(["animate", str(results), "--field", "vorticity"]) == 2
    assert "--field 'vorticity': allowed: pressure, speed" in capsys.readouterr().err
    assert cli.main(["animate", str(results), "-o", str(tmp_path / "no" / "a.mp4")]) == 2
    assert "cannot write" in capsys.readouterr().err
    assert cli.main(["animate", str(results), "-o", str(tmp_path / "a.avi")]) == 2
    assert "must end in .mp4 or .gif" in capsys.readouterr().err
    assert cli.main(["animate", str(tmp_path / "nothing")]) == 2
    assert "no such results directory" in capsys.readouterr().err
    bare = run(tmp_path, "nofields", ["output.fields=false", "time.end=0.5"])
    assert cli.main(["animate", str(bare)]) == 2
    assert "no fields to animate" in capsys.readouterr().err
    assert not (bare / "animation.mp4").exists()


def test_a_study_gives_one_animation_per_case(tmp_path: Path):
    from fsi.app.study import run_study

    (tmp_path / "case.toml").write_text(CASE)
    (tmp_path / "study.toml").write_text(
        'base = "case.toml"\n[vary]\n"particles.0.aspect_ratio" = [1.5, 2.0]\n'
        '[set]\n"time.end" = 1.0\n')
    rows = run_study(tmp_path / "study.toml", tmp_path / "st", jobs=2, progress=False)
    assert [r["status"] for r in rows] == ["done", "done"]
    files = animate.animate_dir(tmp_path / "st")
    assert files == [tmp_path / "st" / "cases" / n / "animation.mp4"
                     for n in ("aspect_ratio=1.5", "aspect_ratio=2")]
    assert [imageio_ffmpeg.count_frames_and_secs(str(f))[0] for f in files] == [3, 3]
    (tmp_path / "anim").mkdir()
    gifs = animate.animate_dir(tmp_path / "st", tmp_path / "anim" / "a.gif")
    assert [g.name for g in gifs] == ["a-aspect_ratio=1.5.gif", "a-aspect_ratio=2.gif"]


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_periodic_suspension_frames_show_the_window(tmp_path: Path):
    """Ten ellipses in a periodic channel whose window is cut elsewhere as they move:
    each frame shows the whole window (always, in a periodic channel) with every
    particle inside it (the time series' x is unwrapped, the frame's mesh is not),
    and the camera is the frame's own (it showed the previous frame's: a window that
    jumped was drawn off the picture)."""
    from conftest import DEMOS

    case = case_mod.load(DEMOS / "suspension" / "ellipses.toml", [
        "suspension.area_fraction=0.0", "suspension.count=10", "channel.length=0.012",
        "time.end=6.0", "output.every=1", "output.figures=false", "output.progress=false"])
    out = tmp_path / "run"
    run_case(case, out, MPI.COMM_WORLD, progress=False)
    views = animate._Views(out, full=False, zoom=1.0)
    assert views.full
    lefts = []
    for frame in animate.frames(out):
        grid, parts, _ = views(frame)
        lefts.append(grid.bounds[0])
        for m in parts:
            assert grid.bounds[0] - 1e-9 <= m.bounds[0] and m.bounds[1] <= grid.bounds[1] + 1e-9
    assert max(lefts) - min(lefts) > 1e-3  # the window moved
    video = animate.animate(out)
    columns = []
    for img in mp4_frames(video):
        body = img[40:-40, :820].min(axis=2) < 245  # the window (the colour bar right)
        cols = np.flatnonzero(body.any(axis=0))
        columns.append((cols.min(), cols.max()))
    lo, hi = np.array(columns).T
    print("window's columns per frame:", columns)
    assert np.ptp(lo) <= 4 and np.ptp(hi) <= 4


def test_a_polyline_window_draws_each_particle_in_its_hole(tmp_path: Path):
    """The brick wall of tests/test_periodic.py: its window, cut by a polyline, is wider
    than the period, so a centre wrapped into [x0, x0 + L) alone can land beside the
    window (0.34 mm past x0 + L at t = 0 here); every drawn disk sits in the fluid
    mesh's hole (fluid all round it, 1.05 radii from its centre)."""
    from test_periodic import brick_wall_case

    from fsi.app.cli import main

    f = tmp_path / "case.toml"
    f.write_text(brick_wall_case(3.0).replace("every = 0", "every = 1"))
    out = tmp_path / "run"
    assert main(["run", str(f), "-o", str(out), "--quiet"]) == 0
    views = animate._Views(out, full=False, zoom=1.0)
    wider = False
    ring = 1.05e-3 * np.array([[np.cos(t), np.sin(t)]
                               for t in np.linspace(0, 2 * np.pi, 12, endpoint=False)])
    for frame in animate.frames(out):
        grid, parts, _ = views(frame)
        wider |= grid.bounds[1] - grid.bounds[0] > 0.01 + 1e-6
        for m in parts:
            c = np.array(m.center[:2])
            assert grid.find_containing_cell([c[0], c[1], 0.0]) < 0, c  # in a hole
            assert all(grid.find_containing_cell([x, y, 0.0]) >= 0 for x, y in c + ring), c
    assert wider  # a polyline cut: the window spans more than one period
