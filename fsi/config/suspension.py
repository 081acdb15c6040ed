"""Many particles from one table: the ``[suspension]`` placement.

The ``[[particles]]`` tables are the suspension's kinds (their ``fraction`` the share
of each); :func:`fsi.config.case.from_dict` makes the particle list from them (kinds by
:func:`kind_counts`, lengths by :func:`length_factors`, orientations), and
:func:`place` puts them in the channel without overlap
by random sequential addition: each particle at uniformly random positions until one
keeps ``min_gap`` from the walls, the window's ends (not in a periodic channel) and
every particle placed before it (through the ends too in a periodic channel). A
particle that finds no room in ``ATTEMPTS`` tries is the case's error (too dense for
the gap). Everything is drawn from one ``numpy.random.default_rng(seed)``, so a case
places the same particles every time; the results' case.toml lists them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

import geometries
from fsi.geometry import polygon

ATTEMPTS = 2000  # random positions tried per particle
POLYGON_POINTS = 96  # the outline's points for the overlap test


class PlacementError(ValueError):
    """The particles do not fit (the message says how many did)."""


@dataclass(frozen=True)
class Placed:
    """One placed particle: its outline now, centre and bounding radius [m]."""

    outline: np.ndarray
    center: np.ndarray
    radius: float


def kind_counts(n: int, fractions: Sequence[float]) -> list[int]:
    """``n`` split by ``fractions`` (largest remainders; sums to n)."""
    f = np.asarray(fractions, dtype=float)
    share = n * f / f.sum()
    counts = np.floor(share).astype(int)
    for i in np.argsort(-(share - counts), kind="stable")[: n - counts.sum()]:
        counts[i] += 1
    return [int(c) for c in counts]


def count_for_fraction(area_fraction: float, channel_area: float,
                       kinds: Sequence[geometries.Shape], fractions: Sequence[float],
                       polydispersity: float) -> int:
    """How many particles of the kinds (shares ``fractions``) fill ``area_fraction`` of
    the channel: the mean area with the lengths' spread, E[(1 + s xi)^2] = 1 + s^2."""
    f = np.asarray(fractions, dtype=float) / float(np.sum(fractions))
    mean_area = float(sum(fk * k.area() for fk, k in zip(f, kinds, strict=True)))
    mean_area *= 1.0 + polydispersity**2
    return max(1, round(area_fraction * channel_area / mean_area))


def length_factors(rng: np.random.Generator, n: int, polydispersity: float) -> np.ndarray:
    """1 + s xi, xi standard normal truncated to |xi| <= 2 (redrawn beyond)."""
    xi = rng.standard_normal(n)
    while np.any(bad := np.abs(xi) > 2.0):
        xi[bad] = rng.standard_normal(int(bad.sum()))
    return 1.0 + polydispersity * xi


def place(rng: np.random.Generator, shapes: Sequence[geometries.Shape],
          angles: Sequence[float], length: float, half_height: float, min_gap: float,
          periodic: bool) -> list[np.ndarray]:
    """Centres (2,) for ``shapes`` at ``angles`` [rad] in the channel x in [-L/2, L/2],
    |y| < half_height, by random sequential addition (larger particles first, which
    packs denser); raises :class:`PlacementError` when one finds no room."""
    order = sorted(range(len(shapes)), key=lambda i: -shapes[i].area())
    placed: list[Placed] = []
    centers: list[np.ndarray | None] = [None] * len(shapes)
    shifts = (0.0, -length, length) if periodic else (0.0,)
    for done, i in enumerate(order):
        body = shapes[i].placed(np.zeros(2), angles[i], POLYGON_POINTS)
        lo, hi = body.min(axis=0), body.max(axis=0)
        radius = float(np.sqrt((body**2).sum(axis=1)).max())
        y_lo, y_hi = -half_height + min_gap - lo[1], half_height - min_gap - hi[1]
        if periodic:
            x_lo, x_hi = -0.5 * length, 0.5 * length
        else:
            x_lo, x_hi = -0.5 * length + min_gap - lo[0], 0.5 * length - min_gap - hi[0]
        if y_lo >= y_hi or x_lo >= x_hi:
            raise PlacementError(f"particle {i} does not fit the channel with a gap of "
                                 f"{min_gap:g} m to the walls")
        for _ in range(ATTEMPTS):
            c = np.array([rng.uniform(x_lo, x_hi), rng.uniform(y_lo, y_hi)])
            if _free(body + c, c, radius, placed, shifts, min_gap):
                placed.append(Placed(body + c, c, radius))
                centers[i] = c
                break
        else:
            raise PlacementError(
                f"placed {done} of {len(shapes)} particles: particle {i} found no room in "
                f"{ATTEMPTS} tries (a gap of {min_gap:g} m to the others and the walls); "
                "fewer particles, a lower area fraction or a smaller suspension.min_gap")
    return [c for c in centers if c is not None]


def _free(outline: np.ndarray, c: np.ndarray, radius: float, placed: Sequence[Placed],
          shifts: Sequence[float], min_gap: float) -> bool:
    """Whether ``outline`` keeps ``min_gap`` from every placed particle (and its
    periodic images)."""
    if not placed:
        return True
    centers = np.array([p.center for p in placed])
    radii = np.array([p.radius for p in placed])
    for sx in shifts:
        d = np.hypot(centers[:, 0] + sx - c[0], centers[:, 1] - c[1])
        for j in np.nonzero(d < radii + radius + min_gap)[0]:
            other = placed[j].outline + (sx, 0.0)
            if polygon.distance(outline, other) < min_gap:
                return False
    return True
