"""What the coupler needs of a particle: the :class:`Particle` protocols.

A particle is coupled to the fluid in one of two ways, named by its ``coupling``:

- ``"rigid"`` (:class:`RigidBody`): three rigid-body degrees of freedom. On one fluid
  mesh its wrench is affine in its velocity, F = F0 + A v, so all such particles are
  advanced together, implicitly (:class:`fsi.particles.rigid.RigidIntegrator`). A body may carry
  a surface velocity of its own (a swimmer) and may have prescribed velocities.
- ``"deformable"`` (:class:`Deformable`): a solid with nodes on its interface loop. It
  takes nodal forces or a prescribed interface motion per Bathe substep and returns
  its interface velocities or reactions (:mod:`fsi.coupling` chooses which).

Everything else (its boundary loop, state, output row, checkpoint) is common. The
coupler and the runner talk to particles only through these methods; a new particle
model is one new module implementing one of the two protocols
(docs/architecture.md shows one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

import geometries


@dataclass(frozen=True)
class InterfaceLoads:
    """Nodal forces on the interface loop (2n, 2) at t + dt/2 and t + dt, and an optional
    implicit rigid-mode load (the fluid's resistance, strong coupling's load split):
    ``rigid_modes`` as made by the particle's ``rigid_mode_load``
    (:class:`fsi.coupling.contracts.StronglyCoupled`), at the loop velocities ``v_ref``
    (half, full) the explicit forces are for."""

    half: np.ndarray
    full: np.ndarray
    rigid_modes: Any = None
    v_ref: tuple[np.ndarray, np.ndarray] | None = None

    @classmethod
    def held(cls, f: np.ndarray) -> InterfaceLoads:
        """One load held over the step (the explicit scheme)."""
        return cls(f, f)


@dataclass(frozen=True)
class InterfaceMotion:
    """Interface loop velocities (2n, 2) at t + dt/2 and t + dt, prescribed to the solid."""

    v_half: np.ndarray
    v_full: np.ndarray


@dataclass(frozen=True)
class InterfaceStep:
    """What a deformable particle's step produced, on its interface loop."""

    v_half: np.ndarray  # loop velocities at t + dt/2
    v_full: np.ndarray  # and t + dt
    # with a prescribed motion: the nodal forces the fluid must exert, per substep
    reactions: tuple[np.ndarray, np.ndarray] | None
    newton_iterations: int = 0
    newton_retries: int = 0


@dataclass(frozen=True)
class ParticleRow:
    """A particle's part of one time-series row (SI)."""

    center: np.ndarray
    angle: float
    velocity: np.ndarray  # (vx, vy, omega)
    acceleration: np.ndarray  # (ax, ay, alpha)
    deformation: float
    end_to_end: np.ndarray  # tip-to-tip vector of the long axis [m]
    elastic_energy: float  # J/m
    kinetic_energy: float  # J/m


class Particle(Protocol):
    """Common to every particle model."""

    shape: geometries.Shape
    mass: float  # kg/m
    inertia: float  # polar moment about the centroid, kg m^2/m

    @property
    def coupling(self) -> str:
        """How it couples, "rigid" | "deformable" (a class attribute of the model)."""
        ...

    @property
    def center(self) -> np.ndarray: ...

    @property
    def angle(self) -> float: ...

    @property
    def v(self) -> np.ndarray:
        """(vx, vy, omega) of the particle (rigid fit for a deformable one)."""
        ...

    @property
    def a(self) -> np.ndarray: ...

    def loop_points(self) -> np.ndarray:
        """The interface nodes (2n, 2) counter-clockwise, vertex / midside alternating."""
        ...

    def loop_velocity(self) -> np.ndarray:
        """The interface nodes' velocities (2n, 2)."""
        ...

    def mode_velocity(self, mode: np.ndarray, points: np.ndarray | None = None) -> np.ndarray:
        """Velocity at ``points`` (default: the loop) of the rigid motion (U, V, Omega)
        about the centre."""
        ...

    def row(self) -> ParticleRow:
        """The particle's output at the current time."""
        ...

    def turn_angle(self) -> float:
        """The direction [rad] whose unwrapped change is how far the particle turned
        (time.stop_after_turn)."""
        ...

    def displacement(self) -> Any:
        """The displacement field to write (a dolfinx Function), or None."""
        ...

    def solver_work(self) -> tuple[int, int]:
        """Newton iterations and line-search retries so far (0, 0 without Newton)."""
        ...

    def checkpoint(self) -> dict[str, Any]:
        """Everything the particle needs to continue exactly (arrays and numbers): what
        a restart reads from disk and what a retaken step or coupling iteration starts
        from again (:meth:`restore_checkpoint`)."""
        ...

    def restore_checkpoint(self, state: dict[str, Any]) -> None: ...

    def translate(self, d: np.ndarray) -> None:
        """Move the particle by ``d`` (2,) [m], rigidly, nothing else changed: a
        periodic channel's particle seen through its other end."""
        ...

    def close(self) -> None:
        """Free solver resources."""
        ...


class RigidBody(Particle, Protocol):
    """Three rigid-body dofs advanced by :class:`fsi.particles.rigid.RigidIntegrator`."""

    q: np.ndarray  # (x, y, angle)
    M: np.ndarray  # (3, 3) mass matrix

    @property
    def v(self) -> np.ndarray: ...

    @v.setter
    def v(self, value: np.ndarray) -> None: ...

    @property
    def a(self) -> np.ndarray: ...

    @a.setter
    def a(self, value: np.ndarray) -> None: ...

    def surface_velocity(self, points: np.ndarray) -> np.ndarray | None:
        """Velocity (2n, 2) of the boundary relative to the rigid motion (a swimmer's
        slip), or None."""
        ...

    def prescribed_velocity(self, t: float) -> np.ndarray:
        """(U, V, Omega) at time t where prescribed, NaN where free (all NaN: free)."""
        ...


class Deformable(Particle, Protocol):
    """A solid meshed on its own reference configuration, coupled at its loop nodes:
    what every coupling scheme uses. What one scheme needs beyond it is a protocol of
    that scheme's (:mod:`fsi.coupling.contracts`: the strong splits' rigid-mode fit,
    the load split's implicit rigid-mode force, the motion split's interface maps;
    :mod:`fsi.coupling.stability`: the explicit stable step's interface response)."""

    youngs_modulus: float  # Pa, the stiffness scale that chooses the coupling split

    @property
    def initialized(self) -> bool:
        """Whether the initial acceleration is set."""
        ...

    def initialize(self, loads: np.ndarray | None, rigid: bool = False) -> None:
        """a(0) consistent with interface ``loads`` (2n, 2); None: a(0) = 0. ``rigid``:
        only the rigid acceleration the loads' net force and torque give."""
        ...

    def at_rest(self) -> bool: ...

    def step(self, dt: float, loads: InterfaceLoads | None = None,
             motion: InterfaceMotion | None = None) -> InterfaceStep:
        """One Bathe step under ``loads`` or with the interface ``motion``."""
        ...
