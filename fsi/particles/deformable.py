"""A deformable particle (the case's model = "svk", any law of fsi.solid.materials): its reference
quad mesh, interface loop and kinematics.

The reference mesh is a gmsh quadrilateral mesh of the shape, made second order
(9-node quads) with the boundary midside nodes on the exact outline. The
interface loop is the ordered list of boundary nodes (vertex, midside, ...)
counter-clockwise; the fluid mesh uses exactly these nodes.

Orientation of a deformable particle: the rotation of the best rigid fit of the
current shape to the reference one (mass weighted), added to the initial angle
and continued over full turns. Angular velocity is the rigid fit of the
velocity field, ``omega = int rho x' x v' / int rho |x'|^2``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from mpi4py import MPI

import dolfinx
import gmsh
import numpy as np
from dolfinx.io import gmsh as gmshio

import geometries
from fsi.config import case as case_mod
from fsi.geometry.kinematics import (
    perp,
    rigid_modes,
    rigid_velocity,
    rotation,
    weighted_rigid_fit,
    weighted_turn,
)
from fsi.mesh.remesh import gmsh_options
from fsi.particles.protocols import InterfaceLoads, InterfaceMotion, InterfaceStep, ParticleRow
from fsi.runtime.petsc_options import OptionValue
from fsi.solid.solid import (
    LowRankLoad,
    PrescribedMotion,
    Solid,
    SubstepLoads,
    materials,
    rayleigh_coefficients,
)


def n_boundary(perimeter: float, size: float) -> int:
    """Interface vertices for a boundary element size (even, at least 16)."""
    n = max(16, int(np.ceil(perimeter / size)))
    return n + (n % 2)


# the solid's reference mesh: quiet; all 9-node quadrilaterals (Frontal-Delaunay for
# quads, Blossom recombination), sizes from the boundary (set by reference_mesh and
# restored afterwards: gmsh's options are global to the session)
SOLID_OPTIONS: Mapping[str, float] = MappingProxyType({
    "General.Terminal": 0,
    "Mesh.MeshSizeExtendFromBoundary": 1,
    "Mesh.Algorithm": 8,
    "Mesh.RecombinationAlgorithm": 1,
    "Mesh.RecombineAll": 1,
    "Mesh.SecondOrderLinear": 1,
    "Mesh.SecondOrderIncomplete": 0,
})


def _quad_mesh(shape: geometries.Shape, verts: np.ndarray, mids: np.ndarray,
               size: float) -> Any:
    """gmsh's 9-node quad mesh of the polygon ``verts`` with the boundary midside nodes
    moved to ``mids`` (one model, removed afterwards)."""
    n = len(verts)
    gmsh.model.add("solid")
    try:
        geo = gmsh.model.geo
        pts = [geo.addPoint(float(x), float(y), 0, size) for x, y in verts]
        lines = [geo.addLine(pts[i], pts[(i + 1) % n]) for i in range(n)]
        surf = geo.addPlaneSurface([geo.addCurveLoop(lines)])
        geo.synchronize()
        for ln in lines:
            gmsh.model.mesh.setTransfiniteCurve(ln, 2)
        gmsh.model.addPhysicalGroup(2, [surf], 1)
        gmsh.model.addPhysicalGroup(1, lines, 1)
        gmsh.model.mesh.generate(2)
        gmsh.model.mesh.setOrder(2)
        types, _, _ = gmsh.model.mesh.getElements(2)
        if list(types) != [10]:
            raise RuntimeError(f"solid mesh of {shape.name} is not all 9-node quads: {types}")
        for j, ln in enumerate(lines):
            _, _, node_tags = gmsh.model.mesh.getElements(1, ln)
            gmsh.model.mesh.setNode(int(node_tags[0][2]), [*map(float, mids[j]), 0.0], [])
        return gmshio.model_to_mesh(gmsh.model, MPI.COMM_SELF, 0, gdim=2)
    finally:
        gmsh.model.remove()


def reference_mesh(shape, size: float, angle: float, center: np.ndarray) -> dolfinx.mesh.Mesh:
    """Second-order quadrilateral mesh of ``shape`` placed at ``center``, ``angle``."""
    n = n_boundary(shape.perimeter(), size)
    verts, mids = shape.sample(n)
    for extra in (1, 2, 3):  # all-quad meshes need an even number of boundary edges
        if len(verts) % 2 == 0:
            break
        verts, mids = shape.sample(n + extra)
    n = len(verts)
    R = rotation(angle)
    verts = verts @ R.T + center
    mids = mids @ R.T + center
    own = not gmsh.isInitialized()
    if own:
        gmsh.initialize(interruptible=False)
    try:
        with gmsh_options({**SOLID_OPTIONS, "Mesh.MeshSizeMax": size}):
            data = _quad_mesh(shape, verts, mids, size)
    finally:
        if own:
            gmsh.finalize()
    return data.mesh


@dataclass(frozen=True)
class _RigidModeLoad:
    """The implicit rigid-mode load in solid dofs: F (n, 3) the unit modes' nodal forces,
    Q (3, n) the rigid fit of the interface velocity."""

    F: np.ndarray
    Q: np.ndarray


class DeformableParticle:
    """A deformable particle (the case's ``model = "svk"``, any hyperelastic law): a
    Total-Lagrangian solid, its interface loop and rigid-fit kinematics."""

    coupling = "deformable"

    def __init__(self, shape: geometries.Shape, law: materials.HyperelasticLaw,
                 density: float, size: float, center: np.ndarray, angle: float,
                 damping_ratio: float = 0.0, prefix: str = "fsi_svk_",
                 petsc_options: Mapping[str, OptionValue] | None = None,
                 should_stop: Callable[[], bool] | None = None) -> None:
        self.shape = shape
        self.youngs_modulus = law.youngs_modulus
        mesh = reference_mesh(shape, size, angle, center)
        self.solver = Solid(mesh, law, density, length_scale=shape.length, prefix=prefix,
                            predictor=self._rigid_predictor, petsc_options=petsc_options,
                            should_stop=should_stop)
        if damping_ratio > 0.0:
            w1, w2 = self.solver_frequencies()
            self.solver.set_damping(*rayleigh_coefficients(w1, w2, damping_ratio))
        V = self.solver.V
        self.X = V.tabulate_dof_coordinates()[:, :2].copy()
        self.loop_nodes = self._boundary_loop(mesh, V)
        M = self.solver.M
        self._Mv = M.createVecLeft()
        ones = np.zeros_like(self.X)
        ones[:, 0] = 1.0
        self.mass = self._mdot(ones, ones)
        self.Xc = self._centroid(self.X)
        self.inertia = self._polar(self.X - self.Xc)
        self.angle0 = angle
        self._angle = angle
        self._fit = 0.0
        # the material points at the tips of the long axis
        axis = np.array([np.cos(angle), np.sin(angle)]) * 0.5 * shape.length
        self.tips = [int(np.argmin(np.linalg.norm(self.X - (center + sgn * axis), axis=1)))
                     for sgn in (1.0, -1.0)]

    @classmethod
    def from_case(cls, p: case_mod.ParticleSpec, mesh: case_mod.Mesh, prefix: str = "fsi_svk_",
                  petsc_options: Mapping[str, OptionValue] | None = None,
                  should_stop: Callable[[], bool] | None = None) -> DeformableParticle:
        law = materials.make_law(p.law, p.youngs_modulus, p.poisson_ratio, p.plane)
        # default: size_near, but at least four elements through the thickness so a
        # slender particle can bend
        shape = p.shape_object()
        size = mesh.solid_size if mesh.solid_size > 0 else min(mesh.size_near,
                                                                0.25 * shape.width)
        out = cls(shape, law, p.density, size, np.array(p.center), np.radians(p.angle),
                  p.damping_ratio, prefix, petsc_options, should_stop)
        out.bend(p.curvature)
        return out

    # ------------------------------------------------------------------ helpers

    def _arr(self, f: dolfinx.fem.Function) -> np.ndarray:
        return f.x.array.reshape(-1, 2)

    def _mdot(self, f: np.ndarray, g: np.ndarray) -> float:
        """int rho f . g over the reference, with the consistent mass matrix."""
        tmp = self.solver.M.createVecRight()
        tmp.array[:] = g.ravel()
        self.solver.M.mult(tmp, self._Mv)
        val = float(np.dot(f.ravel(), self._Mv.array))
        tmp.destroy()
        return val

    def _centroid(self, x: np.ndarray) -> np.ndarray:
        e = np.zeros_like(x)
        out = np.zeros(2)
        for c in range(2):
            e[:] = 0.0
            e[:, c] = 1.0
            out[c] = self._mdot(e, x) / self.mass
        return out

    def _polar(self, d: np.ndarray) -> float:
        return self._mdot(d, d)

    @staticmethod
    def _boundary_loop(mesh: dolfinx.mesh.Mesh, V: dolfinx.fem.FunctionSpace) -> np.ndarray:
        """Boundary nodes in order (vertex, midside, vertex, ...), counter-clockwise."""
        mesh.topology.create_connectivity(1, 2)
        facets = dolfinx.mesh.exterior_facet_indices(mesh.topology)
        per_facet = [dolfinx.fem.locate_dofs_topological(V, 1, np.array([f], dtype=np.int32))
                     for f in facets]
        counts: dict[int, int] = {}
        for d in per_facet:
            for n in d:
                counts[int(n)] = counts.get(int(n), 0) + 1
        edges: dict[int, list[tuple[int, int]]] = {}
        for d in per_facet:
            vs = [int(n) for n in d if counts[int(n)] == 2]
            mid = [int(n) for n in d if counts[int(n)] == 1]
            edges.setdefault(vs[0], []).append((vs[1], mid[0]))
            edges.setdefault(vs[1], []).append((vs[0], mid[0]))
        start = next(iter(edges))
        walk = [start]
        prev, cur = -1, start
        while True:
            nxt = [e for e in edges[cur] if e[0] != prev] if prev >= 0 else edges[cur][:1]
            v, m = nxt[0]
            walk.append(m)
            if v == start:
                break
            walk.append(v)
            prev, cur = cur, v
        loop = np.array(walk)
        x = V.tabulate_dof_coordinates()[loop[0::2], :2]
        area = 0.5 * np.sum(x[:, 0] * np.roll(x[:, 1], -1) - np.roll(x[:, 0], -1) * x[:, 1])
        if area < 0:
            loop = np.concatenate([loop[:1], loop[1:][::-1]])
        return loop

    # ------------------------------------------------------------------ interface
    def positions(self) -> np.ndarray:
        return self.X + self._arr(self.solver.u)

    def loop_points(self) -> np.ndarray:
        return self.positions()[self.loop_nodes]

    def loop_impedance(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.solver.substep_impedances(self._loop_dofs(), dt)

    def loop_velocity(self) -> np.ndarray:
        return self._arr(self.solver.v)[self.loop_nodes].copy()

    def mode_velocity(self, mode: np.ndarray, points: np.ndarray | None = None) -> np.ndarray:
        return rigid_velocity(mode, self.loop_points() if points is None else points,
                              self.center)

    # ------------------------------------------------------------------ kinematics
    @property
    def center(self) -> np.ndarray:
        return self._centroid(self.positions())

    @property
    def angle(self) -> float:
        return self._angle

    def _update_angle(self) -> None:
        x = self.positions()
        fit = weighted_turn(self.X - self.Xc, x - self._centroid(x), self._mdot)
        step = (fit - self._fit + np.pi) % (2 * np.pi) - np.pi
        self._fit = fit
        self._angle += step

    def _rigid_fit(self, field: np.ndarray) -> np.ndarray:
        """(U, V, Omega): the mass-weighted rigid fit of ``field`` on the current body."""
        _, _, mean, omega = weighted_rigid_fit(self.positions(), field, self._mdot,
                                               self._centroid)
        return np.array([mean[0], mean[1], omega])

    def _rigid_predictor(self, u: np.ndarray, v: np.ndarray, tau: float) -> np.ndarray:
        """Newton start: the current shape carried a time tau by its rigid-body motion
        (exact for a rigid rotation, where u + tau v would stretch a stiff body)."""
        vel = v.reshape(-1, 2)
        c, d, vc, omega = weighted_rigid_fit(self.X + u.reshape(-1, 2), vel, self._mdot,
                                             self._centroid)
        moved = c + vc * tau + d @ rotation(omega * tau).T
        # the deformation rate not explained by the rigid motion, to first order
        rest = vel - vc - omega * perp(d)
        return (moved + tau * rest - self.X).ravel()

    @property
    def v(self) -> np.ndarray:
        return self._rigid_fit(self._arr(self.solver.v))

    @property
    def a(self) -> np.ndarray:
        return self._rigid_fit(self._arr(self.solver.a))

    def energies(self) -> tuple[float, float]:
        """Stored and kinetic energy per unit depth [J/m]."""
        return self.solver.energies()

    def deformation(self) -> float:
        return self.solver.rms_strain()

    def end_to_end(self) -> np.ndarray:
        """Vector from the trailing to the leading tip (material points) [m]."""
        x = self.positions()
        return x[self.tips[0]] - x[self.tips[1]]

    def row(self) -> ParticleRow:
        elastic, kinetic = self.energies()
        return ParticleRow(self.center, self.angle, self.v.copy(), self.a.copy(),
                           self.deformation(), self.end_to_end(), elastic, kinetic)

    def turn_angle(self) -> float:
        """Direction of the end-to-end vector (a bending fibre's own angle lags it)."""
        e = self.end_to_end()
        return float(np.arctan2(e[1], e[0]))

    def displacement(self) -> dolfinx.fem.Function:
        return self.solver.u

    def solver_work(self) -> tuple[int, int]:
        return self.solver.newton_iterations, self.solver.newton_retries

    def checkpoint(self) -> dict[str, Any]:
        u, v, a, t, initialized = self.solver.state()
        return {"u": u, "v": v, "a": a, "t": t, "initialized": initialized,
                "angle": self._angle, "fit": self._fit}

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        self.solver.set_state((state["u"], state["v"], state["a"], state["t"],
                               bool(state["initialized"])))
        self._angle, self._fit = state["angle"], state["fit"]

    def translate(self, d: np.ndarray) -> None:
        """Every node moved by ``d``: a Total-Lagrangian solid's displacement shifted
        (its strains, velocities and accelerations are unchanged)."""
        self._arr(self.solver.u)[:] += d

    def close(self) -> None:
        self.solver.destroy()

    # ------------------------------------------------------------------ coupling
    @property
    def initialized(self) -> bool:
        return self.solver.initialized

    def initialize(self, loads: np.ndarray | None, rigid: bool = False) -> None:
        self.solver.initialize_acceleration(None if loads is None else self.embed(loads),
                                            rigid)

    def at_rest(self) -> bool:
        return not np.any(self.solver.v.x.array)

    def rigid_mode_load(self, mode_forces: np.ndarray, points: np.ndarray) -> _RigidModeLoad:
        F = np.column_stack([self.embed(m) for m in mode_forces])
        return _RigidModeLoad(F, self.rigid_fit_rows(points))

    def rigid_rates(self, load: _RigidModeLoad, v: np.ndarray) -> np.ndarray:
        return load.Q @ self.embed(v)

    def rigid_mode_force(self, load: _RigidModeLoad, dv: np.ndarray) -> np.ndarray:
        return self.restrict(load.F @ (load.Q @ self.embed(dv)))

    def step(self, dt: float, loads: InterfaceLoads | None = None,
             motion: InterfaceMotion | None = None) -> InterfaceStep:
        """One Bathe step under interface ``loads`` (per substep, loop order, with the
        implicit rigid-mode part if given) or with the interface moving at ``motion``'s
        velocities at t + dt/2 and t + dt (then the reactions are returned)."""
        s = self.solver
        sub = None
        if loads is not None:
            lowrank = None
            if loads.rigid_modes is not None:
                assert loads.v_ref is not None
                refs = (self.embed(loads.v_ref[0]), self.embed(loads.v_ref[1]))
                lowrank = LowRankLoad(loads.rigid_modes.F, loads.rigid_modes.Q, refs)
            sub = SubstepLoads(self.embed(loads.half), self.embed(loads.full), lowrank)
        prescribed = None
        if motion is not None:
            nodes = self.loop_nodes
            un = self._arr(s.u)[nodes]
            vn = self._arr(s.v)[nodes]
            uh = un + 0.25 * dt * (vn + motion.v_half)  # trapezoidal rule over dt/2
            u1 = (dt * motion.v_full - un + 4.0 * uh) / 3.0  # three-point backward
            prescribed = PrescribedMotion(nodes, uh, u1)
        res = s.step(dt, sub, prescribed)
        self._update_angle()
        return InterfaceStep(self.restrict(res.v_half), self.restrict(s.v.x.array),
                             res.reactions, res.newton_iterations, res.newton_retries)

    def embed(self, loop_values: np.ndarray) -> np.ndarray:
        """Loop-ordered nodal values (2n, 2) as a solid dof vector."""
        f = np.zeros_like(self.X)
        np.add.at(f, self.loop_nodes, loop_values)
        return f.ravel()

    def restrict(self, dof_values: np.ndarray) -> np.ndarray:
        """Solid dof vector -> loop-ordered nodal values (2n, 2)."""
        return dof_values.reshape(-1, 2)[self.loop_nodes].copy()

    def rigid_fit_rows(self, points: np.ndarray) -> np.ndarray:
        """(3, n_dofs): least-squares rigid motion (U, V, Omega) about the centroid of
        the interface velocity, as a functional on the solid dof vector."""
        phi = rigid_modes(points, self.center)
        fit = np.linalg.solve(phi.T @ phi, phi.T)  # (3, 2n) on loop-ordered values
        rows = np.zeros((3, self.X.size))
        dofs = (2 * self.loop_nodes[:, None] + np.arange(2)[None, :]).ravel()
        # a node appears once in the loop, so plain assignment embeds the functional
        rows[:, dofs] = fit
        return rows

    def interface_response(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`fsi.solid.solid.Solid.response` to unit loads on the loop dofs (loop order,
        x and y per node)."""
        return self.solver.response(self._loop_dofs(), tau)

    def _loop_dofs(self) -> np.ndarray:
        """The solid dofs of the loop nodes, loop order, x and y per node."""
        return (2 * self.loop_nodes[:, None] + np.arange(2)[None, :]).ravel()

    def set_rigid_velocity(self, q: np.ndarray) -> None:
        """Velocity field of the rigid motion q = (U, V, Omega) about the centroid."""
        self.solver.v.x.array[:] = rigid_velocity(q, self.positions(), self.center).ravel()

    def bend(self, curvature: float) -> None:
        """Start bent: the straight reference mapped onto a circular arc of the given
        centreline curvature [1/m] (positive: bulging to the long axis' left), at rest,
        stressed; the centroid stays."""
        if curvature == 0.0:
            return
        Rm = rotation(self.angle0)
        loc = (self.X - self.Xc) @ Rm  # (along, across) the long axis
        R = 1.0 / curvature
        th = loc[:, 0] / R
        bent = np.column_stack([(R - loc[:, 1]) * np.sin(th),
                                R - (R - loc[:, 1]) * np.cos(th)])
        bent -= bent.mean(axis=0)
        u = (bent - loc) @ Rm.T
        u -= self._centroid(u)
        self.solver.u.x.array[:] = u.ravel()
        self._fit = 0.0
        self._update_angle()

    def solver_frequencies(self) -> tuple[float, float]:
        """The two lowest elastic natural frequencies [rad/s] (SLEPc, rigid modes skipped)."""
        elastic = self.solver.natural_frequencies(self.shape.length)
        if len(elastic) < 2:
            raise RuntimeError("could not find two elastic natural frequencies")
        return elastic[0], elastic[1]
