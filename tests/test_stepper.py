"""The time stepper without FEM (fsi.simulation.stepper): landing on the field output
times and on the end time, the adaptive controller's decisions on a fake step's error
sequence, and the local error estimate on synthetic trajectories."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from fsi.config.case import Output, Time
from fsi.simulation.stepper import StepFailed, TimeStepper, local_error

TOL = 1e-3


@dataclass
class FakeStep:
    """Takes any step; its estimates (or failures) are ``outcomes``, one per try."""

    outcomes: list[float | StepFailed]
    taken: list[float] = field(default_factory=list)
    calls: list[str] = field(default_factory=list)
    estimate: float = np.nan

    def keep(self) -> None:
        self.calls.append("keep")

    def take(self, dt: float) -> None:
        self.calls.append("take")
        self.taken.append(dt)
        outcome = self.outcomes.pop(0)
        if isinstance(outcome, StepFailed):
            raise outcome
        self.estimate = outcome

    def error(self, dt: float) -> float:
        self.calls.append("error")
        return self.estimate

    def undo(self) -> None:
        self.calls.append("undo")

    def forget(self) -> None:
        self.calls.append("forget")


def stepper(dt: float = 1.0, end: float = 100.0, adaptive: bool = True, every: int = 0,
            fields: bool = False, **time: float) -> TimeStepper:
    return TimeStepper(Time(dt=dt, end=end, adaptive=adaptive, tolerance=TOL, **time),
                       Output(every=every, fields=fields))


def run(clock: TimeStepper, outcomes: list[float | StepFailed]) -> FakeStep:
    step = FakeStep(list(outcomes))
    while step.outcomes:
        clock.advance(step)
    return step


def failed(retake: bool = True) -> StepFailed:
    return StepFailed(RuntimeError("solver diverged"), retake=retake)


def test_fixed_steps_land_on_the_end_time():
    """time.dt = 0.3 to 1.0: three steps of 0.3 and a last one of 0.1; t and the step
    count move with each, dt_prev is the last step."""
    clock = stepper(dt=0.3, end=1.0, adaptive=False)
    step = run(clock, [0.0] * 4)
    assert step.taken[:3] == [0.3, 0.3, 0.3]
    assert step.taken[3] == pytest.approx(0.1, rel=1e-12) and step.taken[3] < 0.3
    assert clock.t == pytest.approx(1.0, abs=1e-15)
    assert (clock.step_index, clock.dt_prev) == (4, step.taken[3])
    assert "error" not in step.calls and "keep" not in step.calls  # fixed: no estimate


def test_last_step_lands_exactly():
    """A remainder a hair under dt is the step (it lands on the end exactly); one below
    1e-9 dt is no step of its own (the run ends there): time.dt."""
    clock = stepper(dt=0.25, end=1.0, adaptive=False)
    clock.t = 1.0 - 0.25 * (1.0 - 1e-12)
    assert clock.next_dt() == 1.0 - clock.t < 0.25
    clock.t = 1.0 - 1e-12
    assert clock.next_dt() == 0.25


def test_fields_due_every_steps_when_fixed():
    clock = stepper(dt=0.5, adaptive=False, every=3, fields=True)
    due = []
    for _ in range(7):
        due.append(clock.fields_due())
        clock.advance(FakeStep([0.0]))
    assert due == [True, False, False, True, False, False, True]
    assert clock.output_interval() == 0.0
    assert not stepper(adaptive=False, every=3, fields=False).fields_due()


def test_adaptive_steps_land_on_the_output_times_and_the_end():
    """Fields every 4 x 0.25 s: steps 0.25 and 0.5 (grown 2x), then shortened to 0.25 to
    land on t = 1; the next step keeps the one the controller had asked for (1.0), lands
    on 2; the last is cut to land on the end, 3."""
    clock = stepper(dt=0.25, end=3.0, every=4, fields=True)
    assert clock.output_interval() == 1.0
    due = [clock.fields_due()]
    step = FakeStep([1e-12] * 5)
    for _ in range(5):
        clock.advance(step)
        due.append(clock.fields_due())
    assert step.taken == [0.25, 0.5, 0.25, 1.0, 1.0]
    assert clock.t == 3.0 and clock.step_index == 5
    assert due == [True, False, False, True, True, True]


def test_controller_grows_shrinks_and_retakes():
    """The controller on a fake error sequence, with each step size exact."""
    clock = stepper(dt=1.0)
    step = run(clock, [
        1e-12,  # 1.0 accepted, grows by the cap 2
        TOL / 8.0,  # 2.0 accepted, grows by 0.8 (tol/err)^(1/3) = 1.6
        10 * TOL,  # 3.2 rejected: shrinks by 0.9 tol/err = 0.09, bounded to 0.1
        1e-12,  # 0.32 accepted: no growth right after a retake
        1e-12,  # 0.32 accepted, grows 2x
        failed(),  # 0.64 fails: retaken at 0.25 dt
        TOL,  # 0.16 accepted: 0.8 x
        2 * TOL,  # 0.128 rejected: 0.9 x 0.5 = 0.45
        1e-12,  # 0.0576 accepted (no growth)
    ])
    expected = [1.0, 2.0, 3.2, 0.32, 0.32, 0.64, 0.16, 0.128, 0.0576]
    assert step.taken == pytest.approx(expected, rel=1e-12, abs=0)
    assert clock.dt_next == pytest.approx(0.0576, rel=1e-12)
    assert clock.t == pytest.approx(1.0 + 2.0 + 0.32 + 0.32 + 0.16 + 0.0576, rel=1e-12)
    assert clock.step_index == 6  # the three retaken tries do not count
    assert clock.dt_prev == pytest.approx(0.0576, rel=1e-12)
    assert [why for _, why in clock.rejected] == [
        "error estimate 0.01 > 0.001", "failed (solver diverged)",
        "error estimate 0.002 > 0.001"]
    assert [t for t, _ in clock.rejected] == pytest.approx([3.0, 3.64, 3.8], rel=1e-12)
    assert clock.local_errors == [1e-12, TOL / 8.0, 1e-12, 1e-12, TOL, 1e-12]
    # a rejected step is undone and forgotten; a failed one (already undone) forgotten
    assert step.calls.count("undo") == 2 and step.calls.count("forget") == 3


def test_controller_growth_bounds_and_dt_max():
    """Growth at most time.dt_max; after a step accepted at dt_min, dt_min."""
    clock = stepper(dt=1.0, dt_max=1.5)
    run(clock, [1e-12])
    assert clock.dt_next == 1.5
    clock = stepper(dt=1.0, dt_min=0.1)
    step = run(clock, [100 * TOL, 100 * TOL, 1e-12])
    # rejected at 1.0 (0.9 x 0.01 -> bounded to 0.1 x = dt_min), accepted at dt_min
    # whatever its estimate; the next step at least dt_min
    assert step.taken == pytest.approx([1.0, 0.1, 0.1], rel=1e-12)
    assert clock.local_errors == [100 * TOL, 1e-12]


def test_failure_at_dt_min_or_final_stops():
    """A failure at dt_min (default time.dt / 1000) is raised, as is one that may not be
    retaken (a stop, a guard); the clock stays at t_n."""
    clock = stepper(dt=1.0)
    assert clock.dt_min == 1e-3
    step = FakeStep([failed()] * 6)
    with pytest.raises(StepFailed):
        clock.advance(step)
    # 1, 0.25, 0.0625, 0.015625, 0.00390625, then 0.25 x that < dt_min: dt_min, fails
    assert step.taken == pytest.approx([1.0, 0.25, 0.0625, 0.015625, 0.00390625, 1e-3],
                                       rel=1e-12)
    with pytest.raises(StepFailed):
        clock.advance(FakeStep([failed()]))
    assert clock.rejected[-1][1] == "failed (solver diverged)" and len(clock.rejected) == 5
    assert (clock.t, clock.step_index, clock.dt_prev) == (0.0, 0, None)
    final = stepper(dt=1.0)
    with pytest.raises(StepFailed):
        final.advance(FakeStep([failed(retake=False)]))
    assert final.rejected == []


def bathe_step(q, v, t0: float, dt: float):
    """The Bathe-like rule q1 = q0 + dt/3 (v0 + vh + v1) on exact velocities."""
    v0, vh, v1 = v(t0), v(t0 + 0.5 * dt), v(t0 + dt)
    return q(t0) + dt / 3.0 * (v0 + vh + v1), v0, v1


def configurations(t0: float, dt: float):
    """A centre (cos t, sin 2t) / 100 and an angle t + t^2 / 4 + sin t, advanced by the
    Bathe-like rule: (before, after) configurations of one particle of length 0.01."""
    def q(t: float) -> np.ndarray:
        return np.array([np.cos(t) / 100, np.sin(2 * t) / 100, t + t * t / 4 + np.sin(t)])

    def v(t: float) -> np.ndarray:
        return np.array([-np.sin(t) / 100, 2 * np.cos(2 * t) / 100, 1 + t / 2 + np.cos(t)])

    q1, v0, v1 = bathe_step(q, v, t0, dt)
    q0 = q(t0)
    return [(q0[:2], float(q0[2]), v0, 0.01)], [(q1[:2], float(q1[2]), v1, 0.01)]


def test_local_error_falls_8x_per_halving():
    """The estimate of a smooth trajectory advanced by the Bathe-like rule goes as dt^3
    (e_q = dt/6 (2 v_h - v_0 - v_1))."""
    errs = [local_error(*configurations(0.3, dt), dt, gamma=2.0)
            for dt in (0.08, 0.04, 0.02, 0.01)]
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all(np.abs(ratios - 8.0) < 0.25), ratios


def test_local_error_is_the_largest_time_shift():
    """Linear velocities (constant acceleration): the trapezoid is exact, the estimate 0;
    otherwise gamma |e_q| / |v_mid| of the worst particle and coordinate, a slow one
    measured against the floor 0.01 gamma (x its length)."""
    c0, v0, v1 = np.zeros(2), np.array([1.0, 0.0, 0.5]), np.array([3.0, 0.0, 0.5])
    dt = 0.1
    exact = (c0 + dt * 0.5 * (v0[:2] + v1[:2]), dt * 0.5, v1, 1.0)
    assert local_error([(c0, 0.0, v0, 1.0)], [exact], dt, gamma=1.0) == 0.0
    late = (exact[0] + [0.001, 0.0], exact[1], v1, 1.0)  # 1 mm off at mean speed 2
    slow = (np.zeros(2), 1e-4, np.zeros(3), 1.0)  # at rest, turned by 1e-4
    before = [(c0, 0.0, v0, 1.0), (np.zeros(2), 0.0, np.zeros(3), 1.0)]
    err = local_error(before, [late, slow], dt, gamma=1.0)
    # particle 0: 1 x 0.001 / 2; particle 1: 1 x 1e-4 / (0.01 x 1): the larger
    assert err == pytest.approx(1e-2, rel=1e-12)
    err = local_error(before[:1], [late], dt, gamma=1.0)
    assert err == pytest.approx(5e-4, rel=1e-9)
    # at rest, moved 1e-4 m: against the floor 0.01 gamma x its length 0.5 m
    moved = (np.array([1e-4, 0.0]), 0.0, np.zeros(3), 0.5)
    err = local_error([(np.zeros(2), 0.0, np.zeros(3), 0.5)], [moved], dt, gamma=1.0)
    assert err == pytest.approx(2e-2, rel=1e-12)
