"""Spheroid: symmetry axis ``length`` (along x), equatorial diameter length /
aspect_ratio; prolate when aspect_ratio > 1, oblate when < 1."""

from dataclasses import dataclass

import numpy as np

from geometries.body import Body


@dataclass(frozen=True)
class Spheroid(Body):
    name = "spheroid"

    def _ab(self) -> tuple[float, float]:
        return 0.5 * self.length, 0.5 * self.diameter

    def volume(self) -> float:
        a, b = self._ab()
        return float(4.0 / 3.0 * np.pi * a * b * b)

    def inertia(self) -> np.ndarray:
        a, b = self._ab()
        V = self.volume()
        return np.array([0.4 * V * b * b, 0.2 * V * (a * a + b * b), 0.2 * V * (a * a + b * b)])

    def inside(self, p: np.ndarray) -> np.ndarray:
        a, b = self._ab()
        return (p[:, 0] / a) ** 2 + (p[:, 1] ** 2 + p[:, 2] ** 2) / b**2 < 1.0

    def reach(self, n: np.ndarray) -> np.ndarray:
        a, b = self._ab()
        return np.sqrt(a * a * n[:, 0] ** 2 + b * b * (n[:, 1] ** 2 + n[:, 2] ** 2))

    def build(self, occ: object) -> int:
        a, b = self._ab()
        tag = int(occ.addSphere(0.0, 0.0, 0.0, 1.0))  # type: ignore[attr-defined]
        occ.dilate([(3, tag)], 0.0, 0.0, 0.0, a, b, b)  # type: ignore[attr-defined]
        return tag
