"""Fibre in 3D (``fiber`` when ``channel.depth`` > 0): a cylinder with hemispherical
caps, overall length ``length`` along x, diameter length / aspect_ratio (>= 1)."""

from dataclasses import dataclass

import numpy as np

from geometries.body import Body


@dataclass(frozen=True)
class Capsule(Body):
    name = "fiber"

    def _rl(self) -> tuple[float, float]:
        """Radius and the cylinder's length."""
        r = 0.5 * self.diameter
        return r, self.length - 2.0 * r

    def volume(self) -> float:
        r, lc = self._rl()
        return float(np.pi * r * r * lc + 4.0 / 3.0 * np.pi * r**3)

    def inertia(self) -> np.ndarray:
        r, lc = self._rl()
        mc = np.pi * r * r * lc  # per unit density
        mh = 2.0 / 3.0 * np.pi * r**3  # each cap
        ixx = 0.5 * mc * r * r + 2.0 * 0.4 * mh * r * r
        d = 0.5 * lc + 3.0 * r / 8.0  # a cap's centroid from the centre
        iyy = mc * (r * r / 4.0 + lc * lc / 12.0) + 2.0 * mh * (83.0 / 320.0 * r * r + d * d)
        return np.array([ixx, iyy, iyy])

    def inside(self, p: np.ndarray) -> np.ndarray:
        r, lc = self._rl()
        x = np.clip(p[:, 0], -0.5 * lc, 0.5 * lc)
        return (p[:, 0] - x) ** 2 + p[:, 1] ** 2 + p[:, 2] ** 2 < r * r

    def reach(self, n: np.ndarray) -> np.ndarray:
        r, lc = self._rl()
        return 0.5 * lc * np.abs(n[:, 0]) + r

    def build(self, occ: object) -> int:
        r, lc = self._rl()
        if lc <= 0.0:
            return int(occ.addSphere(0.0, 0.0, 0.0, r))  # type: ignore[attr-defined]
        parts = [(3, occ.addCylinder(-0.5 * lc, 0.0, 0.0, lc, 0.0, 0.0, r)),  # type: ignore[attr-defined]
                 (3, occ.addSphere(-0.5 * lc, 0.0, 0.0, r)),  # type: ignore[attr-defined]
                 (3, occ.addSphere(0.5 * lc, 0.0, 0.0, r))]  # type: ignore[attr-defined]
        out, _ = occ.fuse(parts[:1], parts[1:])  # type: ignore[attr-defined]
        return int(out[0][1])
