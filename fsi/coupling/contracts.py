"""What a coupling scheme asks of the fluid and of the deformable particles, and what
one step gives and returns.

Every scheme advances the deformable particles one step on the step's fluid mesh and
factorisation (:class:`CouplingScheme`: ``advance(StepInput) -> CouplingResult``). The
particle side is :class:`fsi.particles.protocols.Deformable`, what every scheme uses;
what one scheme needs beyond it is a small protocol of its own here:

- :class:`StronglyCoupled` (both strong splits): the rigid-mode fit of loop velocities
  and the release with a rigid velocity;
- :class:`LoadCoupled` (the load split): the implicit rigid-mode force;
- :class:`MotionCoupled` (the motion split): the loop's Dirichlet-to-Neumann maps.

A particle model implements the ones of the schemes it is run with; a scheme refuses a
particle that lacks them (:func:`require`). The fluid side is :class:`FluidSolves`
(:class:`fsi.fluid.stokes.StokesSolver` in a run, a fake in the unit tests).
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from fsi.particles.protocols import Deformable

if TYPE_CHECKING:
    from fsi.particles.contact import StepContact

# (velocity per particle, None: held still; walls moving)
Problem = tuple[list[np.ndarray | None], bool]
# (velocity per Dirichlet particle, walls moving, force the fluid exerts on each free one)
FreeProblem = tuple[list[np.ndarray | None], bool, list[np.ndarray]]


class CouplingDiverged(RuntimeError):
    """The strong coupling did not converge in its iterations."""


class FluidSolves(Protocol):
    """The fluid solves a scheme makes on the step's mesh
    (:class:`fsi.fluid.stokes.StokesSolver`)."""

    def solve_many(self, problems: list[Problem], keep: bool = False
                   ) -> list[list[np.ndarray]]:
        """Per problem, the nodal forces (n, 2) the fluid exerts on every particle's loop,
        every interface Dirichlet."""
        ...

    def factor_free(self, free: list[int], robin: list[np.ndarray] | None = None) -> None:
        """A second factorisation with the loops of particles ``free`` left free (nodal
        forces given there), with the Robin impedances ``robin`` (2n x 2n each)."""
        ...

    def solve_free(self, problems: list[FreeProblem],
                   reference: list[list[np.ndarray]] | None = None
                   ) -> list[list[np.ndarray]]:
        """Per problem, the fluid velocity (n, 2) at each free loop: momentum rows
        (K x)_i + (Z v)_i = -f_i + (Z v*)_i there, v* the ``reference`` velocities."""
        ...


@runtime_checkable
class StronglyCoupled(Deformable, Protocol):
    """What both strong splits need beyond :class:`Deformable`."""

    def rigid_mode_load(self, mode_forces: np.ndarray, points: np.ndarray) -> Any:
        """The implicit rigid-mode load of :class:`fsi.particles.protocols.InterfaceLoads`
        from the nodal forces (3, 2n, 2) of the unit rigid modes on this mesh's loop
        ``points``."""
        ...

    def rigid_rates(self, load: Any, v: np.ndarray) -> np.ndarray:
        """(U, V, Omega): the least-squares rigid fit of loop velocities ``v`` under
        ``load``'s fit (the functional the implicit load uses)."""
        ...

    def set_rigid_velocity(self, q: np.ndarray) -> None:
        """Velocity field of the rigid motion (U, V, Omega) about the centroid."""
        ...


@runtime_checkable
class LoadCoupled(StronglyCoupled, Protocol):
    """The load split: the solid takes the fluid's load with its own rigid-mode
    resistance implicit."""

    def rigid_mode_force(self, load: Any, dv: np.ndarray) -> np.ndarray:
        """Loop forces of the implicit load for a change ``dv`` of loop velocities."""
        ...


@runtime_checkable
class MotionCoupled(StronglyCoupled, Protocol):
    """The motion split: the solid takes the interface motion and returns reactions."""

    def loop_impedance(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reactions on the loop per unit loop velocity over a step dt, the interior
        free (each 4n x 4n [N s/m^2], order of ``loop_velocity().ravel()``): the Bathe
        substeps' Dirichlet-to-Neumann maps Z_hh, Z_1h, Z_11, dr_h = Z_hh dv_h,
        dr_1 = Z_1h dv_h + Z_11 dv_1 (the Robin impedance)."""
        ...


def require(solids: Sequence[Deformable], contract: Any, scheme: str) -> list[Any]:
    """``solids`` as the ``contract`` (a runtime-checkable protocol) the scheme needs, or
    a TypeError naming what the first particle model that lacks it is missing."""
    for j, p in enumerate(solids):
        if not isinstance(p, contract):
            # as isinstance looks (statically: no property is evaluated); a method set
            # to None counts as missing
            missing = sorted(name for name in contract.__protocol_attrs__
                             if inspect.getattr_static(p, name, None) is None)
            raise TypeError(f"deformable particle {j} ({type(p).__name__}) cannot be run "
                            f"with the {scheme}: it lacks {', '.join(missing)}")
    return list(solids)


@dataclass
class StepInput:
    """What the fluid gave at t_n on this step's mesh, for every particle k."""

    t: float
    dt: float
    index: int  # step counter (0: the first step)
    loops: list[np.ndarray]  # interface loops the mesh was made of
    forces: list[np.ndarray]  # nodal forces at the current velocities
    base: list[np.ndarray | None]  # fluid Dirichlet data: rigid bodies' velocity, else None
    inertia_time: float  # min m/R of the deformable particles [s] (inf: none)
    ratio: float = 1.0  # dt / the previous step's (the last step may be shorter)
    # the contact loads on the deformable particles at a configuration within the step
    # (fsi.particles.contact.StepContact), or None (no contact model)
    contact: StepContact | None = None

    def held_contact(self) -> list[np.ndarray] | None:
        """The contact loads (2n, 2) on each deformable particle (loop order of ``idx``)
        at t_n, or None (none in range): the explicit scheme's, held over the step."""
        return None if self.contact is None else self.contact.loads()


@dataclass
class CouplingResult:
    """What a step's coupling did, per deformable particle (loop order)."""

    iterations: int  # coupling iterations (0: explicit)
    residual: float  # final relative interface velocity residual (NaN: explicit)
    work: list[float]  # work of the fluid on each solid over the step [J/m] (NaN: explicit)
    velocity: list[np.ndarray] = field(default_factory=list)  # solid's loop velocity, t+dt
    fluid_velocity: list[np.ndarray] = field(default_factory=list)  # fluid's, at t + dt
    applied: list[np.ndarray] = field(default_factory=list)  # forces the solid took, t+dt
    geometric: list[np.ndarray] = field(default_factory=list)  # their configuration part
    background: list[np.ndarray] = field(default_factory=list)  # fluid force, solid still


class CouplingScheme:
    """Advances the deformable particles ``solids`` (indices ``idx`` among all) a step."""

    name = ""

    def __init__(self, fluid: FluidSolves, solids: Sequence[Deformable], idx: list[int]
                 ) -> None:
        self.fluid = fluid
        self.solids = list(solids)
        self.idx = idx

    def advance(self, step: StepInput) -> CouplingResult:
        raise NotImplementedError

    def forget_history(self) -> None:
        """Drop what the scheme extrapolates from past meshes (the flow itself changed)."""

    def checkpoint(self) -> dict[str, Any]:
        """The history the scheme keeps across steps."""
        return {}

    def restore_checkpoint(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`checkpoint`'s state."""
