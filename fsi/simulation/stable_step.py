"""The deformable particles' time scales on a mesh (:mod:`fsi.coupling.stability`): for
the explicit scheme its estimated stable step, the fluid's resistance on the deformable
particles' loop dofs (one Stokes solve per loop dof) against each solid's response to
loads held over a step; for every scheme the rigid-mode inertia time m/R (the strong
schemes need only this: three Stokes solves per particle)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fsi.coupling import stability
from fsi.coupling.contracts import require
from fsi.coupling.rigid_modes import mode_problems
from fsi.fluid.stokes import StokesSolver
from fsi.geometry.kinematics import rigid_modes, wrench
from fsi.particles.protocols import Deformable


def rigid_inertia_time(fluid: StokesSolver, flexible_idx: list[int],
                       flexible: Sequence[Deformable], loops: list[np.ndarray]) -> float:
    """The deformable particles' min rigid-mode inertia time m/R from the fluid's forces
    of their unit rigid modes (one multi-right-hand-side solve, three problems per
    particle): the 3 x 3 resistance is minus those forces' wrenches."""
    res = fluid.solve_many(mode_problems(zip(flexible_idx, flexible, strict=True), loops))
    inertia = np.inf
    for j, (k, p) in enumerate(zip(flexible_idx, flexible, strict=True)):
        W = np.column_stack([wrench(res[3 * j + c][k], loops[k], p.center) for c in range(3)])
        inertia = min(inertia, stability.rigid_inertia_time(-W, p.mass, p.inertia))
    return inertia


def stable_dt(fluid: StokesSolver, flexible_idx: list[int], flexible: Sequence[Deformable],
              loops: list[np.ndarray], run_dt: float,
              explicit: bool) -> tuple[float | None, float, bool | None]:
    """The explicit scheme's estimated stable step (None unless ``explicit``: the strong
    schemes do not need it), the deformable particles' min rigid-mode inertia time m/R,
    and (``explicit``, run_dt above that step) whether run_dt itself is stable, on the
    fluid's current mesh; ``loops`` every particle's."""
    if not flexible:
        return np.inf, np.inf, None
    if not explicit:
        return None, rigid_inertia_time(fluid, flexible_idx, flexible, loops), None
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
