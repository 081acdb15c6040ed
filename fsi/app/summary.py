"""What a run did and says: the summary ``fsi run`` and :func:`fsi.app.runner.run_case`
return, and its lines on rank 0."""

from __future__ import annotations

from dataclasses import dataclass

from mpi4py import MPI


@dataclass
class RunSummary:
    steps: int
    time: float
    wall: float
    stopped: str | None
    dt_stable: float | None
    timings: dict[str, float]
    retaken: int = 0  # adaptive: steps taken again shorter (error estimate or failure)


def say(comm: MPI.Comm, text: str) -> None:
    """Print ``text`` on rank 0."""
    if comm.rank == 0:
        print(text, flush=True)
