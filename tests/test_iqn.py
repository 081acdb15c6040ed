"""IQN-ILS on linear fixed points x = A x + b: exact in n + 1 iterations, reuse helps,
stale secants are dropped."""

from __future__ import annotations

import numpy as np
import pytest

from fsi.coupling.iqn import IQNILS

N = 8


def problem(radius: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random A (n x n) scaled to the spectral radius ``radius``, random b."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(N, N))
    A *= radius / np.abs(np.linalg.eigvals(A)).max()
    return A, rng.normal(size=N)


def solve(iqn: IQNILS, A: np.ndarray, b: np.ndarray, x: np.ndarray, tol: float,
          max_updates: int = 60) -> tuple[int, np.ndarray, list[float]]:
    """One coupled 'step' as the coupler runs it: the updates until |H(x) - x| <= tol |x*|;
    returns the number of updates, the last iterate and the residual history."""
    xs = np.linalg.solve(np.eye(N) - A, b)
    iqn.start_step()
    history = []
    for updates in range(max_updates + 1):
        hx = A @ x + b
        history.append(float(np.linalg.norm(hx - x) / np.linalg.norm(xs)))
        if history[-1] <= tol:
            iqn.end_step()
            return updates, x, history
        x = iqn.update(x, hx)
    raise AssertionError(f"no convergence in {max_updates} updates: {history[-5:]}")


@pytest.mark.parametrize("radius", [0.5, 0.9, 1.5, 3.0])
def test_linear_fixed_point_in_n_plus_1_iterations(radius: float):
    """Without reuse, at most n + 1 updates (measured: exactly 9 for n = 8, for every
    case here) reach the fixed point to round-off, also where the plain iteration
    diverges (radius > 1)."""
    for seed in range(5):
        A, b = problem(radius, seed)
        xs = np.linalg.solve(np.eye(N) - A, b)
        updates, x, _ = solve(IQNILS(reuse=0), A, b, np.zeros(N), tol=1e-10)
        err = np.abs(x - xs).max() / np.abs(xs).max()
        print(radius, seed, updates, err)
        assert updates <= N + 1
        assert err < 1e-12
    if radius > 1:  # what the acceleration is for: Picard moves away
        x = np.zeros(N)
        for _ in range(N + 1):
            x = A @ x + b
        assert np.linalg.norm(A @ x + b - x) > np.linalg.norm(b)


def nearby_steps(reuse: int) -> list[int]:
    """Twelve steps of slowly changing problems, each started from the last solution."""
    A, b = problem(0.9, 7)
    rng = np.random.default_rng(11)
    E = rng.normal(size=(N, N))
    E /= np.linalg.norm(E, 2)
    e = rng.normal(size=N)
    iqn, x, counts = IQNILS(reuse=reuse), np.zeros(N), []
    for k in range(12):
        updates, x, _ = solve(iqn, A + 0.01 * k * E, b + 0.05 * k * e, x, tol=1e-8)
        counts.append(updates)
    return counts


def test_reuse_across_steps_saves_iterations():
    """Measured updates in 12 steps: 108 without reuse (9 every step), 77 reusing two
    steps, 65 reusing eight."""
    counts = {reuse: nearby_steps(reuse) for reuse in (0, 2, 8)}
    print(counts)
    total = {k: sum(v) for k, v in counts.items()}
    assert counts[0] == [N + 1] * 12
    assert total[2] <= 0.8 * total[0]
    assert total[8] <= total[2]
    assert max(counts[2][1:]) < N + 1


class _KeepAll(IQNILS):
    """The same without dropping the reused secants (for comparison)."""

    def update(self, x: np.ndarray, hx: np.ndarray) -> np.ndarray:
        old = list(self.old)
        out = super().update(x, hx)
        if not self.old:
            self.old.extend(old)
        return out


@pytest.mark.parametrize("reuse", [2, 8])
def test_stale_secants_are_dropped_when_the_residual_grows(reuse: int):
    """Three steps of one problem, then a step of an unrelated one: the old secants send
    the first update astray (the residual grows: measured x1.4e6 with reuse 2, x1.08
    with reuse 8), so they are dropped and the step converges in n + 1 updates, as
    without reuse; keeping them took 10 updates (reuse 2) and more than 29 (reuse 8)."""
    A, b = problem(0.9, 7)
    A2, b2 = problem(0.9, 99)
    results = {}
    for cls in (IQNILS, _KeepAll):
        iqn, x = cls(reuse=reuse), np.zeros(N)
        for k in range(3):
            _, x, _ = solve(iqn, A + 0.01 * k * np.eye(N), b, x, tol=1e-8)
        assert len(iqn.old) == min(reuse, 3)
        iqn.start_step()
        hist = []
        x = np.zeros(N)
        for _ in range(30):
            hx = A2 @ x + b2
            hist.append((float(np.linalg.norm(hx - x)), len(iqn.old)))
            if hist[-1][0] < 1e-10:
                break
            x = iqn.update(x, hx)
        results[cls.__name__] = hist
    print(results)
    drop, keep = results["IQNILS"], results["_KeepAll"]
    grew = next(i for i in range(1, len(drop)) if drop[i][0] > drop[i - 1][0])
    assert drop[grew - 1][1] > 0 and all(n_old == 0 for _, n_old in drop[grew + 1 :])
    assert drop[-1][0] < 1e-10 and len(drop) - 1 <= N + 1
    assert len(keep) - 1 > N + 1
