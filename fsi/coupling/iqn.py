"""Interface quasi-Newton with inverse Jacobian from a least-squares model (IQN-ILS).

Degroote, Bathe & Vierendeels (2009). For the fixed point x = H(x) with residual
r = H(x) - x, the differences of the residuals and of the H values collected so far
(in this step and, with ``reuse``, the last few steps) give the update
x_new = H(x_k) + W c with c the least-squares solution of V c = -r_k.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np


class IQNILS:
    """Reused secant columns from past steps are dropped when the residual grows."""

    def __init__(self, reuse: int = 2, first_relaxation: float = 1.0) -> None:
        self.reuse = reuse
        self.omega = first_relaxation
        self.old: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=max(reuse, 0) or None)
        self.start_step()

    def start_step(self) -> None:
        self.r_hist: list[np.ndarray] = []
        self.h_hist: list[np.ndarray] = []

    def end_step(self) -> None:
        """Keep this step's difference matrices for the following steps."""
        if self.reuse > 0 and len(self.r_hist) > 1:
            V = np.column_stack([self.r_hist[-1] - r for r in self.r_hist[:-1]])
            W = np.column_stack([self.h_hist[-1] - h for h in self.h_hist[:-1]])
            self.old.appendleft((V, W))

    def checkpoint(self) -> dict[str, Any]:
        """The secant pairs kept from past steps (between steps this is all it holds)."""
        return {"old": [(V.copy(), W.copy()) for V, W in self.old]}

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        self.old.clear()
        self.old.extend((np.array(V), np.array(W)) for V, W in state["old"])
        self.start_step()

    def update(self, x: np.ndarray, hx: np.ndarray) -> np.ndarray:
        """Next iterate from the current one and its image H(x)."""
        r = hx - x
        if self.r_hist and np.linalg.norm(r) > np.linalg.norm(self.r_hist[-1]):
            self.old.clear()  # stale secants from earlier steps: continue without them
        self.r_hist.append(r)
        self.h_hist.append(hx)
        cols_v = [self.r_hist[-1] - ri for ri in self.r_hist[:-1]]
        cols_w = [self.h_hist[-1] - hi for hi in self.h_hist[:-1]]
        for V, W in self.old:
            cols_v += list(V.T)
            cols_w += list(W.T)
        if not cols_v:
            return x + self.omega * r
        V = np.column_stack(cols_v)
        W = np.column_stack(cols_w)
        # drop (nearly) dependent columns through a rank-revealing least squares
        c, *_ = np.linalg.lstsq(V, -r, rcond=1e-10)
        return hx + W @ c
