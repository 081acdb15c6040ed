"""The conforming fluid mesh around the current particle boundaries (paper §3.3).

Each particle boundary arrives as a closed loop of interface nodes, alternating
vertex and edge midpoint (``loop[0::2]`` vertices, ``loop[1::2]`` midpoints).
Every loop edge becomes exactly one fluid boundary edge, so the fluid interface
vertices are the solid boundary vertices. gmsh makes a P1 mesh; dolfinx gives it
a P2 geometry and each interface midside node is moved onto the loop midpoint:
the fluid boundary is then the same quadratic curve as the solid boundary (no
gap at the midpoints, unlike the paper's Fig. 3.3). Loops whose midpoints are the
chord midpoints give straight edges.

gmsh runs on rank 0 only; one gmsh model per call, removed afterwards, and the gmsh
options it sets restored (:func:`gmsh_options`).
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from types import MappingProxyType
from typing import Self

from mpi4py import MPI

import basix
import dolfinx
import dolfinx.graph
import gmsh
import numpy as np
import ufl

from fsi.geometry.cut import PeriodicCut
from fsi.geometry.matching import match_points
from fsi.geometry.seams import Seam, find_seams
from fsi.runtime.timings import Timings

__all__ = ["GmshSession", "MeshSizes", "MeshingError", "Remesher", "Timings", "curve_interface",
           "gmsh_options", "straighten"]

OUTLET = 2  # integration id of the outlet facets (Poiseuille do-nothing term)


class MeshingError(RuntimeError):
    """gmsh could not mesh the fluid domain."""


def straighten(loop: np.ndarray) -> np.ndarray:
    """The loop with its midpoints moved to the chord midpoints (straight edges)."""
    out = loop.copy()
    v = loop[0::2]
    out[1::2] = 0.5 * (v + np.roll(v, -1, axis=0))
    return out


@dataclass(frozen=True)
class MeshSizes:
    near: float  # on the particle boundaries [m]
    far: float  # far from the particles [m]
    distance: float  # distance over which near grows to far [m]


@contextmanager
def gmsh_options(options: Mapping[str, float | str]) -> Iterator[None]:
    """Set gmsh options (numbers or strings) for the block, then restore the old values.

    gmsh's options are global to the session: a mesher that sets them and leaves them
    set changes every later mesh made in that session.
    """
    old: dict[str, float | str] = {}
    try:
        for name, value in options.items():
            if isinstance(value, str):
                old[name] = gmsh.option.getString(name)
                gmsh.option.setString(name, value)
            else:
                old[name] = gmsh.option.getNumber(name)
                gmsh.option.setNumber(name, float(value))
        yield
    finally:
        for name, value in old.items():
            if isinstance(value, str):
                gmsh.option.setString(name, value)
            else:
                gmsh.option.setNumber(name, value)


# the fluid mesh: quiet; sizes from the background field alone; Delaunay triangles
FLUID_OPTIONS: Mapping[str, float] = MappingProxyType({
    "General.Terminal": 0,
    "General.Verbosity": 1,
    "Mesh.MeshSizeExtendFromBoundary": 0,
    "Mesh.MeshSizeFromPoints": 0,
    "Mesh.MeshSizeFromCurvature": 0,
    "Mesh.Algorithm": 5,
    "Mesh.RecombineAll": 0,
    "Mesh.MeshSizeMin": 0.0,
    "Mesh.MeshSizeMax": 1e22,
})


def reason(err: BaseException) -> str:
    """An exception as a message: its text, or its type's name when it has none."""
    return str(err) or type(err).__name__


class GmshSession:
    """Owns the gmsh session on rank 0, or on every rank (``everywhere``): initialised
    here unless it already was, finalised by :meth:`close`, or by leaving a ``with``
    block, only if it was initialised here."""

    def __init__(self, comm: MPI.Comm, everywhere: bool = False) -> None:
        self.comm = comm
        self._owns_gmsh = False
        if (comm.rank == 0 or everywhere) and not gmsh.isInitialized():
            gmsh.initialize(interruptible=False)
            self._owns_gmsh = True

    def stop_together(self, error: str | None, what: str = "the fluid",
                      anywhere: bool = False) -> None:
        """Raise MeshingError("gmsh could not mesh <what>: <error>") on every rank when
        rank 0's ``error`` (``anywhere``: any rank's) is set: a failure one rank keeps
        to itself leaves the others waiting forever."""
        if anywhere:
            error = next((e for e in self.comm.allgather(error) if e is not None), None)
        else:
            error = self.comm.bcast(error, root=0)
        if error is not None:
            raise MeshingError(f"gmsh could not mesh {what}: {error}")

    def close(self) -> None:
        if self._owns_gmsh and gmsh.isInitialized():
            gmsh.finalize()
            self._owns_gmsh = False

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Remesher(GmshSession):
    """Builds fluid meshes with gmsh; owns the gmsh session (rank 0)."""

    def __init__(self, comm: MPI.Comm, sizes: MeshSizes, strips: int = 1) -> None:
        """``strips``: the fluid meshed as up to that many strips, split by seams
        through the particles (:mod:`fsi.geometry.seams`), each its own gmsh model,
        meshed on the ranks in turn (strip j on rank j mod size) and joined along the
        seams on rank 0: the mesh is the same on any number of ranks."""
        super().__init__(comm, everywhere=strips > 1)
        self.sizes = sizes
        self.strips = strips
        self._ufl_p1 = ufl.Mesh(basix.ufl.element(
            "Lagrange", "triangle", 1, basix.LagrangeVariant.equispaced, shape=(2,)))
        self._cmap = dolfinx.fem.coordinate_element(
            dolfinx.mesh.CellType.triangle, 2, basix.LagrangeVariant.equispaced)
        self.count = 0

    def build(
        self,
        x0: float,
        x1: float,
        h: float,
        loops: list[np.ndarray],
        timings: Timings | None = None,
        periodic: bool = False,
        cut: PeriodicCut | None = None,
    ) -> dolfinx.mesh.Mesh:
        """Fluid mesh of [x0, x1] x [-h, h] minus the particles bounded by ``loops``;
        ``periodic``: the same nodes on x = x0 and x = x1 (gmsh's periodic constraint),
        and the sizes there graded from the particles near the other end too. A
        ``cut`` (:mod:`fsi.geometry.cut`): the window's ends are the cut and the cut
        one period on, in place of the lines x = x0 and x = x1."""
        t0 = time.perf_counter()
        seams: list[Seam] = []
        if self.strips > 1:
            error = None
            if self.comm.rank == 0:
                try:
                    seams = self.seams(x0, x1, h, loops, cut if periodic else None)
                except Exception as err:
                    error = f"the seams: {reason(err)}"
            self.stop_together(error)
            # rank 0's particles and seams for all: every strip must see the same ones
            loops, seams = self.comm.bcast((loops, seams), root=0)
        if seams:
            t1, mesh1 = self._strips_to_dolfinx(x0, x1, h, loops, seams, periodic, cut)
        else:
            with gmsh_options(FLUID_OPTIONS) if self.comm.rank == 0 else nullcontext():
                error = None
                if self.comm.rank == 0:
                    try:
                        self._model(x0, x1, h, loops, periodic, cut)
                        if len(gmsh.model.mesh.getElements(2)[1]) == 0:
                            error = "no triangles"
                    except Exception as err:  # gmsh reports its errors as Exception
                        error = reason(err)
                    if error is not None:
                        gmsh.model.remove()
                self.stop_together(error)
                t1 = time.perf_counter()
                try:
                    mesh1 = self._to_dolfinx(compact=periodic)
                finally:
                    if self.comm.rank == 0:
                        gmsh.model.remove()
        # second-order geometry in dolfinx (cheaper than gmsh's setOrder + conversion)
        mesh = dolfinx.fem.interpolate_geometry(mesh1, self._cmap)
        moved = curve_interface(mesh, loops)
        # only the cells with a moved midside node are curved (the others' ratio is 1)
        worst = min_jacobian_ratio(mesh, cells_with(mesh, moved))
        if worst <= 0.0:
            raise MeshingError(
                "a curved interface element is inverted (its P2 Jacobian changes sign, "
                f"min det J / straight det J = {worst:.3g}): the boundary curves too much "
                "over one fluid element; a smaller mesh.size_near or mesh.curved = false")
        self.count += 1
        if timings is not None:
            timings.add("meshing", t1 - t0)
            timings.add("mesh conversion", time.perf_counter() - t1)
        return mesh

    def seams(self, x0: float, x1: float, h: float, loops: list[np.ndarray],
              cut: PeriodicCut | None = None) -> list[Seam]:
        """The seams between the strips (none for one strip), clear of the particles
        and of the window's ends (a periodic window's: the ``cut`` and its copy one
        period on) by two near sizes."""
        if self.strips == 1:
            return []
        lo, hi = x0, x1
        if cut is not None:
            lo = float(cut.points[:, 0].max())
            hi = float(cut.points[:, 0].min()) + (x1 - x0)
        return find_seams(loops, lo, hi, h, self.strips, 2.0 * self.sizes.near)

    def _strips_to_dolfinx(self, x0: float, x1: float, h: float, loops: list[np.ndarray],
                           seams: list[Seam], periodic: bool = False,
                           cut: PeriodicCut | None = None
                           ) -> tuple[float, dolfinx.mesh.Mesh]:
        """Strip j meshed on rank j mod size (its own model: the whole geometry, its
        surface alone), the strips' triangles joined on rank 0 where their seams'
        nodes meet (checked: no seam edge left open) and sent back to the ranks that
        meshed them when the strips divide evenly among the ranks; the time the
        meshing ended, and the P1 mesh."""
        comm = self.comm
        parts: list[tuple[np.ndarray, np.ndarray]] = []
        error = None
        with gmsh_options(FLUID_OPTIONS):
            for j in range(comm.rank, len(seams) + 1, comm.size):
                try:
                    self._model(x0, x1, h, loops, periodic, cut, seams=seams, only=j)
                    parts.append(_triangles(compact=True))
                    if len(parts[-1][1]) == 0:
                        error = f"no triangles in strip {j}"
                except Exception as err:  # gmsh reports its errors as Exception
                    error = f"strip {j}: {reason(err)}"
                finally:
                    gmsh.model.remove()
                if error is not None:
                    break
        self.stop_together(error, anywhere=True)
        t1 = time.perf_counter()
        gathered = comm.gather(parts, root=0)
        owner = np.zeros(0, dtype=np.int32)
        cells, x = np.empty((0, 3), dtype=np.int64), np.empty((0, 2))
        error = None
        if comm.rank == 0:
            assert gathered is not None
            # strip j is part j // size of rank j mod size's list
            n = len(seams) + 1
            strips = [gathered[j % comm.size][j // comm.size] for j in range(n)]
            try:
                x, cells = join_strips(strips)
                open_seam = seam_edges(x, cells, [seg for sm in seams
                                                  for seg in sm.segments(loops, h)])
                if open_seam:
                    error = (f"{open_seam} mesh edges on the seams belong to one "
                             "triangle: the strips did not join")
            except Exception as err:
                error = f"joining the strips: {reason(err)}"
            owner = np.repeat(np.arange(n, dtype=np.int32) % comm.size,
                              [len(c) for _, c in strips])
        self.stop_together(error)

        def by_strip(*_: object) -> object:
            """Each strip's cells to the rank that meshed it (no graph partitioning:
            the seams are the ranks' boundaries)."""
            return dolfinx.graph.adjacencylist(owner)._cpp_object

        # the strips as the ranks' parts when each rank gets as many (else a graph
        # partitioning balances them)
        keep = comm.size > 1 and (len(seams) + 1) % comm.size == 0
        return t1, dolfinx.mesh.create_mesh(comm, cells, self._ufl_p1, x,
                                            partitioner=by_strip if keep else None)

    def _to_dolfinx(self, compact: bool = False) -> dolfinx.mesh.Mesh:
        """The gmsh triangles as a distributed P1 dolfinx mesh (read on rank 0).

        A lean :func:`dolfinx.io.gmsh.model_to_mesh`: no physical groups or tags
        are needed, since boundary dofs are found by their coordinates. ``compact``:
        only the triangles' nodes (the model has points outside the surface).
        """
        if self.comm.rank == 0:
            x, cells = _triangles(compact)
        else:
            cells = np.empty((0, 3), dtype=np.int64)
            x = np.empty((0, 2))
        return dolfinx.mesh.create_mesh(self.comm, cells, self._ufl_p1, x)

    def _model(self, x0: float, x1: float, h: float, loops: list[np.ndarray],
               periodic: bool = False, cut: PeriodicCut | None = None,
               seams: Sequence[Seam] = (), only: int = 0) -> None:
        """The fluid's gmsh model, meshed; with ``seams``, strip ``only`` of it (the
        whole geometry is built, so that every strip's model has the same seam
        lines, meshed alike)."""
        s = self.sizes
        gmsh.model.add(f"fluid{self.count}")
        geo = gmsh.model.geo
        # the left end's points upwards (a cut's, or the line x = x0's); the right's
        # are them one period on
        ends = cut.points if cut is not None else np.array([[x0, -h], [x0, h]])
        dx_end = ends[:, 0] - x0
        right_lines: list[int] = []
        left_lines: list[int] = []
        if periodic:  # both ends upwards, so that one is the other translated
            m = len(ends) - 1
            left0 = geo.addPoint(x0 + dx_end[0], -h, 0, s.far)
            right = [geo.addPoint(x1 + dx_end[k], float(ends[k, 1]), 0, s.far)
                     for k in range(m + 1)]
            left = [left0] + [geo.addPoint(x0 + dx_end[k], float(ends[k, 1]), 0, s.far)
                              for k in range(m, 0, -1)][::-1]
            if not seams:
                bottom = geo.addLine(left[0], right[0])
            right_lines = [geo.addLine(right[k], right[k + 1]) for k in range(m)]
            if not seams:
                top = geo.addLine(right[m], left[m])
            left_lines = [geo.addLine(left[k], left[k + 1]) for k in range(m)]
            if not seams:
                curve_loops = [geo.addCurveLoop([bottom] + right_lines + [top]
                                                + [-ln for ln in left_lines[::-1]])]
            corners = [left[0], right[0], right[m], left[m]]
        else:
            corners = [geo.addPoint(x0, -h, 0, s.far), geo.addPoint(x1, -h, 0, s.far),
                       geo.addPoint(x1, h, 0, s.far), geo.addPoint(x0, h, 0, s.far)]
            if not seams:
                outer = [geo.addLine(corners[i], corners[(i + 1) % 4]) for i in range(4)]
                curve_loops = [geo.addCurveLoop(outer)]
            else:
                right_lines = [geo.addLine(corners[1], corners[2])]
                left_lines = [geo.addLine(corners[0], corners[3])]
        particle_lines: list[list[int]] = []
        particle_points: list[list[int]] = []
        for loop in loops:
            verts = loop[0::2]
            pts = [geo.addPoint(float(x), float(y), 0, s.near) for x, y in verts]
            n = len(pts)
            lines = [geo.addLine(pts[i], pts[(i + 1) % n]) for i in range(n)]
            if not seams:
                curve_loops.append(geo.addCurveLoop(lines))
            particle_lines.append(lines)
            particle_points.append(pts)
        images: list[int] = []
        if periodic:
            # the particles near one end seen through it: points for the size field only
            length, reach = x1 - x0, s.distance + s.near
            for loop in loops:
                verts = loop[0::2]
                # the cut's offset from x = x0 at each point's height
                off = np.interp(verts[:, 1], ends[:, 1], dx_end)
                for shift, near_end in ((length, verts[:, 0] < x0 + off + reach),
                                        (-length, verts[:, 0] > x1 + off - reach)):
                    images += [geo.addPoint(float(x) + shift, float(y), 0, s.near)
                               for x, y in verts[near_end]]
        if seams:
            geo.addPlaneSurface(self._strips(h, loops, seams, corners, left_lines,
                                             right_lines, particle_points,
                                             particle_lines)[only])
        else:
            geo.addPlaneSurface(curve_loops)
        geo.synchronize()
        if periodic:
            length = x1 - x0
            gmsh.model.mesh.setPeriodic(1, right_lines, left_lines,
                                        [1, 0, 0, length, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1])
        all_lines = [ln for lines in particle_lines for ln in lines]
        for ln in all_lines:
            gmsh.model.mesh.setTransfiniteCurve(ln, 2)
        fld = gmsh.model.mesh.field
        dist = fld.add("Distance")
        fld.setNumbers(dist, "PointsList",
                       [p for pts in particle_points for p in pts] + images)
        thr = fld.add("Threshold")
        fld.setNumber(thr, "InField", dist)
        fld.setNumber(thr, "SizeMin", s.near)
        fld.setNumber(thr, "SizeMax", s.far)
        fld.setNumber(thr, "DistMin", 0.0)
        fld.setNumber(thr, "DistMax", max(s.distance, 1e-12))
        fld.setAsBackgroundMesh(thr)
        gmsh.model.mesh.generate(2)  # with FLUID_OPTIONS (set by build)

    @staticmethod
    def _strips(h: float, loops: list[np.ndarray], seams: Sequence[Seam],
                corners: list[int], left_lines: list[int], right_lines: list[int],
                particle_points: list[list[int]], particle_lines: list[list[int]],
                ) -> list[list[int]]:
        """The strips' curve loops (each strip's boundary, then its particles as holes)
        between the window's ends (``left_lines``, ``right_lines``, upwards) split by
        the ``seams`` (:mod:`fsi.geometry.seams`)."""
        geo = gmsh.model.geo
        # each seam's lines upwards, and what each side takes of the particles it crosses
        bottoms, tops = [corners[0]], [corners[3]]
        crossed: set[int] = set()
        for seam in seams:  # its wall points
            bottoms.append(geo.addPoint(seam.x, -h, 0))
            tops.append(geo.addPoint(seam.x, h, 0))
            crossed |= {c.particle for c in seam.crossings}
        bottoms.append(corners[1])
        tops.append(corners[2])
        bottom_lines = [geo.addLine(bottoms[j], bottoms[j + 1]) for j in range(len(seams) + 1)]
        top_lines = [geo.addLine(tops[j + 1], tops[j]) for j in range(len(seams) + 1)]
        left_of: list[list[int]] = []  # seam j upwards, seen from the strip on its left
        right_of: list[list[int]] = []  # and from the strip on its right
        for seam, b, t in zip(seams, bottoms[1:-1], tops[1:-1], strict=True):
            stations = [b]
            arcs_left, arcs_right = [], []
            for c in seam.crossings:
                pts, lines = particle_points[c.particle], particle_lines[c.particle]
                n = len(lines)
                stations += [pts[c.bottom], pts[c.top]]
                # counter-clockwise loops: bottom -> top is the right side, top ->
                # bottom the left; both listed from the bottom vertex up
                arcs_right.append([lines[(c.bottom + i) % n]
                                   for i in range((c.top - c.bottom) % n)])
                arcs_left.append([lines[(c.top + i) % n]
                                  for i in range((c.bottom - c.top) % n)][::-1])
            stations.append(t)
            pieces = [geo.addLine(stations[k], stations[k + 1])
                      for k in range(0, len(stations), 2)]
            for chain, arcs in ((left_of, arcs_left), (right_of, arcs_right)):
                seq = [pieces[0]]
                for arc, piece in zip(arcs, pieces[1:], strict=True):
                    seq += arc + [piece]
                chain.append(seq)
        # each uncrossed particle is a hole in the strip its x-range lies in
        holes: list[list[int]] = [[] for _ in range(len(seams) + 1)]
        for k, loop in enumerate(loops):
            if k not in crossed:
                j = int(np.searchsorted([sm.x for sm in seams], float(loop[0, 0])))
                holes[j].append(geo.addCurveLoop(particle_lines[k]))
        out = []
        for j in range(len(seams) + 1):
            left = left_lines if j == 0 else right_of[j - 1]
            right = right_lines if j == len(seams) else left_of[j]
            boundary = [bottom_lines[j]] + right + [top_lines[j]] + left[::-1]
            out.append([geo.addCurveLoop(boundary, reorient=True)] + holes[j])
        return out


def _triangles(compact: bool) -> tuple[np.ndarray, np.ndarray]:
    """The gmsh model's nodes (n, 2) and triangles (m, 3, indices into them);
    ``compact``: only the triangles' nodes."""
    tags, coords, _ = gmsh.model.mesh.getNodes()
    lookup = np.empty(int(tags.max()) + 1, dtype=np.int64)
    lookup[tags.astype(np.int64)] = np.arange(len(tags))
    _, _, nodes = gmsh.model.mesh.getElements(2)
    cells = lookup[np.asarray(nodes[0], dtype=np.int64)].reshape(-1, 3)
    x = coords.reshape(-1, 3)[:, :2].copy()
    if compact:
        used, cells = np.unique(cells, return_inverse=True)
        cells, x = cells.reshape(-1, 3), x[used]
    return x, cells


def join_strips(strips: Sequence[tuple[np.ndarray, np.ndarray]]
                ) -> tuple[np.ndarray, np.ndarray]:
    """One node array and one triangle array from the strips' (nodes, triangles), left
    to right: a strip's nodes at one of the strip before's (its seam) are those."""
    x, cells = strips[0]
    prev = np.arange(len(x))  # the strip before's nodes' indices in x
    for xs, cs in strips[1:]:
        index = np.full(len(xs), -1, dtype=np.int64)
        iq, ir = match_points(xs, x[prev])
        index[iq] = prev[ir]
        new = index < 0
        index[new] = len(x) + np.arange(int(new.sum()))
        x = np.concatenate([x, xs[new]])
        cells = np.concatenate([cells, index[cs]])
        prev = index
    return x, cells


def seam_edges(x: np.ndarray, cells: np.ndarray, segments: Sequence[np.ndarray],
               rel_tol: float = 1e-9) -> int:
    """How many boundary edges of the triangles ``cells`` (on nodes ``x``) have their
    midpoint on one of the seams' ``segments`` ((2, 2) each): 0 when the strips joined
    (a seam edge left open is a boundary edge)."""
    edges = np.sort(cells[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    key, count = np.unique(edges[:, 0] * len(x) + edges[:, 1], return_counts=True)
    lone = key[count == 1]
    mid = 0.5 * (x[lone // len(x)] + x[lone % len(x)])
    if not len(mid) or not len(segments):
        return 0
    span = float(np.ptp(x, axis=0).max())
    on = np.zeros(len(mid), dtype=bool)
    for a, b in segments:
        d = b - a
        t = np.clip(((mid - a) @ d) / float(d @ d), 0.0, 1.0)
        on |= np.linalg.norm(mid - (a + t[:, None] * d), axis=1) < rel_tol * span
    return int(on.sum())


def curve_interface(mesh: dolfinx.mesh.Mesh, loops: list[np.ndarray]) -> np.ndarray:
    """Move each interface edge's midside node (at the chord midpoint after
    :func:`dolfinx.fem.interpolate_geometry`) onto the loop midpoint: one search
    against every loop's chords. Returns the moved geometry nodes.

    A no-op for straight loops (midpoints already at the chord midpoints).
    """
    if not loops:
        return np.zeros(0, dtype=np.int64)
    x = mesh.geometry.x
    chords = [0.5 * (lp[0::2] + np.roll(lp[0::2], -1, axis=0)) for lp in loops]
    iq, ir = match_points(x[:, :2], np.concatenate(chords))
    x[iq, :2] = np.concatenate([lp[1::2] for lp in loops])[ir]
    owner = np.repeat(np.arange(len(loops)), [len(c) for c in chords])
    found = mesh.comm.allreduce(np.bincount(owner[ir], minlength=len(loops)), op=MPI.SUM)
    if found.min() == 0:
        raise RuntimeError(f"particle {int(np.argmin(found))}: no interface midside "
                           "nodes found")
    return iq


def cells_with(mesh: dolfinx.mesh.Mesh, nodes: np.ndarray) -> np.ndarray:
    """This rank's owned cells with one of the geometry ``nodes``."""
    n_local = mesh.topology.index_map(mesh.topology.dim).size_local
    mark = np.zeros(len(mesh.geometry.x), dtype=bool)
    mark[nodes] = True
    return np.flatnonzero(mark[mesh.geometry.dofmaps[0][:n_local]].any(axis=1))


# P2 triangle (basix order: vertices, then edges (1,2), (0,2), (0,1)): the reference
# points where det J is checked (its nodes and centroid; det J is quadratic in them)
_CHECK_POINTS = np.array([[0, 0], [1, 0], [0, 1], [0.5, 0.5], [0, 0.5], [0.5, 0],
                          [1 / 3, 1 / 3]])


def _p2_gradients(xi: float, eta: float) -> np.ndarray:
    """d N_i / d(xi, eta), (6, 2), of the P2 triangle's shape functions."""
    l0 = 1.0 - xi - eta
    d0, d1, d2 = np.array([-1.0, -1.0]), np.array([1.0, 0.0]), np.array([0.0, 1.0])
    return np.array([(4 * l0 - 1) * d0, (4 * xi - 1) * d1, (4 * eta - 1) * d2,
                     4 * (eta * d1 + xi * d2), 4 * (eta * d0 + l0 * d2),
                     4 * (xi * d0 + l0 * d1)])


def min_jacobian_ratio(mesh: dolfinx.mesh.Mesh, only: np.ndarray | None = None) -> float:
    """min over cells (this rank's owned ones, or ``only`` these) and check points of
    det J (P2 map) / det J of the straight cell, on all ranks: <= 0 where a moved
    midside node inverted an element."""
    x = mesh.geometry.x[:, :2]
    n_local = mesh.topology.index_map(2).size_local
    dofmap = mesh.geometry.dofmaps[0][:n_local]
    cells = x[dofmap if only is None else dofmap[only]]  # (c, 6, 2)
    worst = np.inf
    if len(cells):
        e1 = cells[:, 1] - cells[:, 0]
        e2 = cells[:, 2] - cells[:, 0]
        straight = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        for xi, eta in _CHECK_POINTS:
            J = np.einsum("cik,ij->ckj", cells, _p2_gradients(xi, eta))  # (c, 2, 2)
            det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
            worst = min(worst, float((det / straight).min()))
    return float(mesh.comm.allreduce(worst, op=MPI.MIN))
