"""The inputs and the output of one Bathe step of the solid (:meth:`Solid.step`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LowRankLoad:
    """An implicit load F Q (v(u) - v_ref) on the solid dofs: the fluid's resistance to
    the particle's rigid modes (F (n, r) their nodal forces, Q (r, n) the rigid fit of
    the interface velocity), v_ref per substep (the velocity the explicit part is at)."""

    F: np.ndarray
    Q: np.ndarray
    v_ref: tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class SubstepLoads:
    """Nodal loads (solid dof vectors) at t + dt/2 and t + dt, optional implicit part."""

    half: np.ndarray
    full: np.ndarray
    lowrank: LowRankLoad | None = None

    @classmethod
    def held(cls, f: np.ndarray) -> SubstepLoads:
        """One load held over the whole step (the explicit scheme)."""
        return cls(f, f)


@dataclass(frozen=True)
class PrescribedMotion:
    """Displacements (n_nodes, 2) of some nodes at t + dt/2 and t + dt (the solid taking
    the fluid's interface motion); the step returns the reactions there."""

    nodes: np.ndarray
    u_half: np.ndarray
    u_full: np.ndarray


@dataclass(frozen=True)
class SolidStep:
    """What one Bathe step produced."""

    v_half: np.ndarray  # velocity dofs at t + dt/2
    reactions: tuple[np.ndarray, np.ndarray] | None  # prescribed: nodal forces (n, 2)
    newton_iterations: int
    newton_retries: int
