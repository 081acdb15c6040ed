"""Seams that split the fluid window into strips, which gmsh meshes on parallel threads.

A seam runs from the bottom wall to the top one along a vertical line x = const. Where
the line crosses a particle, the seam enters it at a boundary vertex near the lower
crossing and leaves it at one near the upper crossing, so that the strips on either
side each take one side of that particle's boundary: the fine mesh around a particle
in the middle of the window is shared between the threads. The seam's pieces are the
straight segments between the wall points and those vertices; each must cross no
particle boundary.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fsi.geometry import polygon

__all__ = ["Crossing", "Seam", "find_seams"]


@dataclass(frozen=True)
class Crossing:
    """Particle ``particle``'s boundary vertices (indices into ``loop[0::2]``) where a
    seam enters it from below and leaves it upwards."""

    particle: int
    bottom: int
    top: int


@dataclass(frozen=True)
class Seam:
    """A seam near x = ``x``: the particles it passes through, bottom to top."""

    x: float
    crossings: tuple[Crossing, ...]

    def stations(self, loops: Sequence[np.ndarray], h: float) -> np.ndarray:
        """Its polyline's points (2 m + 2, 2): the bottom wall point, each crossed
        particle's entry and exit vertices, the top wall point."""
        pts = [np.array([self.x, -h])]
        for c in self.crossings:
            v = loops[c.particle][0::2]
            pts += [v[c.bottom], v[c.top]]
        pts.append(np.array([self.x, h]))
        return np.array(pts)

    def segments(self, loops: Sequence[np.ndarray], h: float) -> list[np.ndarray]:
        """Its straight pieces in the fluid, (2, 2) each, bottom to top."""
        s = self.stations(loops, h)
        return [s[k:k + 2] for k in range(0, len(s), 2)]


def find_seams(loops: Sequence[np.ndarray], lo: float, hi: float, h: float,
               strips: int, clearance: float) -> list[Seam]:
    """Up to ``strips`` - 1 seams in (lo, hi), near its equal divisions: each line
    x = const keeps ``clearance`` from every particle's x-extremes and from the ends,
    crosses each particle it meets (counter-clockwise loops) exactly twice, meets no
    particle another seam meets, and its pieces cross no boundary and keep half the
    clearance from the particles they do not cross. A division with no such line within half a
    strip's width is left out (fewer strips)."""
    width = (hi - lo) / strips
    taken: set[int] = set()
    seams: list[Seam] = []
    boxes = [(float(lp[0::2, 0].min()), float(lp[0::2, 0].max())) for lp in loops]
    step = max(clearance, 1e-3 * width)
    offsets = [0.0] + [s * k * step for k in range(1, int(0.5 * width / step) + 1)
                       for s in (1.0, -1.0)]
    for j in range(1, strips):
        target = lo + j * width
        for d in offsets:
            xs = target + d
            if not lo + clearance < xs < hi - clearance:
                continue
            if seams and xs - seams[-1].x < 2 * clearance:
                continue
            seam = _seam_at(xs, loops, boxes, h, clearance, taken)
            if seam is not None:
                seams.append(seam)
                taken |= {c.particle for c in seam.crossings}
                break
    return seams


def _seam_at(xs: float, loops: Sequence[np.ndarray], boxes: list[tuple[float, float]],
             h: float, clearance: float, taken: set[int]) -> Seam | None:
    """The seam along x = ``xs``, or None where it is not allowed (:func:`find_seams`)."""
    crossings: list[tuple[float, Crossing]] = []
    for k, (xmin, xmax) in enumerate(boxes):
        if xs < xmin - clearance or xs > xmax + clearance:
            continue
        if not xmin + clearance < xs < xmax - clearance or k in taken:
            return None
        v = loops[k][0::2]
        if _signed_area(v) <= 0.0:  # the strips take a counter-clockwise loop's sides
            return None
        side = v[:, 0] > xs
        edges = np.flatnonzero(side != np.roll(side, -1))  # edge i: vertex i -> i + 1
        if len(edges) != 2:
            return None
        n = len(v)
        ends = [(i, (i + 1) % n) for i in edges]
        # each crossing's vertex: the edge's end nearer the line
        picks = [a if abs(v[a, 0] - xs) <= abs(v[b, 0] - xs) else b for a, b in ends]
        # which crossing is the lower: the edges' heights where they meet the line
        at = [v[a, 1] + (xs - v[a, 0]) / (v[b, 0] - v[a, 0]) * (v[b, 1] - v[a, 1])
              for a, b in ends]
        bottom, top = (picks[0], picks[1]) if at[0] < at[1] else (picks[1], picks[0])
        if v[bottom, 1] >= v[top, 1]:
            return None
        crossings.append((float(v[bottom, 1]), Crossing(k, int(bottom), int(top))))
    crossings.sort(key=lambda c: c[0])
    seam = Seam(float(xs), tuple(c for _, c in crossings))
    st = seam.stations(loops, h)
    if np.any(np.diff(st[:, 1]) <= 0.0):  # particles overlapping in y along the line
        return None
    # the pieces end at vertices off the line: half the clearance from the particles
    # they do not cross, measured from the pieces' own x-range
    lo, hi = float(st[:, 0].min()), float(st[:, 0].max())
    crossed = {c.particle for c in seam.crossings}
    if any(xmax > lo - 0.5 * clearance and xmin < hi + 0.5 * clearance
           for k, (xmin, xmax) in enumerate(boxes) if k not in crossed):
        return None
    polys = [lp[0::2] for lp in loops]
    for seg in seam.segments(loops, h):
        for poly in polys:
            if len(polygon.crossings(seg, poly)):
                return None
    return seam


def _signed_area(v: np.ndarray) -> float:
    """The closed polygon's signed area (> 0 counter-clockwise)."""
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
