"""Wall-clock limits and stop requests: where a run ends cleanly instead of spinning.

One :class:`Guard` per run. It holds the limit per step (``time.max_wall_per_step``;
0: automatic, 50 times the median of the first three steps, at least 60 s, and one
hour until those are measured), the limit for the whole run (``--max-wall``) and a
stop request (SIGINT, SIGTERM). The solid's Newton solve and the strong coupling's
iterations ask :meth:`Guard.expired`; the step then fails, the particles go back to
t_n, and the run stops with :meth:`Guard.reason`, its results and checkpoint kept.
Under MPI the ranks agree on it (an allreduce at every coupling iteration and step
start; the solid's own Newton, replicated per rank, only checks in serial runs).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

from mpi4py import MPI


class Guard:
    """Time limits [s] and a stop request for one run."""

    AUTO_FACTOR = 50.0  # automatic step limit: this times the first steps' median
    AUTO_MIN = 60.0  # s, at least
    UNMEASURED = 3600.0  # s, until the first steps are measured

    def __init__(self, comm: MPI.Comm, per_step: float = 0.0, whole_run: float = 0.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.comm = comm
        self.per_step = per_step
        self.whole_run = whole_run
        self.clock = clock
        self.started = clock()
        self.step_started = self.started
        self.first_steps: list[float] = []
        self._stepping = False  # a step has started
        self.request: str | None = None  # "SIGINT", "SIGTERM": stop at the next safe point
        self.why: str | None = None

    def step_limit(self) -> float:
        if self.per_step > 0:
            return self.per_step
        if len(self.first_steps) < 3:
            return self.UNMEASURED
        return max(self.AUTO_MIN, self.AUTO_FACTOR * statistics.median(self.first_steps))

    def start_step(self) -> None:
        now = self.clock()
        if len(self.first_steps) < 3 and self._stepping:
            self.first_steps.append(now - self.step_started)
        self.step_started = now
        self._stepping = True

    def _local(self, step: bool = True) -> str | None:
        now = self.clock()
        if self.request is not None:
            return f"interrupted ({self.request})"
        if self.whole_run > 0 and now - self.started > self.whole_run:
            return f"the run reached its wall-clock limit --max-wall = {self.whole_run:g} s"
        limit = self.step_limit()
        if step and self._stepping and now - self.step_started > limit:
            which = ("time.max_wall_per_step" if self.per_step > 0 else
                     "the automatic step limit (50 x the first steps; set "
                     "time.max_wall_per_step)")
            return (f"the step has run {now - self.step_started:.3g} s, over {which} = "
                    f"{limit:.3g} s: its solver is not converging; a smaller time.dt may help")
        return None

    def expired(self, collective: bool = True, step: bool = True) -> bool:
        """Whether to stop now; ``collective``: every rank calls it here (an allreduce
        makes them agree), else only a serial run may stop (no rank may leave alone);
        ``step``: the step's own limit counts (not between steps)."""
        why = self._local(step)
        if self.comm.size > 1:
            if not collective:
                return False
            whys = self.comm.allgather(why)
            why = next((w for w in whys if w is not None), None)
        if why is not None:
            self.why = why
        return why is not None

    def reason(self) -> str:
        return self.why or "stopped"


class StepAborted(RuntimeError):
    """A step stopped by the :class:`Guard` (the message says why)."""
