"""The explicit coupling (paper §3.3): each solid takes the fluid's nodal forces at t_n,
held over the step; stable only below the step :mod:`fsi.coupling.stability` estimates
(3 m/R for a stiff particle, far less for a soft one)."""

from __future__ import annotations

from fsi.coupling.contracts import CouplingResult, CouplingScheme, StepInput
from fsi.particles.protocols import InterfaceLoads


class Explicit(CouplingScheme):
    """Each solid takes the fluid's nodal forces at t_n, held over the step (§3.3)."""

    name = "explicit"

    def advance(self, step: StepInput) -> CouplingResult:
        held = step.held_contact()
        for j, (k, p) in enumerate(zip(self.idx, self.solids, strict=True)):
            f = step.forces[k] if held is None else step.forces[k] + held[j]
            p.step(step.dt, InterfaceLoads.held(f))
        return CouplingResult(0, float("nan"), [float("nan")] * len(self.solids))
