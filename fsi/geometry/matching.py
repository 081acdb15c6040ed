"""Matching points that are the same up to round-off (interface nodes <-> loop points)."""

from __future__ import annotations

import numpy as np


def match_points(query: np.ndarray, ref: np.ndarray, rel_tol: float = 1e-9
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Indices (iq, ir) with |query[iq] - ref[ir]| <= rel_tol * size of ``ref``.

    Quantises both point sets on a grid of that size and looks the keys up in a
    sorted array (the neighbouring cells too, for round-off across a grid line).
    Query points away from every reference point are skipped.
    """
    if len(query) == 0 or len(ref) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    lo = ref.min(axis=0)
    span = float(np.ptp(ref, axis=0).max()) or 1.0
    tol = rel_tol * span
    inside = np.all((query >= lo - tol) & (query <= ref.max(axis=0) + tol), axis=1)
    cand = np.nonzero(inside)[0]

    def key(p: np.ndarray) -> np.ndarray:
        k = np.round((p - lo) / tol).astype(np.int64) + 1
        return k[:, 0] * (1 << 31) + k[:, 1]

    rk = key(ref)
    order = np.argsort(rk)
    srk = rk[order]
    qk = key(query[cand])
    best = np.full(len(cand), -1, dtype=np.int64)
    # the exact cell first, then its 8 neighbours (round-off across a grid line)
    for dx, dy in [(0, 0), (-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]:
        todo = best < 0
        if not todo.any():
            break
        k = qk[todo] + dx * (1 << 31) + dy
        pos = np.clip(np.searchsorted(srk, k), 0, len(srk) - 1)
        found = srk[pos] == k
        idx = np.nonzero(todo)[0][found]
        r = order[pos[found]]
        close = ((query[cand[idx]] - ref[r]) ** 2).sum(-1) <= tol**2
        best[idx[close]] = r[close]
    hit = best >= 0
    return cand[hit], best[hit]
