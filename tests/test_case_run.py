"""The run's bookkeeping (fsi/app/runner.py), without FEM: the turn of particle 0, the
checkpoints' schedule, the signal handler."""

import signal
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from fsi.app.runner import _Checkpoints, _coupling_notes, _SignalStop, _Turn


class OneRank:
    rank = 0

    def bcast(self, value, root=0):
        return value


def test_turn_is_unwrapped_across_pi():
    turn = _Turn()
    assert turn.turned(3.0) == 0.0
    # 3 -> -3 rad is a turn of 2 pi - 6 counter-clockwise, not -6
    assert turn.turned(-3.0) == pytest.approx(np.degrees(2 * np.pi - 6.0))
    assert turn.turn_last == -3.0


def test_checkpoint_every_n_steps():
    ckpt = _Checkpoints(Path("unused"), OneRank(), since=0.0)
    assert [ckpt.take({"step": i}, every=3) for i in range(3)] == [False, False, True]
    assert ckpt.state == {"step": 2}


def test_signals_ask_the_guard_once():
    guard = SimpleNamespace(request=None)
    stop = _SignalStop(guard)
    stop(signal.SIGTERM, None)
    assert guard.request == "SIGTERM"
    stop(signal.SIGINT, None)  # the second: already stopping
    assert (guard.request, stop.count) == ("SIGTERM", 2)


def test_coupling_notes_warn_of_an_unstable_explicit_step():
    rigid_only = SimpleNamespace(flexible=[], strong=False)
    assert _coupling_notes(rigid_only, 1.0) == []
    sim = SimpleNamespace(flexible=[object()], strong=False, dt_stable=0.5,
                          inertia_time=0.125, dt_stable_at_dt=False)
    notes = _coupling_notes(sim, 1.0)
    assert notes[0] == ("explicit coupling: estimated stable time step 0.5 s (interface "
                        "modes; 3 m/R of the rigid modes alone 0.375 s; dt = 1 s)")
    assert len(notes) == 2 and notes[1].startswith("WARNING: dt = 1 s is above")
    sim.dt_stable_at_dt = None  # dt below the stable step: no second line
    assert len(_coupling_notes(sim, 1.0)) == 1
    strong = SimpleNamespace(flexible=[object()], strong=True, split="load",
                             inertia_time=0.125, dt_stable=None)
    assert _coupling_notes(strong, 1.0) == [
        "strong coupling, split 'load' (rigid-mode inertia time m/R 0.125 s; dt = 1 s)"]
