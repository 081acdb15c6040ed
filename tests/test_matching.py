"""match_points: the same points up to round-off, in any order, also across grid lines."""

from __future__ import annotations

import numpy as np

from fsi.geometry.matching import match_points


def test_permuted_points_with_round_off_match_exactly():
    rng = np.random.default_rng(3)
    ref = rng.random((500, 2)) * [0.04, 0.02] - [0.02, 0.01]
    perm = rng.permutation(len(ref))
    query = ref[perm] + rng.normal(scale=1e-15, size=ref.shape)  # ~ 1e-13 of the span
    iq, ir = match_points(query, ref)
    assert iq.dtype == ir.dtype == np.int64
    assert np.array_equal(np.sort(iq), np.arange(len(ref)))
    assert np.array_equal(ir, perm[iq])


def test_far_points_are_skipped():
    ref = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.3, 0.7]])
    tol = 1e-9  # rel_tol * span
    query = np.array([
        [5.0, 5.0],  # outside the reference box
        [0.5, 0.5],  # inside it, near nothing
        [0.3 + 3 * tol, 0.7],  # three grid cells away from a point
        [0.3 + 1.2 * tol, 0.7],  # in the neighbouring cell, but farther than tol
        [0.3 + 0.8 * tol, 0.7 + 0.5 * tol],  # within tol (sqrt(0.89) tol)
        [1.0, 1.0],
    ])
    iq, ir = match_points(query, ref)
    assert iq.tolist() == [4, 5]
    assert ir.tolist() == [4, 2]


def test_points_across_a_grid_line_match():
    """A reference point just below a cell boundary of the quantisation grid and its
    copy just above it (in x, in y, in both): different cells, still matched."""
    tol = 1e-9
    corner = np.array([[0.0, 0.0], [1.0, 1.0]])  # fixes the grid: origin 0, cell tol
    edge = (np.round(np.array([0.3, 0.6]) / tol) + 0.5) * tol  # a grid line in x and y
    eps = 0.05 * tol
    ref = np.vstack([corner, edge - [eps, 0.0], edge + [0.0, 10 * tol] - [0.0, eps],
                     edge + [20 * tol, 20 * tol] - eps])
    query = np.vstack([ref[2] + [2 * eps, 0.0], ref[3] + [0.0, 2 * eps], ref[4] + 2 * eps])
    cells = lambda p: np.round(p / tol)  # noqa: E731
    assert np.all(np.any(cells(query) != cells(ref[2:]), axis=1))  # really across
    assert np.array_equal(cells(query[2]) - cells(ref[4]), [1, 1])  # a diagonal neighbour
    iq, ir = match_points(query[::-1], ref)
    assert iq.tolist() == [0, 1, 2]
    assert ir.tolist() == [4, 3, 2]


def test_empty_inputs():
    pts = np.array([[0.0, 0.0], [1.0, 2.0]])
    for q, r in ((np.zeros((0, 2)), pts), (pts, np.zeros((0, 2))),
                 (np.zeros((0, 2)), np.zeros((0, 2)))):
        iq, ir = match_points(q, r)
        assert len(iq) == len(ir) == 0
        assert iq.dtype == ir.dtype == np.int64
    # a single reference point (zero span): matched by itself, others skipped
    iq, ir = match_points(np.array([[1.0, 2.0], [1.0, 2.5]]), np.array([[1.0, 2.0]]))
    assert iq.tolist() == [0] and ir.tolist() == [0]
