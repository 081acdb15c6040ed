"""The checks and automatic mesh sizes of a 3D case (``channel.depth`` > 0).

A 3D case has rigid particles of the bodies in ``geometries/`` (sphere, spheroid,
fiber) in a box; what 3D does not have yet is refused by name (deformable particles,
suspensions, the periodic channel, following the particles, stopping after a turn,
checkpoints, a wall-clock limit per step). 3D has no contact model: the
``[contact]`` table is not used, and a run stops when particles come within
mesh.size_near / 2 of each other or of the box.

Automatic sizes (as in 2D, :mod:`fsi.config.mesh_sizes`): ``size_near`` = min over the
particles of (length, diameter) / 8, ``size_far`` = the box's smallest side / 8 (at
least size_near), the size growing by ``mesh.growth`` per unit distance in between.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import geometries
from fsi.config.schema import fail
from fsi.geometry import rotation3d

# a case is a fsi.config.case.Case (which imports this module: typed Any here)
Case = Any

ELEMENTS_THROUGH = 8  # across a body's smaller dimension
ELEMENTS_ACROSS = 8  # across the box's smallest side
# gmsh's tetrahedra per (size)^3 of volume, from the demos' meshes (the sphere's 6201,
# the spheroid's 9493 and 17994 at size_near 0.2 and 0.1 mm): the estimate is within
# 20 % of those counts
TETS_PER_SIZE3 = 4.5


def bodies(case: Case) -> list[geometries.Body]:
    return [geometries.make_body(p.shape, p.length, p.aspect_ratio) for p in case.particles]


def pose(p: Any) -> tuple[np.ndarray, np.ndarray]:
    """A particle spec's centre (3,) and rotation (+x to its axis)."""
    return np.array(p.center, dtype=float), rotation3d.aligning(np.array(p.axis))


def check(case: Case, raw: list[dict[str, Any]]) -> None:
    """Refuse what 3D does not do, fill the automatic mesh sizes and check that every
    particle lies in the box, clear of its faces and of the others by mesh.size_near."""
    src = case.source
    ch = case.channel
    for key, bad, why in (
            ("channel.periodic", ch.periodic, "the periodic channel is 2D only"),
            ("channel.follow", ch.follow, "a 3D box does not follow the particles"),
            ("suspension.count", case.suspension.count,
             "3D suspensions are not placed yet: list the particles"),
            ("suspension.area_fraction", case.suspension.area_fraction,
             "3D suspensions are not placed yet: list the particles"),
            ("time.stop_after_turn", case.time.stop_after_turn,
             "a 3D run goes to time.end"),
            ("time.max_wall_per_step", case.time.max_wall_per_step,
             "a 3D run has no wall-clock guard yet"),
            ("output.checkpoint_every", case.output.checkpoint_every,
             "a 3D run does not write checkpoints yet")):
        if bad:
            raise fail(src, key, bad, f"not with channel.depth > 0 ({why})")
    names = sorted(geometries.bodies())
    for i, (p, given) in enumerate(zip(case.particles, raw, strict=True)):
        label = f"particles[{i}]"
        if p.shape not in geometries.bodies():
            raise fail(src, f"{label}.shape", p.shape,
                       f"a 3D case (channel.depth > 0) takes {', '.join(names)}")
        if p.model != "rigid":
            raise fail(src, f"{label}.model", p.model, "3D particles are rigid")
        if "center" in given and len(p.center) != 3:
            raise fail(src, f"{label}.center", p.center,
                       "must be three numbers [x, y, z] in a 3D case (channel.depth > 0)")
        if len(p.center) == 2:
            p.center = [*p.center, 0.0]
        if "angle" in given and p.angle != 0.0:
            raise fail(src, f"{label}.angle", p.angle,
                       "a 3D particle's orientation is its axis = [px, py, pz]")
        if not np.linalg.norm(p.axis) > 0.0:
            raise fail(src, f"{label}.axis", p.axis, "must not be zero")
        p.axis = [float(v) for v in np.array(p.axis) / np.linalg.norm(p.axis)]
        if p.shape == "sphere" and p.aspect_ratio != 1.0:
            if "aspect_ratio" in given:
                raise fail(src, f"{label}.aspect_ratio", p.aspect_ratio, "a sphere has 1")
            p.aspect_ratio = 1.0
        if p.shape == "fiber" and p.aspect_ratio < 1.0:
            raise fail(src, f"{label}.aspect_ratio", p.aspect_ratio,
                       "a fibre's length / diameter must be >= 1")
        if any(p.velocity):
            raise fail(src, f"{label}.velocity", p.velocity,
                       "3D particles start at their force- and torque-free velocities "
                       "(Stokes flow has no memory)")
    shapes = bodies(case)
    _sizes(case, shapes)
    m = case.mesh
    if m.strips != 1:
        raise fail(src, "mesh.strips", m.strips, "must be 1 in 3D (strips are for 2D "
                   "channels)")
    for i, b in enumerate(shapes):
        if min(b.length, b.diameter) < 2 * m.size_near:
            raise fail(src, f"particles[{i}].length", case.particles[i].length,
                       f"the body's smaller dimension {min(b.length, b.diameter):g} m must "
                       f"be >= 2 mesh.size_near = {2 * m.size_near:g} m")
    est = estimate_tetrahedra(case, shapes)
    if est > m.max_elements:
        raise fail(src, "mesh.size_near", m.size_near,
                   f"the fluid mesh would have ~{est:.3g} tetrahedra (size_near "
                   f"{m.size_near:g} m, size_far {m.size_far:g} m), over mesh.max_elements "
                   f"= {m.max_elements}: check the sizes (SI units: m), or raise "
                   "mesh.max_elements")
    half = 0.5 * np.array([ch.length, ch.height, ch.depth])
    gap = m.size_near
    placed = []
    for i, (p, b) in enumerate(zip(case.particles, shapes, strict=True)):
        c, R = pose(p)
        d = outside(b, c, R, half, gap)
        if d is not None:
            name = "xyz"[d]
            side = ("channel.length", "channel.height", "channel.depth")[d]
            raise fail(src, f"particles[{i}].center", p.center,
                       f"the particle reaches out of the box in {name} ({side} = "
                       f"{2 * half[d]:g} m), or within mesh.size_near = {gap:g} m "
                       "of its face")
        placed.append((b, c, R))
    for i in range(len(placed)):
        for j in range(i):
            if overlap(placed[i], placed[j], gap):
                raise fail(src, f"particles[{i}].center", case.particles[i].center,
                           f"overlaps particles[{j}] (or is closer than mesh.size_near = "
                           f"{gap:g} m)")


def outside(b: geometries.Body, c: np.ndarray, R: np.ndarray, half: np.ndarray,
            gap: float) -> int | None:
    """The first axis (0, 1, 2) along which body b at centre c, turned by R, comes
    within ``gap`` of the box's faces at +-half, or None."""
    # along world +-x, +-y, +-z: in the body frame the rows of R
    reach = b.reach(np.vstack([R, -R]))
    for d in range(3):
        if c[d] + reach[d] + gap > half[d] or c[d] - reach[d + 3] - gap < -half[d]:
            return d
    return None


def overlap(a: tuple[geometries.Body, np.ndarray, np.ndarray],
             b: tuple[geometries.Body, np.ndarray, np.ndarray], gap: float) -> bool:
    """Whether a's surface, pushed out by ``gap``, enters b or b's enters a's."""
    for (s, cs, Rs), (o, co, Ro) in ((a, b), (b, a)):
        pts = s.surface_points(16)
        r = np.linalg.norm(pts, axis=1)
        out = pts * ((r + gap) / np.maximum(r, 1e-300))[:, None]
        world = out @ Rs.T + cs
        if o.inside((world - co) @ Ro).any():
            return True
    return False


def _sizes(case: Case, shapes: list[geometries.Body]) -> None:
    m, ch = case.mesh, case.channel
    if m.size_near <= 0.0:
        m.size_near = min(min(b.length, b.diameter) for b in shapes) / ELEMENTS_THROUGH
    if m.size_far <= 0.0:
        m.size_far = max(m.size_near, min(ch.length, ch.height, ch.depth) / ELEMENTS_ACROSS)
    if m.refine_distance <= 0.0:
        m.refine_distance = max(m.size_far - m.size_near, 0.0) / m.growth
    if m.size_far < m.size_near:
        raise fail(case.source, "mesh.size_far", m.size_far,
                   f"must be >= mesh.size_near = {m.size_near:g} m")


def estimate_tetrahedra(case: Case, shapes: list[geometries.Body]) -> float:
    """The fluid mesh's tetrahedra, estimated as TETS_PER_SIZE3 x int dV / size^3 over
    the box (the size from the radial distance to the nearest particle's surface)."""
    m, ch = case.mesh, case.channel
    n = 24
    axes = [(np.arange(n) + 0.5) / n * s - 0.5 * s for s in (ch.length, ch.height, ch.depth)]
    X = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    dist = np.full(len(X), np.inf)
    for p, b in zip(case.particles, shapes, strict=True):
        c, R = pose(p)
        d = (X - c) @ R  # body frame
        r = np.linalg.norm(d, axis=1)
        # the distance along the ray from the centre to the surface
        rho = np.linalg.norm(b.onto(d / np.maximum(r, 1e-300)[:, None]), axis=1)
        dist = np.minimum(dist, np.maximum(r - rho, 0.0))
    slope = (m.size_far - m.size_near) / m.refine_distance if m.refine_distance else 0.0
    size = np.minimum(m.size_near + slope * dist, m.size_far)
    cell = ch.length * ch.height * ch.depth / len(X)
    return float(TETS_PER_SIZE3 * np.sum(cell / size**3))
