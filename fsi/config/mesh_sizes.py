"""The fluid mesh sizes a case leaves at 0 (automatic), from its particles and channel.

The sizes scale with the geometry, so a case needs no ``[mesh]`` table whatever its
units of length (``docs/performance.md``, "Mesh defaults", measures them):

- ``size_near`` = min over the particles of (perimeter / 64, short axis / 4): 64
  interface edges on each boundary and four elements through a slender one;
- ``size_far`` = min(channel height, window length) / 8, at least ``size_near``;
- ``refine_distance`` = (size_far - size_near) / ``growth``: the element size grows
  linearly with the distance from the particles by ``growth`` (0.25: an element a
  quarter of its distance to the particle) up to ``size_far``, so a wide channel is
  graded all the way to its walls. A particle's disturbance decays with the distance
  r and its velocity gradient as 1/r^2, so a size proportional to r resolves it to
  the same relative accuracy everywhere.

A key given in the case (non-zero) is kept as it is.
"""

from __future__ import annotations

from collections.abc import Sequence

EDGES_PER_BOUNDARY = 64
ELEMENTS_THROUGH = 4  # across a particle's short axis
ELEMENTS_ACROSS = 8  # across the channel (the smaller of its height and window length)


def automatic(near: float, far: float, distance: float, growth: float,
              perimeters: Sequence[float], short_axes: Sequence[float], height: float,
              length: float) -> tuple[float, float, float]:
    """(size_near, size_far, refine_distance) [m], each given value (> 0) kept and each
    0 replaced by its automatic value (the module's rules)."""
    if near <= 0.0:
        near = min(min(P / EDGES_PER_BOUNDARY for P in perimeters),
                   min(b / ELEMENTS_THROUGH for b in short_axes))
    if far <= 0.0:
        far = max(near, min(height, length) / ELEMENTS_ACROSS)
    if distance <= 0.0:
        distance = max(far - near, 0.0) / growth
    return near, far, distance
