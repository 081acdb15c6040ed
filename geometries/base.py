"""The particle-shape interface every file in ``geometries/`` implements.

A shape lives in its *body frame*: centred on its centroid, long axis along +x.
It only has to say where its boundary is (``point``) and where its corners are;
sampling, area and moments of inertia follow from that.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fsi.geometry.kinematics import rotation


@dataclass(frozen=True)
class Shape:
    """A closed, counter-clockwise, star-shaped particle outline.

    Subclasses set ``name`` and implement :meth:`point` (boundary position for a
    parameter ``t`` in [0, 1), counter-clockwise) and may list ``corners``
    (values of ``t`` that must be mesh vertices).
    """

    length: float  # long axis [m]
    aspect_ratio: float  # long axis / short axis, >= 1

    name: ClassVar[str] = "shape"
    corners: ClassVar[tuple[float, ...]] = ()

    @property
    def width(self) -> float:
        """Short axis [m]."""
        return self.length / self.aspect_ratio

    def point(self, t: np.ndarray) -> np.ndarray:
        """Boundary points (len(t), 2) for parameters t in [0, 1)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ sampling
    def _fine(self, n: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """Fine parameter grid (including the corners) and its cumulative arc length."""
        t = np.unique(np.concatenate([np.linspace(0.0, 1.0, n + 1), np.asarray(self.corners)]))
        p = self.point(t % 1.0)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        return t, s

    def perimeter(self) -> float:
        """Arc length of the outline [m]."""
        return float(self._fine()[1][-1])

    def parameters(self, n: int) -> np.ndarray:
        """n parameter values, corners included, about equally spaced in arc length."""
        t_f, s_f = self._fine()
        total = s_f[-1]
        cuts = sorted({c % 1.0 for c in self.corners} | {0.0}) if self.corners else [0.0]
        if not self.corners:
            s = np.arange(n) * total / n
            return np.interp(s, s_f, t_f)
        s_cuts = np.interp(cuts + [1.0], t_f, s_f)
        lengths = np.diff(s_cuts)
        counts = np.maximum(1, np.round(n * lengths / total).astype(int))
        out = []
        for k, m in enumerate(counts):
            s = s_cuts[k] + np.arange(m) * lengths[k] / m
            out.append(np.interp(s, s_f, t_f))
        return np.concatenate(out)

    def sample(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Vertices (n, 2) and edge midpoints (n, 2), both exactly on the outline.

        Midpoint k lies on the outline half-way (in arc length) between vertex k
        and vertex k+1, so a quadratic edge through the three points follows the curve.
        """
        t = self.parameters(n)
        t_f, s_f = self._fine()
        s = np.interp(t, t_f, s_f)
        s_next = np.append(s[1:], s_f[-1] + s[0])
        t_mid = np.interp((0.5 * (s + s_next)) % s_f[-1], s_f, t_f)
        return self.point(t % 1.0), self.point(t_mid % 1.0)

    # ------------------------------------------------------------------ integrals
    def _polygon(self) -> np.ndarray:
        t, _ = self._fine(8192)
        return self.point(t[:-1] % 1.0)

    def area(self) -> float:
        """Area [m^2] (per unit depth), from the shoelace formula on a fine polygon."""
        x, y = self._polygon().T
        return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))

    def polar_moment(self) -> float:
        """Polar second moment of area about the centroid, int r^2 dA [m^4]."""
        x, y = self._polygon().T
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        c = x * yn - xn * y
        ixx = np.sum((y**2 + y * yn + yn**2) * c) / 12.0
        iyy = np.sum((x**2 + x * xn + xn**2) * c) / 12.0
        return float(ixx + iyy)

    def placed(self, center: np.ndarray, angle: float, n: int = 256) -> np.ndarray:
        """Outline polygon (n, 2) moved to ``center`` and turned by ``angle`` [rad]."""

        v, _ = self.sample(n)
        return v @ rotation(angle).T + np.asarray(center)
