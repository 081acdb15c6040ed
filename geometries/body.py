"""The interface every three-dimensional particle shape in ``geometries/`` implements.

A body lives in its *body frame*: centred on its centroid, symmetry axis along +x
(``length`` is measured along it). It says how gmsh's OpenCASCADE kernel builds it,
its volume and inertia, which points are inside it and how far it reaches in a
direction (its support function), from which the layout checks follow.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from fsi.geometry import rotation3d


@dataclass(frozen=True)
class Body:
    """An axisymmetric convex body about the body-frame x axis."""

    length: float  # along the symmetry axis [m]
    aspect_ratio: float  # length / equatorial diameter

    name: ClassVar[str] = "body"

    @property
    def diameter(self) -> float:
        """Equatorial diameter [m]."""
        return self.length / self.aspect_ratio

    def volume(self) -> float:
        """Volume [m^3]."""
        raise NotImplementedError

    def inertia(self) -> np.ndarray:
        """Principal second moments int (|r|^2 - r_i^2) dV (3,) [m^5] about the
        body-frame axes (x the symmetry axis): the inertia tensor per unit density."""
        raise NotImplementedError

    def inside(self, p: np.ndarray) -> np.ndarray:
        """Whether body-frame points p (n, 3) are inside (n,)."""
        raise NotImplementedError

    def reach(self, n: np.ndarray) -> np.ndarray:
        """Support function: max of n . x over the body for body-frame unit vectors
        n (k, 3), (k,)."""
        raise NotImplementedError

    def surface_points(self, n: int = 24) -> np.ndarray:
        """Points on the surface (about n^2, 3), body frame: rays from the centre on a
        latitude-longitude grid, each taken onto the surface (:meth:`onto`)."""
        th = np.linspace(0.0, np.pi, n)
        ph = np.linspace(0.0, 2.0 * np.pi, 2 * n, endpoint=False)
        T, P = np.meshgrid(th, ph, indexing="ij")
        d = np.column_stack([np.cos(T).ravel(), (np.sin(T) * np.cos(P)).ravel(),
                             (np.sin(T) * np.sin(P)).ravel()])
        return self.onto(d)

    def onto(self, p: np.ndarray) -> np.ndarray:
        """Body-frame points p (n, 3) moved along their rays from the centre onto the
        surface (bisection on :meth:`inside`; the bodies are convex)."""
        r = np.linalg.norm(p, axis=1)
        d = p / r[:, None]
        lo = np.zeros(len(p))
        hi = np.full(len(p), max(self.length, self.diameter))
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            inn = self.inside(d * mid[:, None])
            lo = np.where(inn, mid, lo)
            hi = np.where(inn, hi, mid)
        return d * (0.5 * (lo + hi))[:, None]

    def build(self, occ: object) -> int:
        """Build the body in the body frame with gmsh's OpenCASCADE kernel ``occ``
        (gmsh.model.occ); its volume tag."""
        raise NotImplementedError

    def place(self, occ: object, center: np.ndarray, R: np.ndarray) -> int:
        """Build the body turned by R and moved to ``center``; its volume tag."""
        tag = self.build(occ)
        theta = rotation3d.log(R)
        angle = float(np.linalg.norm(theta))
        if angle > 0.0:
            ax = theta / angle
            occ.rotate([(3, tag)], 0.0, 0.0, 0.0, ax[0], ax[1], ax[2], angle)  # type: ignore[attr-defined]
        occ.translate([(3, tag)], float(center[0]), float(center[1]),  # type: ignore[attr-defined]
                      float(center[2]))
        return tag
