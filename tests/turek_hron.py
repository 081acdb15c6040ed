"""Turek & Hron (2006) structural benchmark geometry: the elastic beam behind the cylinder.

The cylinder has centre (0.2, 0.2) and radius 0.05; the beam is 0.35 long and 0.02 thick
with its left end inside the cylinder, so the solid is the rectangle [0.2, 0.6] x
[0.19, 0.21] minus the disc, clamped on the circle's arc. Point A = (0.6, 0.2).

:func:`beam_mesh` maps the unit square onto that domain, row by row,
``x = xl(y) + s (0.6 - xl(y))``, ``xl(y) = 0.2 + sqrt(r^2 - (y - 0.2)^2)``, and places
every node of its 9-node quadrilaterals (Q2 geometry) by that map: the clamp's
vertices and midside nodes lie on the arc.
"""

from __future__ import annotations

from mpi4py import MPI

import basix.ufl
import dolfinx
import numpy as np
import ufl

CENTER = np.array([0.2, 0.2])
RADIUS = 0.05
X_END = 0.6  # the free end (0.2 + 0.05 + 0.35)
Y_RANGE = (0.19, 0.21)
POINT_A = np.array([X_END, 0.2])


def arc_x(y: np.ndarray) -> np.ndarray:
    """x of the cylinder's right half at height y (the clamp)."""
    return CENTER[0] + np.sqrt(RADIUS**2 - (y - CENTER[1]) ** 2)


def area() -> float:
    """Exact area of the solid: the strip [0.2, 0.6] x [0.19, 0.21] minus the disc."""
    h = 0.5 * (Y_RANGE[1] - Y_RANGE[0])
    # int_{-h}^{h} sqrt(r^2 - s^2) ds
    segment = h * np.sqrt(RADIUS**2 - h**2) + RADIUS**2 * np.arcsin(h / RADIUS)
    return float((X_END - CENTER[0]) * 2 * h - segment)


def beam_mesh(nx: int, ny: int, comm: MPI.Comm = MPI.COMM_SELF) -> dolfinx.mesh.Mesh:
    """nx x ny 9-node quadrilaterals (along x, through the thickness) on the beam."""
    ix, iy = 2 * nx + 1, 2 * ny + 1  # node lattice of the Q2 elements
    y = np.linspace(*Y_RANGE, iy)
    s = np.linspace(0.0, 1.0, ix)
    xl = arc_x(y)
    X = xl[None, :] + s[:, None] * (X_END - xl[None, :])  # (ix, iy)
    nodes = np.column_stack([X.ravel(), np.repeat(y[None, :], ix, axis=0).ravel()])

    def node(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        return i * iy + j

    gi, gj = np.meshgrid(2 * np.arange(nx), 2 * np.arange(ny), indexing="ij")
    i, j = gi.ravel(), gj.ravel()  # each cell's lower-left node
    # DOLFINx (basix) order: vertices (0,0) (1,0) (0,1) (1,1), edge midpoints
    # (.5,0) (0,.5) (1,.5) (.5,1), centre (.5,.5)
    cells = np.column_stack([
        node(i, j), node(i + 2, j), node(i, j + 2), node(i + 2, j + 2),
        node(i + 1, j), node(i, j + 1), node(i + 2, j + 1), node(i + 1, j + 2),
        node(i + 1, j + 1),
    ]).astype(np.int64)
    element = basix.ufl.element("Lagrange", "quadrilateral", 2,
                                basix.LagrangeVariant.equispaced, shape=(2,))
    if comm.rank != 0:
        cells, nodes = np.empty((0, 9), dtype=np.int64), np.empty((0, 2))
    return dolfinx.mesh.create_mesh(comm, cells, ufl.Mesh(element), nodes)


def on_clamp(x: np.ndarray) -> np.ndarray:
    """Points (3, n) on the cylinder's circle (to round-off): the clamped nodes."""
    return np.abs(np.hypot(x[0] - CENTER[0], x[1] - CENTER[1]) - RADIUS) < 1e-12
