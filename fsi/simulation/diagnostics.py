"""Why a run stops, and what it warns about: :class:`SimulationStopped`, the message of
a failed step (:func:`stopped`, with the split hint), and the closed channel's flux
check (:class:`ClosedChannelFlux`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fsi.coupling.contracts import CouplingDiverged
from fsi.fluid.interface import loop_length
from fsi.runtime.guard import StepAborted
from fsi.runtime.linalg import SolverAborted


class SimulationStopped(RuntimeError):
    """The run cannot continue (results so far are kept)."""


def stopped(err: Exception, t: float, *, guard_reason: Callable[[], str], strong: bool,
            split: str | None, softness: Callable[[], float],
            dt_stable: float | None) -> SimulationStopped:
    """The stop for a step that failed at t with ``err``: a wall-clock guard's reason,
    a diverged coupling, or what to change (a strong step: a smaller time.dt, or the
    motion split when the load split is in use on a soft particle, ``softness()`` =
    4 mu / (E dt) > 0.1; an explicit one: the strong coupling or a smaller time.dt)."""
    if isinstance(err, SimulationStopped):
        return err
    if isinstance(err, StepAborted | SolverAborted):
        return SimulationStopped(f"t = {t:g} s: {guard_reason()}")
    if isinstance(err, CouplingDiverged):
        return SimulationStopped(f"t = {t:g} s: {err}")
    if strong:
        hint = ""
        if split == "load":
            ratio = softness()
            if ratio > 0.1:  # bending.toml at dt = 0.2 s: 0.92, the load split fails
                hint = (f", or coupling.split = \"motion\" (the load split is in use; "
                        f"4 mu / (E dt) = {ratio:.2g}: a soft particle)")
        return SimulationStopped(
            f"t = {t:g} s: strongly coupled step failed: {err}; the particle "
            f"is straining too far in one step: lower time.dt{hint}")
    return SimulationStopped(
        f"t = {t:g} s: explicit step failed: {err}; the explicit scheme's "
        f"estimated stable step is {dt_stable:.3g} s: use coupling.scheme = "
        "\"strong\" or a smaller time.dt")


@dataclass
class ClosedChannelFlux:
    """The check of a closed channel (double Couette: every wall Dirichlet, so the fluid
    pins its pressure at one dof, the corner (x1, -h)). A deformable particle whose
    interface velocity, the fluid's Dirichlet data, has a net outflow Q = int v . n ds
    (its area changes) gives the incompressible fluid a problem it cannot satisfy: its
    continuity equations sum to Q (:func:`fsi.fluid.interface.loop_flux`), and the one dropped at
    the pin absorbs it, a mass source at that corner, while the particle feels the pin's
    pressure level rather than the one that would hold its area. Warns once when
    |Q| / (U P) > ``threshold`` (U the flow's velocity scale or the particle's own
    speed, P its perimeter).

    The default 1e-3 is above the flux the Bathe velocity of a turning particle has
    without any area change (measured: up to 1.5e-4 for the stiff 37 GPa ellipse of the
    bounded Couette tests at dt = 0.5 s, whose area changes by 1e-10) and below that of
    the soft compressible particle whose area oscillation the pin drives unstable in
    the explicit scheme (2.8e-3 at its second step, tests/test_closed_channel.py).

    Only for couplings where the fluid takes the particle's velocity (explicit, load
    split). The motion split solves the fluid with the interface free and the pressure
    unpinned: the velocity it returns has no net flux (round-off), so the fluid holds
    the particle's area (the soft ellipse of the test: within 2e-5 over 5 s)."""

    velocity_scale: float
    threshold: float = 1e-3
    warned: bool = False

    def __call__(self, t: float, loops: list[np.ndarray], velocities: list[np.ndarray],
                 flexible: list[int], fluxes: list[float]) -> str | None:
        """The warning, the first time a deformable particle's flux is over the threshold."""
        if self.warned:
            return None
        for k in flexible:
            scale = max(self.velocity_scale, float(np.abs(velocities[k]).max()))
            rel = abs(fluxes[k]) / (scale * loop_length(loops[k]))
            if rel > self.threshold:
                self.warned = True
                return (
                    f"t = {t:g} s: particle {k}'s interface velocity has a net outflow "
                    f"int v.n ds = {fluxes[k]:.3g} m^2/s, {rel:.2g} of velocity scale x "
                    "perimeter: its area changes, which the incompressible fluid of this "
                    "closed channel cannot take. The fluid puts the flux through its one "
                    "pinned pressure dof, a mass source at the corner (x1, -h), and the "
                    "particle feels that pin's pressure, not the one that would hold its "
                    "area (the explicit scheme can drive its area oscillation unstable this "
                    "way). Less of it: the strong coupling (coupling.scheme = 'strong'; "
                    "with split 'motion' the fluid, its interface free and the pressure "
                    "unpinned, holds the area at each step's configuration), a channel with "
                    "an outlet (flow.kind = 'poiseuille'), a less compressible particle "
                    "(law = 'neo_hookean', poisson_ratio near 0.5). timeseries.csv's "
                    "interface_flux has each step's flux. (Said once.)")
        return None
