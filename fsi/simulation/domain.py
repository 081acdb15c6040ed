"""The fluid domain of a step: the particles' interface loops as gmsh gets them
(rounded, :meth:`Domain.snap`), the channel window (following the particles or not),
and the checks that stop a run cleanly where no fluid mesh can be made."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import overload

import numpy as np

from fsi.config.case import Channel, Mesh
from fsi.geometry import layout
from fsi.mesh.remesh import straighten
from fsi.particles import contact
from fsi.particles.protocols import Particle
from fsi.simulation.diagnostics import SimulationStopped


@dataclass
class Domain:
    """The channel window and the loops in it; ``contact`` the repulsive force (None:
    a close pair stops)."""

    mesh: Mesh
    channel: Channel
    contact: contact.ContactModel | None = None
    window_center: float = 0.0

    @overload
    def snap(self, a: np.ndarray) -> np.ndarray: ...

    @overload
    def snap(self, a: float) -> float: ...

    def snap(self, a: np.ndarray | float) -> np.ndarray | float:
        """Round the geometry handed to gmsh to q = 1e-5 of the boundary mesh size.

        gmsh's mesh is a discontinuous function of its input: a point moved by 2e-14 m
        flipped an edge and changed a torque by 3e-8 (tests/test_mpi.py's case). Round-
        off (serial vs MPI, another MUMPS ordering) moves the particles by up to 6e-16 m
        in that case, so a rounded coordinate differs with probability ~6e-16 m / q
        per coordinate and remesh: it happened within eight steps at the former
        quantum of 1e-12 of the channel height; at q = 4e-9 m it is ~3e-4 per run of
        that case (224 coordinates, nine meshes). The mesh boundary is then off the
        particle by < q / 2 = 2e-9 m, against a straight-chord error h^2 / 8R ~ 1e-5 m."""
        q = 1e-5 * self.mesh.size_near
        return np.round(np.asarray(a) / q) * q

    def loops(self, particles: Sequence[Particle]) -> list[np.ndarray]:
        """Every particle's interface loop, rounded (straight-sided: mesh.curved = false)."""
        loops = [self.snap(p.loop_points()) for p in particles]
        return loops if self.mesh.curved else [straighten(lp) for lp in loops]

    def window(self, particles: Sequence[Particle]) -> tuple[float, float]:
        """The channel window (x0, x1), centred on the particles' mean abscissa when
        channel.follow."""
        if self.channel.follow:
            self.window_center = float(self.snap(np.mean([p.center[0] for p in particles])))
        half = 0.5 * self.channel.length
        return self.window_center - half, self.window_center + half

    def check(self, loops: list[np.ndarray], x0: float, x1: float, t: float) -> None:
        """Stop (cleanly) where no fluid mesh can be made (:func:`fsi.geometry.layout.problems`):
        a boundary crossing itself (gmsh then never returns), or another particle, a
        wall or the window's end closer than half of mesh.size_near."""
        h, gap = 0.5 * self.channel.height, 0.5 * self.mesh.size_near
        floor = gap if self.contact is None else self.contact.floor  # contact
        found = layout.problems(loops, h, x0, x1, gap, self_crossing=True, strides=(1, 2),
                                contact_gap=floor)
        if not found:
            return
        q, when = found[0], f"t = {t:g} s"
        k = q.particles[-1]
        x, y = q.point
        if self.contact is not None and q.kind in ("too_close", "wall"):  # contact
            raise SimulationStopped(contact.stop_message(q.kind, when, q.particles, floor))
        raise SimulationStopped({
            "self_crossing": f"{when}: particle {k}'s boundary crosses itself near "
                             f"({x:.4g}, {y:.4g}) m: the solid has folded over (an element "
                             "turned inside out), so no fluid mesh can be made. A finer "
                             "solid mesh (mesh.solid_size), a smaller time.dt or "
                             "particles.law = 'neo_hookean' (SVK softens under strong "
                             "compression) may help",
            "too_close": f"{when}: particles {q.particles[0]} and {k} are closer than "
                         f"{gap:g} m (half of mesh.size_near); contact is not modelled",
            "wall": f"{when}: particle {k} reached a wall (gap < {gap:g} m)",
            "window": f"{when}: particle {k} left the channel window [{x0:g}, {x1:g}] m "
                      "(use channel.follow = true for a long run)",
        }[q.kind])
