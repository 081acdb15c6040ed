"""A one-line progress bar: steps, simulated time, wall time and ETA."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO


class Progress:
    """Redraws at most every ``interval`` seconds; silent when disabled. Not on a
    terminal: a line at every tenth of the run, and at least every ``log_interval``
    seconds of wall time."""

    def __init__(self, end: float, enabled: bool = True, stream: TextIO | None = None,
                 interval: float = 0.5, log_interval: float = 60.0) -> None:
        self.end = end
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.interval = interval
        self.log_interval = log_interval
        self.start = time.perf_counter()
        self.last = -1e9
        # not a terminal (a log file, CI): one line per 10 % instead of redrawing
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.next_tenth = 0

    def update(self, step: int, t: float, extra: str = "", force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        frac = min(1.0, t / self.end) if self.end > 0 else 1.0
        if not self.tty:
            if (frac * 10 + 1e-9 < self.next_tenth and not force
                    and now - self.last < self.log_interval):
                return
            self.next_tenth = max(self.next_tenth, int(frac * 10 + 1e-9) + 1)
        elif not force and now - self.last < self.interval:
            return
        self.last = now
        wall = now - self.start
        eta = wall * (1 - frac) / frac if frac > 0 else float("nan")
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        line = (f"[{bar}] step {step}  t = {t:.4g}/{self.end:.4g} s  "
                f"wall {wall:.0f} s  ETA {eta:.0f} s {extra}")
        self.stream.write(f"\r{line}   " if self.tty else line + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


class StepWatch:
    """When one step runs long: due() gives its wall time once it passes ``after``
    seconds, then again every ``every`` seconds, else None."""

    def __init__(self, after: float = 60.0, every: float = 60.0,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.after = after
        self.every = every
        self.clock = clock
        self.start()

    def start(self) -> None:
        self.t0 = self.clock()
        self.said = -float("inf")

    def due(self) -> float | None:
        now = self.clock()
        if now - self.t0 < self.after or now - self.said < self.every:
            return None
        self.said = now
        return now - self.t0
