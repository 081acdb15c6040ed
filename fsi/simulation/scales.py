"""The case's scales the time loop's parts share: the flow's velocity scale and the
load split's gain on an interface mode."""

from __future__ import annotations

from collections.abc import Iterable

from fsi.config.case import Flow


def velocity_scale(flow: Flow) -> float:
    """A flow velocity scale for relative residuals [m/s]: the wall speed (double
    Couette) or the maximum speed."""
    return max(flow.wall_speed if flow.kind == "double_couette" else flow.max_speed, 1e-30)


def softness(viscosity: float, dt: float, youngs_moduli: Iterable[float]) -> float:
    """max over the deformable particles of 4 mu / (E dt): the load split's gain on an
    interface mode (the fluid's resistance 4 mu / dt against the solid's E)."""
    return max(4.0 * viscosity / (E * dt) for E in youngs_moduli)
