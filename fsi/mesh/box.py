"""The conforming three-dimensional fluid mesh: a box minus the particles (gmsh's
OpenCASCADE kernel), second-order tetrahedra whose midside nodes lie on the particles'
exact surfaces.

gmsh makes linear tetrahedra (Netgen's optimiser removing the slivers with all four
vertices on a particle); dolfinx gives them a P2 geometry, and each particle-surface
edge's midside node is moved from the chord onto the surface along the ray from the
particle's centre (:meth:`geometries.body.Body.onto`). gmsh's own second order puts
those nodes at parametric midpoints, which on a dilated sphere inverted elements;
an element that curving would invert keeps its surface edges straight (counted in
:attr:`BoxMesher.straight_edges`).

The box is x in [-L/2, L/2], y in [-h, h], z in [-D/2, D/2]. The element size grows
linearly with the distance from the particles, from ``size_near`` on them to
``size_far`` at ``distance`` (:class:`fsi.mesh.remesh.MeshSizes`), as in 2D. Facet
tags: :data:`OUTER` on the box's faces, ``PARTICLE + k`` on particle k's surface.

gmsh runs on rank 0 only; one model per call, removed afterwards, the gmsh options it
sets restored (:func:`fsi.mesh.remesh.gmsh_options`).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass

from mpi4py import MPI

import basix
import dolfinx
import gmsh
import numpy as np
from dolfinx.io import gmsh as dolfinx_gmsh

from fsi.geometry import rotation3d
from fsi.mesh.remesh import (
    FLUID_OPTIONS,
    GmshSession,
    MeshingError,
    MeshSizes,
    gmsh_options,
    reason,
)
from fsi.runtime.timings import Timings
from geometries.body import Body

OUTER = 1  # facet tag of the box's faces
PARTICLE = 2  # facet tag of particle 0's surface (particle k: PARTICLE + k)


@dataclass(frozen=True)
class Box:
    """The fluid box [m], centred on the origin."""

    length: float  # along x (the flow)
    height: float  # along y (the shear), walls at y = -h, +h
    depth: float  # along z (the vorticity)

    @property
    def half(self) -> np.ndarray:
        return 0.5 * np.array([self.length, self.height, self.depth])


@dataclass(frozen=True)
class Placed:
    """A body at its place: centre (3,) and rotation R (body to world)."""

    body: Body
    center: np.ndarray
    R: np.ndarray

    def world(self, p: np.ndarray) -> np.ndarray:
        return p @ self.R.T + self.center

    def local(self, x: np.ndarray) -> np.ndarray:
        return (x - self.center) @ self.R

    def snapped(self, q: float) -> Placed:
        """The pose rounded so that the surface moves by less than q: the centre to q,
        the rotation vector to q over the body's reach. gmsh's mesh is a discontinuous
        function of its input, and round-off (serial against MPI) moves a body by
        ~1e-16 of its size: unrounded, the two runs' second meshes differed and the
        sphere's rate by 1.8e-7 of G (``tests/test_three.py``, two ranks)."""
        c = np.round(self.center / q) * q
        reach = float(max(self.body.length, self.body.diameter))
        qa = q / reach
        theta = np.round(rotation3d.log(self.R) / qa) * qa
        return Placed(self.body, c, rotation3d.exp(theta))


@contextmanager
def _quiet_stdout() -> Iterator[None]:
    """File descriptor 1 to /dev/null for the block (C++ code that prints there)."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


class BoxMesher(GmshSession):
    """Builds the fluid meshes of a box with particles; owns the gmsh session (rank 0)."""

    # gmsh's Mesh.Algorithm for the surfaces, tried in turn until the volume meshes:
    # Delaunay, Frontal-Delaunay, MeshAdapt
    SURFACE_ALGORITHMS = (5, 6, 1)

    def __init__(self, comm: MPI.Comm, sizes: MeshSizes) -> None:
        super().__init__(comm)
        self.sizes = sizes
        self.count = 0
        self.straight_edges = 0  # surface edges the last mesh kept straight
        self.surface_algorithm = 0  # gmsh's 2D algorithm of the last mesh (rank 0)
        self._cmap = dolfinx.fem.coordinate_element(
            dolfinx.mesh.CellType.tetrahedron, 2, basix.LagrangeVariant.equispaced)

    def build(self, box: Box, particles: Sequence[Placed], timings: Timings | None = None
              ) -> tuple[dolfinx.mesh.Mesh, dolfinx.mesh.MeshTags]:
        """The P2 fluid mesh of ``box`` minus ``particles`` and its facet tags, each
        particle's pose rounded to 1e-5 size_near (:meth:`Placed.snapped`)."""
        t0 = time.perf_counter()
        particles = [p.snapped(1e-5 * self.sizes.near) for p in particles]
        with gmsh_options(FLUID_OPTIONS) if self.comm.rank == 0 else nullcontext():
            error = None
            if self.comm.rank == 0:
                try:
                    self._model(box, particles)
                except Exception as err:  # gmsh reports its errors as Exception
                    error = reason(err)
                    gmsh.model.remove()
            self.stop_together(error, "the fluid box")
            t1 = time.perf_counter()
            try:
                data = dolfinx_gmsh.model_to_mesh(gmsh.model if self.comm.rank == 0 else None,
                                                  self.comm, 0, gdim=3)
            finally:
                if self.comm.rank == 0:
                    gmsh.model.remove()
        mesh1, tags1 = data.mesh, data.facet_tags
        assert tags1 is not None
        mesh = dolfinx.fem.interpolate_geometry(mesh1, self._cmap)
        tags = dolfinx.mesh.meshtags(mesh, 2, tags1.indices, tags1.values)
        self.straight_edges = curve_surfaces(mesh, tags, particles)
        worst = min_jacobian_ratio(mesh)
        if worst <= 0.0:
            raise MeshingError(f"an element is inverted (min det J ratio {worst:.3g})")
        self.count += 1
        if timings is not None:
            timings.add("meshing", t1 - t0)
            timings.add("mesh conversion", time.perf_counter() - t1)
        return mesh, tags

    def _model(self, box: Box, particles: Sequence[Placed]) -> None:
        s = self.sizes
        gmsh.model.add(f"box{self.count}")
        occ = gmsh.model.occ
        lo = -box.half
        outer = occ.addBox(*lo, box.length, box.height, box.depth)
        tools = [(3, p.body.place(occ, p.center, p.R)) for p in particles]
        if tools:
            done, _ = occ.cut([(3, outer)], tools)
            if len(done) != 1:
                raise MeshingError(f"the box minus the particles is {len(done)} volumes")
            fluid = done[0][1]
        else:
            fluid = outer
        occ.synchronize()
        faces = [tag for _, tag in gmsh.model.getBoundary([(3, fluid)], oriented=False)]
        owner = [self._owner(tag, box, particles) for tag in faces]
        gmsh.model.addPhysicalGroup(3, [fluid], 1)
        gmsh.model.addPhysicalGroup(2, [f for f, o in zip(faces, owner, strict=True)
                                        if o < 0], OUTER)
        for k in range(len(particles)):
            mine = [f for f, o in zip(faces, owner, strict=True) if o == k]
            if not mine:
                raise MeshingError(f"particle {k} has no surface in the fluid")
            gmsh.model.addPhysicalGroup(2, mine, PARTICLE + k)
        surfaces = [f for f, o in zip(faces, owner, strict=True) if o >= 0]
        field = gmsh.model.mesh.field
        if surfaces:
            dist = field.add("Distance")
            field.setNumbers(dist, "SurfacesList", surfaces)
            field.setNumber(dist, "Sampling", 40)
            grade = field.add("Threshold")
            field.setNumber(grade, "InField", dist)
            field.setNumber(grade, "SizeMin", s.near)
            field.setNumber(grade, "SizeMax", s.far)
            field.setNumber(grade, "DistMin", 0.0)
            field.setNumber(grade, "DistMax", s.distance)
            field.setAsBackgroundMesh(grade)
        else:
            const = field.add("MathEval")
            field.setString(const, "F", repr(s.far))
            field.setAsBackgroundMesh(const)
        # gmsh's 2D Delaunay (FLUID_OPTIONS) leaves a coarsely meshed spheroid's surface
        # empty at times (a 2 mm spheroid, aspect ratio 2, at size_near 0.4 mm in a
        # 32 mm box), and then the volume has no tetrahedra: Frontal-Delaunay, then
        # MeshAdapt, mesh it
        for algorithm in self.SURFACE_ALGORITHMS:
            gmsh.option.setNumber("Mesh.Algorithm", algorithm)
            gmsh.model.mesh.generate(3)
            if len(gmsh.model.mesh.getElements(3)[1]) > 0:
                self.surface_algorithm = algorithm
                break
            gmsh.model.mesh.clear()
        else:
            raise MeshingError("no tetrahedra (with gmsh's 2D algorithms "
                               f"{list(self.SURFACE_ALGORITHMS)})")
        # Netgen's optimiser removes the slivers with all four vertices on a particle,
        # which curving its surface would invert (measured: min det J ratio -4.9 on a
        # sphere at size_near = radius / 2.5 without it, 0.48 with it)
        with _quiet_stdout():  # Netgen prints "BFGS update error" lines of its own
            gmsh.model.mesh.optimize("Netgen")

    @staticmethod
    def _owner(face: int, box: Box, particles: Sequence[Placed]) -> int:
        """-1 for a face of the box, else the particle whose surface it lies on, from a
        point of the face (OpenCASCADE's bounding boxes are padded by an absolute
        tolerance, too coarse for a box of millimetres)."""
        lo, hi = gmsh.model.getParametrizationBounds(2, face)
        uv = 0.5 * (np.asarray(lo) + np.asarray(hi))
        x = np.asarray(gmsh.model.getValue(2, face, list(uv)))
        half = box.half
        if np.any(np.abs(np.abs(x) - half) < 1e-9 * float(half.max())):
            return -1
        # the particle on whose surface the point lies: inside it when pulled 0.1 %
        # towards its centre, outside when pushed 0.1 % away
        best, where = np.inf, -1
        for k, p in enumerate(particles):
            q = p.local(x[None, :])
            inner = bool(p.body.inside(0.999 * q)[0])
            outer = bool(p.body.inside(1.001 * q)[0])
            miss = 0.0 if inner and not outer else float(np.linalg.norm(x - p.center))
            if miss < best:
                best, where = miss, k
        return where


def _ratios(x: np.ndarray) -> np.ndarray:
    """min over check points (the nodes and the centroid) of det J (P2 map) / det J of
    the straight tetrahedron, per cell of the nodes x (c, 10, 3)."""
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0, 0],
                    [0, 0.5, 0], [0, 0, 0.5], [0.5, 0.5, 0], [0.5, 0, 0.5],
                    [0, 0.5, 0.5], [0.25, 0.25, 0.25]], dtype=float)
    el = basix.create_element(basix.ElementFamily.P, basix.CellType.tetrahedron, 2,
                              basix.LagrangeVariant.equispaced)
    d = np.asarray(el.tabulate(1, pts))[1:, :, :, 0]  # (3, points, 10)
    e = x[:, 1:4] - x[:, :1]
    straight = np.linalg.det(e.transpose(0, 2, 1))
    worst = np.full(len(x), np.inf)
    for i in range(len(pts)):
        J = np.einsum("cnk,jn->ckj", x, d[:, i, :])  # (c, 3 coords, 3 ref)
        worst = np.minimum(worst, np.linalg.det(J) / straight)
    return worst


def min_jacobian_ratio(mesh: dolfinx.mesh.Mesh) -> float:
    """The least :func:`_ratios` over the owned cells of all ranks: <= 0 where a curved
    element is inverted."""
    n_local = mesh.topology.index_map(3).size_local
    x = mesh.geometry.x[mesh.geometry.dofmaps[0][:n_local]]
    worst = float(_ratios(x).min()) if len(x) else np.inf
    return float(mesh.comm.allreduce(worst, op=MPI.MIN))


# a curved element whose det J ratio would fall below this keeps its surface edges straight
KEEP_STRAIGHT_BELOW = 0.05


def _shared_sum(mesh: dolfinx.mesh.Mesh, values: np.ndarray) -> np.ndarray:
    """Per geometry node (local, ghosts included), ``values`` (n, k) summed over every
    rank that has the node: the ranks agree on each node shared across them."""
    k = values.shape[1]
    vec = dolfinx.la.vector(mesh.geometry.index_map(), bs=k)
    vec.array[:] = values.ravel()
    vec.scatter_reverse(dolfinx.la.InsertMode.add)
    vec.scatter_forward()
    return vec.array.reshape(-1, k).copy()


def curve_surfaces(mesh: dolfinx.mesh.Mesh, tags: dolfinx.mesh.MeshTags,
                   particles: Sequence[Placed]) -> int:
    """Move each particle-surface edge's midside node onto the particle's surface, but
    in elements that it would leave with a det J ratio under KEEP_STRAIGHT_BELOW; the
    number of surface edges kept straight (all ranks). A node moved or kept straight
    on one rank is so on every rank that has it (a rank may hold a surface edge without
    its facet)."""
    x = mesh.geometry.x
    cells = mesh.geometry.dofmaps[0]
    moved = np.zeros(len(x))
    target = np.zeros((len(x), 3))
    for k, p in enumerate(particles):
        facets = tags.find(PARTICLE + k)
        if not len(facets):
            continue
        nodes = dolfinx.mesh.entities_to_geometry(mesh, 2, facets)
        mids = np.unique(np.asarray(nodes)[:, 3:])
        target[mids] = p.world(p.body.onto(p.local(x[mids])))
        moved[mids] = 1.0
    summed = _shared_sum(mesh, np.column_stack([target, moved]))
    on = summed[:, 3] > 0.0
    chord = x.copy()
    x[on] = summed[on, :3] / summed[on, 3:]
    straight = np.zeros(len(x), dtype=bool)
    for _ in range(10):
        bad = _ratios(x[cells]) < KEEP_STRAIGHT_BELOW if len(cells) else np.zeros(0, bool)
        flag = np.zeros((len(x), 1))
        flag[np.unique(cells[bad])] = 1.0
        reset = (_shared_sum(mesh, flag)[:, 0] > 0.0) & on & ~straight
        if not mesh.comm.allreduce(int(reset.sum()), op=MPI.SUM):
            break
        x[reset] = chord[reset]
        straight |= reset
    n = int(straight[:mesh.geometry.index_map().size_local].sum())
    return int(mesh.comm.allreduce(n, op=MPI.SUM))
