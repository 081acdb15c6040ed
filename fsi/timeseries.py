"""The time series of a results directory (timeseries.csv), read without the engine.

Light on purpose (numpy only): the study runner and the animation read results in
processes that never start dolfinx.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np


def read_timeseries(path: str | Path) -> dict[str, np.ndarray]:
    """timeseries.csv as columns of floats ({} without rows); a torn last row (a run
    killed while writing it) is skipped with a warning."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))

    def whole(r: dict[str, str | None]) -> bool:
        try:
            return all(v is not None and v != "" and (float(v) or True) for v in r.values())
        except ValueError:
            return False

    if rows and not whole(rows[-1]):
        print(f"fsi: {path}: skipping a torn last row", file=sys.stderr)
        rows = rows[:-1]
    return {c: np.array([float(r[c]) for r in rows]) for c in (rows[0].keys() if rows else [])}


def half_turn_time(t: np.ndarray, angle: np.ndarray) -> float:
    """First time the angle has changed by pi from its start (linear interpolation)."""
    turned = np.abs(angle - angle[0])
    idx = np.nonzero(turned >= np.pi)[0]
    if len(idx) == 0:
        return float("nan")
    i = idx[0]
    return float(np.interp(np.pi, turned[i - 1 : i + 1], t[i - 1 : i + 1]))
