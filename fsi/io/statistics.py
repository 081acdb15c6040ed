"""Time averages of a run's series with their standard error (batch means); numpy only
(the study runner reads results without the engine)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Average:
    """A time average and its standard error (batch means), past ``since``."""

    mean: float
    error: float
    since: float  # the strain the average starts at
    batches: int


def averages(strain: np.ndarray, values: np.ndarray, transient: float = 0.2,
             batches: int = 10) -> Average:
    """The mean of ``values`` past the first ``transient`` of the strain range and its
    standard error from ``batches`` batch means (their standard deviation over
    sqrt(batches): correlated samples counted as the independent batches they make).
    Fewer than ``batches`` samples: one sample a batch."""
    strain, values = np.asarray(strain, float), np.asarray(values, float)
    since = float(strain[0] + transient * (strain[-1] - strain[0])) if len(strain) else 0.0
    keep = values[strain >= since]
    if len(keep) == 0:
        return Average(float("nan"), float("nan"), since, 0)
    b = min(batches, len(keep))
    means = np.array([chunk.mean() for chunk in np.array_split(keep, b)])
    error = float(means.std(ddof=1) / np.sqrt(b)) if b > 1 else float("nan")
    return Average(float(keep.mean()), error, since, b)
