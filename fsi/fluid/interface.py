"""A particle's loop on the fluid mesh: the velocity dofs on its points
(:class:`InterfaceDofs`), which of them an interface edge couples
(:func:`edge_pattern`), and the loop's exact quadratic-edge quadrature
(:func:`loop_flux`, :func:`loop_length`)."""

from __future__ import annotations

from dataclasses import dataclass

from mpi4py import MPI

import dolfinx
import numpy as np

from fsi.geometry.matching import match_points
from fsi.runtime.linalg import SolverError


def edge_pattern(n: int) -> np.ndarray:
    """(n, n) bool: the points of a closed quadratic loop (vertex, midside, vertex, ...)
    that share an edge, where the Stokes matrix couples their dofs: a vertex with its
    two midside and two vertex neighbours, a midside point with its edge's vertices."""
    pattern = np.eye(n, dtype=bool)
    i = np.arange(n)
    for step in (1, 2):
        keep = i % 2 == 0 if step == 2 else np.ones(n, bool)
        pattern[i[keep], (i[keep] + step) % n] = True
        pattern[i[keep], (i[keep] - step) % n] = True
    return pattern


@dataclass
class InterfaceDofs:
    """Local W dofs of one particle's interface, per velocity component.

    ``dofs[c]`` are W-local dof indices, ``point[c]`` the index into the
    particle's loop of the node each dof sits on, ``owned[c]`` marks owned dofs.
    """

    dofs: list[np.ndarray]
    point: list[np.ndarray]
    owned: list[np.ndarray]
    n_points: int

    @staticmethod
    def find_all(comm: MPI.Comm, loops: list[np.ndarray], vel_dofs: list[np.ndarray],
                 vel_xy: list[np.ndarray], n_owned: int) -> list[InterfaceDofs]:
        """Every particle's interface dofs: the velocity dofs (``vel_dofs[c]`` at
        ``vel_xy[c]``) that sit on its loop points, from one search against all loops."""
        if not loops:
            return []
        sizes = [len(lp) for lp in loops]
        ref = np.concatenate(loops)
        owner = np.repeat(np.arange(len(loops)), sizes)
        start = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        found: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in loops]
        for c in range(2):
            # the components' dofs usually sit at the same points in the same order:
            # one search then serves both
            if c == 0 or not np.array_equal(vel_xy[1], vel_xy[0]):
                iq, ir = match_points(vel_xy[c], ref)
            which = owner[ir]
            order = np.argsort(which, kind="stable")
            bounds = np.searchsorted(which[order], np.arange(len(loops) + 1))
            for k in range(len(loops)):
                sel = order[bounds[k]:bounds[k + 1]]
                found[k].append((vel_dofs[c][iq[sel]], ir[sel] - start[k]))
        out = []
        for k, loop in enumerate(loops):
            dofs = [d for d, _ in found[k]]
            point = [p for _, p in found[k]]
            owned = [d < n_owned for d in dofs]
            n_found = comm.allreduce(len(np.unique(point[0][owned[0]])), MPI.SUM)
            if n_found != len(loop):
                raise SolverError(f"particle {k}: {n_found} fluid interface nodes for "
                                  f"{len(loop)} loop points")
            out.append(InterfaceDofs(dofs, point, owned, len(loop)))
        return out

    def gather(self, comm: MPI.Comm, arr: np.ndarray) -> np.ndarray:
        """Values of an owned dof array at the loop points (n, 2), summed over ranks
        (every interface dof is owned by one rank)."""
        v = np.zeros((self.n_points, 2))
        for c in range(2):
            own = self.owned[c]
            np.add.at(v[:, c], self.point[c][own], arr[self.dofs[c][own]])
        return comm.allreduce(v, op=MPI.SUM)

    def global_dofs(self, comm: MPI.Comm, imap: dolfinx.common.IndexMap) -> np.ndarray:
        """(n, 2) global W dof of each loop point and component (from every rank)."""
        g = np.full((self.n_points, 2), -1, dtype=np.int64)
        for c in range(2):
            g[self.point[c], c] = imap.local_to_global(self.dofs[c].astype(np.int32))
        comm.Allreduce(MPI.IN_PLACE, g, op=MPI.MAX)
        assert g.min() >= 0, "a loop point without a fluid dof"
        return g


# 3-point Gauss-Legendre on [0, 1]: exact for the cubic integrand of a quadratic edge
_GAUSS = (np.array([0.5 - np.sqrt(0.15), 0.5, 0.5 + np.sqrt(0.15)]),
          np.array([5.0, 8.0, 5.0]) / 18.0)


def _edges(points: np.ndarray, values: np.ndarray
           ) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(weight, dx/dxi, value) at the Gauss points of every quadratic edge of the
    closed loop ``points`` (vertex, midside, vertex, ...; (2n, 2)), ``values`` (2n, 2)
    at its nodes."""
    a, m, b = points[0::2], points[1::2], np.roll(points[0::2], -1, axis=0)
    va, vm, vb = values[0::2], values[1::2], np.roll(values[0::2], -1, axis=0)
    out = []
    for xi, w in zip(*_GAUSS, strict=True):
        dx = (4 * xi - 3) * a + (4 - 8 * xi) * m + (4 * xi - 1) * b
        v = (1 - xi) * (1 - 2 * xi) * va + 4 * xi * (1 - xi) * vm + xi * (2 * xi - 1) * vb
        out.append((float(w), dx, v))
    return out


def loop_flux(points: np.ndarray, velocity: np.ndarray) -> float:
    """Net outward flux int v . n ds [m^2/s] of nodal velocities (2n, 2) through the
    closed counter-clockwise loop of quadratic edges through ``points`` (the fluid's
    interface, exactly): the rate at which a particle's area changes. The P2-P1
    continuity equations sum to it, so a Dirichlet solve can satisfy them all only
    when the boundary data's fluxes add up to zero."""
    return sum(w * float(np.sum(v[:, 0] * dx[:, 1] - v[:, 1] * dx[:, 0]))
               for w, dx, v in _edges(points, velocity))


def loop_normals(points: np.ndarray) -> np.ndarray:
    """The nodal normals g_i = int phi_i n ds (2n, 2) of the closed counter-clockwise
    loop of quadratic edges through ``points``: minus the nodal forces a unit uniform
    pressure puts on it (sum_i g_i . v_i is :func:`loop_flux`)."""
    n = len(points) // 2
    g = np.zeros((2 * n, 2))
    a, m, b = points[0::2], points[1::2], np.roll(points[0::2], -1, axis=0)
    for xi, w in zip(*_GAUSS, strict=True):
        dx = (4 * xi - 3) * a + (4 - 8 * xi) * m + (4 * xi - 1) * b
        nds = w * np.column_stack([dx[:, 1], -dx[:, 0]])
        g[0::2] += (1 - xi) * (1 - 2 * xi) * nds
        g[1::2] += 4 * xi * (1 - xi) * nds
        g[0::2] += np.roll(xi * (2 * xi - 1) * nds, 1, axis=0)
    return g


def loop_length(points: np.ndarray) -> float:
    """Length [m] of the closed loop of quadratic edges through ``points``."""
    return sum(w * float(np.linalg.norm(dx, axis=1).sum())
               for w, dx, _ in _edges(points, points))


class InterfaceGather:
    """Every particle's owned interface dofs at once: the values of many owned dof
    arrays (columns) at all loop points, in one reduction (:meth:`InterfaceDofs.gather`
    for all particles and columns)."""

    def __init__(self, interfaces: list[InterfaceDofs], compact: np.ndarray | None = None
                 ) -> None:
        """``compact`` (sorted owned dofs): the arrays gathered from hold only these
        rows, in this order."""
        sizes = [itf.n_points for itf in interfaces]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.rows = [np.concatenate([itf.dofs[c][itf.owned[c]] for itf in interfaces])
                     if interfaces else np.zeros(0, int) for c in range(2)]
        if compact is not None:
            self.rows = [np.searchsorted(compact, r) for r in self.rows]
        self.pos = [np.concatenate([o + itf.point[c][itf.owned[c]]
                                    for o, itf in zip(self.offsets, interfaces, strict=False)])
                    if interfaces else np.zeros(0, int) for c in range(2)]

    def columns(self, comm: MPI.Comm, arr: np.ndarray) -> list[list[np.ndarray]]:
        """``arr`` (owned dofs, m columns) -> per column, per particle, (n_k, 2), summed
        over ranks (every interface dof is owned by one rank)."""
        m = arr.shape[1]
        v = np.zeros((int(self.offsets[-1]), 2, m))
        for c in range(2):
            v[self.pos[c], c, :] = arr[self.rows[c], :]
        if comm.size > 1:
            comm.Allreduce(MPI.IN_PLACE, v, op=MPI.SUM)
        return [[np.ascontiguousarray(v[a:b, :, j])
                 for a, b in zip(self.offsets[:-1], self.offsets[1:], strict=True)]
                for j in range(m)]
