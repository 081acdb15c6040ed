"""What a run did: the summary ``fsi run`` and :func:`fsi.app.runner.run_case` return."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class RunSummary:
    steps: int
    time: float
    wall: float
    stopped: str | None
    dt_stable: float | None
    timings: dict[str, float]
    retaken: int = 0  # adaptive: steps taken again shorter (error estimate or failure)
