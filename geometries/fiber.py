"""Fibre: a slender stadium (rectangle with semicircular ends), length = tip to tip.

The straight-to-round joints are vertices, so quadratic edges never straddle them.
"""

from dataclasses import dataclass

import numpy as np

from geometries.base import Shape


@dataclass(frozen=True)
class Fiber(Shape):
    name = "fiber"

    @property
    def corners(self) -> tuple[float, ...]:  # type: ignore[override]
        return tuple(self._joints())

    def _parts(self) -> tuple[float, float, float]:
        r = 0.5 * self.width
        straight = self.length - 2 * r
        return r, straight, 2 * straight + 2 * np.pi * r

    def _joints(self) -> list[float]:
        r, straight, total = self._parts()
        q = 0.5 * np.pi * r
        return [q / total, (q + straight) / total, (3 * q + straight) / total,
                (3 * q + 2 * straight) / total]

    def point(self, t: np.ndarray) -> np.ndarray:
        r, straight, total = self._parts()
        s = np.asarray(t, dtype=float) * total
        q = 0.5 * np.pi * r
        c = 0.5 * straight  # centre of the right end's semicircle is (c, 0)
        out = np.empty((len(s), 2))
        a0 = s < q  # right end, upper quarter
        a1 = (s >= q) & (s < q + straight)  # top side, right to left
        a2 = (s >= q + straight) & (s < 3 * q + straight)  # left end
        a3 = (s >= 3 * q + straight) & (s < 3 * q + 2 * straight)  # bottom, left to right
        a4 = s >= 3 * q + 2 * straight  # right end, lower quarter
        phi = s[a0] / r
        out[a0] = np.column_stack([c + r * np.cos(phi), r * np.sin(phi)])
        out[a1] = np.column_stack([c - (s[a1] - q), np.full(a1.sum(), r)])
        phi = 0.5 * np.pi + (s[a2] - q - straight) / r
        out[a2] = np.column_stack([-c + r * np.cos(phi), r * np.sin(phi)])
        out[a3] = np.column_stack([-c + (s[a3] - 3 * q - straight), np.full(a3.sum(), -r)])
        phi = 1.5 * np.pi + (s[a4] - 3 * q - 2 * straight) / r
        out[a4] = np.column_stack([c + r * np.cos(phi), r * np.sin(phi)])
        return out
