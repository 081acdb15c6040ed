"""Sphere: diameter ``length`` (aspect ratio 1)."""

from dataclasses import dataclass

import numpy as np

from geometries.body import Body


@dataclass(frozen=True)
class Sphere(Body):
    name = "sphere"

    def volume(self) -> float:
        return float(np.pi / 6.0 * self.length**3)

    def inertia(self) -> np.ndarray:
        r = 0.5 * self.length
        return np.full(3, 0.4 * self.volume() * r**2)

    def inside(self, p: np.ndarray) -> np.ndarray:
        return np.einsum("ij,ij->i", p, p) < (0.5 * self.length) ** 2

    def reach(self, n: np.ndarray) -> np.ndarray:
        return np.full(len(n), 0.5 * self.length)

    def build(self, occ: object) -> int:
        return int(occ.addSphere(0.0, 0.0, 0.0, 0.5 * self.length))  # type: ignore[attr-defined]
