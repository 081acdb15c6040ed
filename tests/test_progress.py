"""Progress lines in a log, and the slow-step notice (fake clocks, no timing)."""

from __future__ import annotations

import io

from fsi.io.progress import Progress, StepWatch


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_log_gets_a_line_per_tenth_and_per_minute(monkeypatch):
    clock = Clock()
    monkeypatch.setattr("fsi.io.progress.time.perf_counter", clock)
    out = io.StringIO()  # not a terminal
    bar = Progress(100.0, stream=out, log_interval=60.0)
    lines = []
    for step in range(1, 201):  # 0.5 s of simulated time and 1 s of wall per step
        clock.t = float(step)
        bar.update(step, 0.5 * step)
        lines.append(out.getvalue().count("\n"))
    # the first update, then the tenths t = 10, 20, ..., 100 s (steps 20, 40, ...);
    # no minute passes without a tenth here
    assert lines[-1] == 11
    assert lines[18] == 1 and lines[19] == 2
    slow = io.StringIO()
    bar = Progress(1000.0, stream=slow, log_interval=60.0)
    for step in range(1, 301):  # 300 s of wall, 15 % of the run
        clock.t = 1000.0 + step
        bar.update(step, 0.5 * step)
    text = slow.getvalue().splitlines()
    # the first update, the 10 % line at step 200, and one a minute in between
    steps = [int(line.split("step ")[1].split()[0]) for line in text]
    assert steps == [1, 61, 121, 181, 200, 260], text


def test_step_watch_speaks_after_a_minute_then_every_minute():
    clock = Clock()
    w = StepWatch(after=60.0, every=60.0, clock=clock)
    said = []
    for k in range(1, 200):
        clock.t = float(k)
        if (wall := w.due()) is not None:
            said.append(wall)
    assert said == [60.0, 120.0, 180.0]
    w.start()  # a new step: quiet again for a minute
    clock.t += 30.0
    assert w.due() is None
    clock.t += 30.0
    assert w.due() == 60.0


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_terminal_gets_one_redrawn_tqdm_bar():
    out = Terminal()
    bar = Progress(100.0, stream=out, interval=0.0)
    for step in range(1, 11):
        bar.update(step, 10.0 * step, f"angle {step:.1f} deg")
    bar.done()
    text = out.getvalue()
    assert "\n" not in text.rstrip("\n")  # redrawn in place (carriage returns), one line
    last = text.rstrip("\n").split("\r")[-1]
    assert "step 10" in last and "100%" in last and "t = 100/100 s" in last
    assert "angle 10.0 deg" in last
    assert text.count("\r") >= 10  # each update redrew it


def test_disabled_bar_writes_nothing():
    out = Terminal()
    bar = Progress(100.0, enabled=False, stream=out)
    bar.update(1, 50.0, force=True)
    bar.done()
    assert out.getvalue() == ""


def test_live_figure_redraws_every_n_steps_with_each_particles_curve():
    from types import SimpleNamespace

    import numpy as np

    from fsi.io.live import LiveFigure

    live = LiveFigure(("angle", "angular_velocity"), every=3)
    for step in range(7):
        rec = SimpleNamespace(time=0.5 * step, angle=[0.1 * step, -0.1 * step],
                              velocity=[np.array([0, 0, 0.2]), np.array([0, 0, -0.2])],
                              dissipation=1.0)
        live(rec)
    assert live.drawn == 3  # steps 0, 3 and 6
    ax = live.figure.axes[0]
    assert len(ax.lines) == 2  # one curve per particle
    np.testing.assert_allclose(ax.lines[1].get_ydata(), np.degrees(-0.1 * np.arange(7)))


def test_a_study_in_a_notebook_gets_a_widget_bar_over_its_cases(monkeypatch):
    """In a notebook the study's cases are a widget bar (done of total, the last case as
    its postfix); elsewhere nothing (the study prints its lines)."""
    from fsi.io import progress

    assert progress.CaseBar(3).bar is None  # not a notebook
    monkeypatch.setattr(progress, "in_notebook", lambda: True)
    assert progress.CaseBar(3, enabled=False).bar is None
    bar = progress.CaseBar(3, done=1)
    assert type(bar.bar).__module__ == "tqdm.notebook"
    bar.finished("a done")
    bar.finished("b failed")
    assert (bar.bar.n, bar.bar.total) == (3, 3)
    assert "b failed" in bar.bar.postfix
    bar.close()
    assert bar.bar is None



def test_scene_backend_is_interactive_only_in_a_notebook_with_trame(monkeypatch):
    """pyvista's trame backend in a Jupyter kernel where trame is installed; static images
    outside a kernel, without trame, or with FSI_STATIC_PLOTS=1; PYVISTA_JUPYTER_BACKEND
    wins."""
    from fsi.io import scenes

    monkeypatch.delenv("PYVISTA_JUPYTER_BACKEND", raising=False)
    monkeypatch.delenv(scenes.STATIC, raising=False)
    for kernel, trame, expected in ((True, True, "trame"), (True, False, "static"),
                                    (False, True, "static")):
        monkeypatch.setattr(scenes, "in_notebook", lambda k=kernel: k)
        monkeypatch.setattr(scenes, "interactive_available", lambda t=trame: t)
        assert scenes.jupyter_backend() == expected, (kernel, trame)
    monkeypatch.setattr(scenes, "in_notebook", lambda: True)
    monkeypatch.setattr(scenes, "interactive_available", lambda: True)
    monkeypatch.setenv(scenes.STATIC, "1")
    assert scenes.jupyter_backend() == "static"
    monkeypatch.setenv("PYVISTA_JUPYTER_BACKEND", "client")
    assert scenes.jupyter_backend() == "client"
