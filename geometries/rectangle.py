"""Rectangle: length along x, length/aspect_ratio along y, sharp corners."""

from dataclasses import dataclass

import numpy as np

from geometries.base import Shape


@dataclass(frozen=True)
class Rectangle(Shape):
    name = "rectangle"
    corners = (0.125, 0.375, 0.625, 0.875)

    def point(self, t: np.ndarray) -> np.ndarray:
        # Square parameterisation: t = 0 at (+a, 0), corners at t = 1/8, 3/8, 5/8, 7/8.
        a, b = 0.5 * self.length, 0.5 * self.width
        phi = 2.0 * np.pi * np.asarray(t)
        c, s = np.cos(phi), np.sin(phi)
        m = np.maximum(np.abs(c), np.abs(s))
        return np.column_stack([a * c / m, b * s / m])
