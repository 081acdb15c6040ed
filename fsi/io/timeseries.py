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


def half_turn_time(t: np.ndarray, angle: np.ndarray, rate: np.ndarray | None = None
                   ) -> float:
    """First time the angle has changed by pi from its start: linear interpolation
    between the rows, or, given the angular velocity ``rate`` of each row, the cubic
    Hermite interpolant's crossing (third order: long adaptive steps stay accurate)."""
    turned = np.abs(angle - angle[0])
    idx = np.nonzero(turned >= np.pi)[0]
    if len(idx) == 0:
        return float("nan")
    i = idx[0]
    if rate is None:
        return float(np.interp(np.pi, turned[i - 1 : i + 1], t[i - 1 : i + 1]))
    sign = 1.0 if angle[i] >= angle[0] else -1.0
    t0, t1 = float(t[i - 1]), float(t[i])
    h = t1 - t0
    y0, y1 = float(turned[i - 1]), float(turned[i])
    m0, m1 = sign * float(rate[i - 1]) * h, sign * float(rate[i]) * h

    def hermite(s: float) -> float:
        return ((2 * s**3 - 3 * s**2 + 1) * y0 + (s**3 - 2 * s**2 + s) * m0
                + (-2 * s**3 + 3 * s**2) * y1 + (s**3 - s**2) * m1)

    lo, hi = 0.0, 1.0  # hermite(0) < pi <= hermite(1): bisect
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if hermite(mid) < np.pi else (lo, mid)
    return t0 + 0.5 * (lo + hi) * h
