"""Ellipse: semi-axes length/2 (along x) and length/(2 aspect_ratio)."""

from dataclasses import dataclass

import numpy as np

from geometries.base import Shape


@dataclass(frozen=True)
class Ellipse(Shape):
    name = "ellipse"

    def point(self, t: np.ndarray) -> np.ndarray:
        a, b = 0.5 * self.length, 0.5 * self.width
        phi = 2.0 * np.pi * np.asarray(t)
        return np.column_stack([a * np.cos(phi), b * np.sin(phi)])
