"""Progress of a run (steps, simulated time, wall time and ETA) and of a study's cases.

On a terminal and in a Jupyter notebook the bar is tqdm's (its widget bar in a notebook,
when ipywidgets is installed); in a log (not a terminal) it is one line per tenth of the
run."""

from __future__ import annotations

import importlib.util
import sys
import time
from collections.abc import Callable
from typing import Any, TextIO


def in_notebook() -> bool:
    """Whether this is a Jupyter kernel (IPython's kernel app), without importing IPython."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None  # type: ignore[attr-defined]
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


def _widgets() -> bool:
    return importlib.util.find_spec("ipywidgets") is not None


BAR_FORMAT = ("{desc} {percentage:3.0f}%|{bar}| t = {n:.4g}/{total:.4g} s  "
              "wall {elapsed}  ETA {remaining} {postfix}")


class Progress:
    """A bar redrawn at most every ``interval`` seconds (tqdm, on a terminal or in a
    notebook); silent when disabled. Not on a terminal: a line at every tenth of the run,
    and at least every ``log_interval`` seconds of wall time."""

    def __init__(self, end: float, enabled: bool = True, stream: TextIO | None = None,
                 interval: float = 0.5, log_interval: float = 60.0) -> None:
        self.end = end
        self.enabled = enabled
        # a notebook's own bar (a widget) when no stream is asked for
        self.notebook = enabled and stream is None and in_notebook()
        self.stream = stream if stream is not None else sys.stderr
        self.interval = interval
        self.log_interval = log_interval
        self.start = time.perf_counter()
        self.last = -1e9
        # not a terminal (a log file, CI): one line per 10 % instead of redrawing
        self.tty = self.notebook or bool(getattr(self.stream, "isatty", lambda: False)())
        self.next_tenth = 0
        self.bar: Any = None  # the tqdm bar, made at the first update

    def _make_bar(self) -> Any:
        kwargs: dict[str, Any] = {"total": self.end, "bar_format": BAR_FORMAT,
                                  "mininterval": self.interval, "leave": True}
        if self.notebook and _widgets():
            from tqdm.notebook import tqdm as notebook_tqdm

            return notebook_tqdm(**kwargs)
        from tqdm import tqdm

        return tqdm(file=self.stream, dynamic_ncols=True, **kwargs)

    def update(self, step: int, t: float, extra: str = "", force: bool = False) -> None:
        if not self.enabled:
            return
        if self.tty:
            if self.bar is None:
                self.bar = self._make_bar()
            self.bar.set_description_str(f"step {step}", refresh=False)
            self.bar.set_postfix_str(extra, refresh=False)
            self.bar.update(max(0.0, min(t, self.end)) - self.bar.n)
            if force:
                self.bar.refresh()
            return
        now = time.perf_counter()
        frac = min(1.0, t / self.end) if self.end > 0 else 1.0
        if (frac * 10 + 1e-9 < self.next_tenth and not force
                and now - self.last < self.log_interval):
            return
        self.next_tenth = max(self.next_tenth, int(frac * 10 + 1e-9) + 1)
        self.last = now
        wall = now - self.start
        eta = wall * (1 - frac) / frac if frac > 0 else float("nan")
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        line = (f"[{bar}] step {step}  t = {t:.4g}/{self.end:.4g} s  "
                f"wall {wall:.0f} s  ETA {eta:.0f} s {extra}")
        self.stream.write(line + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class CaseBar:
    """A study's cases as a notebook's widget bar (done of total, the last case's line as
    its postfix); nothing outside a notebook, where the study's lines say the same."""

    def __init__(self, total: int, done: int = 0, enabled: bool = True) -> None:
        self.bar: Any = None
        if enabled and in_notebook() and _widgets():
            from tqdm.notebook import tqdm as notebook_tqdm

            self.bar = notebook_tqdm(total=total, initial=done, desc="study", leave=True)

    def finished(self, line: str) -> None:
        """One more case finished; ``line`` says how."""
        if self.bar is not None:
            self.bar.set_postfix_str(line, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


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
