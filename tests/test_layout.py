"""fsi.geometry.layout: the one geometry check (case file and running coupler)."""

from __future__ import annotations

import numpy as np

from fsi.geometry.layout import LayoutProblem, problems


def box(cx: float, cy: float, a: float = 1.0, b: float = 0.5) -> np.ndarray:
    """Counter-clockwise rectangle 2a x 2b centred at (cx, cy)."""
    return np.array([[cx - a, cy - b], [cx + a, cy - b], [cx + a, cy + b], [cx - a, cy + b]])


def bowtie(cx: float, cy: float) -> np.ndarray:
    """A quadrilateral whose edges 0 and 2 cross at (cx, cy)."""
    return np.array([[cx - 1, cy - 1], [cx + 1, cy + 1], [cx + 1, cy - 1], [cx - 1, cy + 1]])


H, X0, X1, GAP = 5.0, -10.0, 10.0, 0.2


def kinds(found: list[LayoutProblem]) -> list[tuple[str, tuple[int, ...]]]:
    return [(q.kind, q.particles) for q in found]


def test_clean_layout_has_no_problems():
    loops = [box(-4.0, 0.0), box(4.0, 2.0), box(0.0, -3.0)]
    assert problems(loops, H, X0, X1, GAP, self_crossing=True) == []


def test_self_crossing_only_when_asked():
    loops = [box(-4.0, 0.0), bowtie(4.0, 0.0)]
    assert problems(loops, H, X0, X1, GAP) == []
    found = problems(loops, H, X0, X1, GAP, self_crossing=True)
    assert kinds(found) == [("self_crossing", (1,))]
    assert found[0].point == (3.0, -1.0)  # first point of the first crossing edge
    assert "crosses itself" in str(found[0])


def test_self_crossing_of_the_vertices_with_strides():
    # the loop alternates vertices and midpoints: with all points it is a simple
    # polygon, its vertices lp[0::2] (a bow-tie) cross
    lp = np.array([[0.0, 0.0], [-1.0, 3.0], [2.0, 2.0], [3.0, 1.0],
                   [2.0, 0.0], [1.0, 1.0], [0.0, 2.0], [0.5, 1.0]])
    assert not problems([lp], H, X0, X1, GAP, self_crossing=True)
    found = problems([lp], H, X0, X1, GAP, self_crossing=True, strides=(1, 2))
    assert kinds(found) == [("self_crossing", (0,))]


def test_too_close_and_overlap():
    near = [box(-1.1, 0.0), box(1.0, 0.0)]  # 0.1 apart
    found = problems(near, H, X0, X1, GAP)
    assert kinds(found) == [("too_close", (0, 1))]
    assert found[0].point[0] == 0.0  # particle 1's point nearest particle 0
    assert "0.1 m apart" in found[0].description
    assert problems(near, H, X0, X1, 0.09) == []
    over = [box(0.0, 0.0), box(0.5, 0.2), box(6.0, 0.0)]
    assert kinds(problems(over, H, X0, X1, GAP)) == [("too_close", (0, 1))]


def test_wall_and_window():
    loops = [box(0.0, 4.25), box(0.0, -4.6), box(-9.0, 0.0), box(8.9, -2.0), box(30.0, 0.0)]
    found = problems(loops, H, X0, X1, GAP)
    assert kinds(found) == [("wall", (1,)), ("window", (2,)), ("window", (3,)),
                            ("window", (4,))]
    assert found[0].point[1] == -5.1
    assert found[1].point[0] == -10.0 and found[2].point[0] == 9.9
    # the wall at +h: just inside the gap
    assert kinds(problems([box(0.0, 4.35)], H, X0, X1, GAP)) == [("wall", (0,))]


def test_order_is_the_coupler_order():
    """Self-crossings, then pairs, then each particle's wall/window."""
    loops = [box(0.0, 4.6), box(0.5, 4.6), bowtie(5.0, 0.0)]
    found = problems(loops, H, X0, X1, GAP, self_crossing=True)
    assert [q.kind for q in found] == ["self_crossing", "too_close", "wall", "wall"]
