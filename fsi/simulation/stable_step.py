"""The explicit scheme's estimated stable step on a mesh (:mod:`fsi.coupling.stability`):
the fluid's resistance on the deformable particles' loop dofs (one Stokes solve per
loop dof) against each solid's response to loads held over a step."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fsi.coupling import stability
from fsi.coupling.contracts import require
from fsi.fluid.stokes import StokesSolver
from fsi.geometry.kinematics import rigid_modes
from fsi.particles.protocols import Deformable


def stable_dt(fluid: StokesSolver, flexible_idx: list[int], flexible: Sequence[Deformable],
              loops: list[np.ndarray], run_dt: float,
              explicit: bool) -> tuple[float, float, bool | None]:
    """The explicit scheme's estimated stable step, the deformable particles' min
    rigid-mode inertia time m/R, and (``explicit``, run_dt above that step) whether
    run_dt itself is stable, on the fluid's current mesh; ``loops`` every particle's."""
    if not flexible:
        return np.inf, np.inf, None
    R = stability.resistance(fluid, flexible_idx, loops)
    at, inertia = 0, np.inf
    for k, p in zip(flexible_idx, flexible, strict=True):
        n = 2 * len(loops[k])
        phi = rigid_modes(loops[k], p.center)
        inertia = min(inertia, stability.inertia_time(R[at:at + n, at:at + n], phi,
                                                      p.mass, p.inertia))
        at += n

    responding = require(flexible, stability.RespondsToHeldLoads,
                         "explicit stable-step estimate")

    def response(tau: float) -> list[tuple[np.ndarray, np.ndarray]]:
        return [p.interface_response(tau) for p in responding]

    dt = stability.stable_step(R, response)
    ok = stability.stable_at(R, response, run_dt) if explicit and run_dt > dt else None
    return dt, inertia, ok
