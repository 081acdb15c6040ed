"""Background flows: boundary data for the channel and the undisturbed analytic field.

The channel window is x in [xc - L/2, xc + L/2], y in [-h, h] (h = height/2). A
``periodic`` flow repeats with period L in x: no inlet or outlet, the window's ends
are one periodic boundary (:mod:`fsi.fluid.periodic`), the pressure periodic up to the
drop G L of the mean gradient over one period.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def couette_shear_rate(wall_speed: float, height: float) -> float:
    """Shear rate V / h [1/s] of double Couette flow between walls ``height`` = 2h apart."""
    return wall_speed / (0.5 * height)


@dataclass(frozen=True)
class DoubleCouette:
    """u = (V y / h, 0), p = 0: top wall at +V, bottom wall at -V (paper Fig. 2.1)."""

    wall_speed: float
    h: float
    viscosity: float
    periodic: bool = False

    closed = True  # no outlet: the pressure level is fixed at one point
    pressure_gradient = 0.0  # -dp/dx of the undisturbed flow [Pa/m]

    @property
    def shear_rate(self) -> float:
        return couette_shear_rate(self.wall_speed, 2.0 * self.h)  # 2 h exact: h = height / 2

    def velocity(self, x: np.ndarray) -> np.ndarray:
        """Undisturbed velocity at points x (2, n) -> (2, n)."""
        return np.vstack([self.shear_rate * x[1], np.zeros_like(x[1])])

    def pressure(self, x: np.ndarray, x_outlet: float) -> np.ndarray:
        return np.zeros_like(x[0])


@dataclass(frozen=True)
class Poiseuille:
    """u = (Vmax (1 - y^2/h^2), 0), p = G (x_out - x), G = 2 mu Vmax / h^2.

    Parabolic inlet, no-slip walls, do-nothing outlet with p = 0 (paper Fig. 3.1);
    ``periodic``: driven by the mean pressure gradient G alone (the pressure drops by
    G L over one period), closed like the Couette channel.
    """

    max_speed: float
    h: float
    viscosity: float
    periodic: bool = False

    @property
    def closed(self) -> bool:
        """No outlet (the pressure level fixed at one point): the periodic channel."""
        return self.periodic

    @property
    def pressure_gradient(self) -> float:
        return 2.0 * self.viscosity * self.max_speed / self.h**2

    def velocity(self, x: np.ndarray) -> np.ndarray:
        return np.vstack([self.max_speed * (1.0 - (x[1] / self.h) ** 2), np.zeros_like(x[1])])

    def pressure(self, x: np.ndarray, x_outlet: float) -> np.ndarray:
        return self.pressure_gradient * (x_outlet - x[0])


BackgroundFlow = DoubleCouette | Poiseuille


@dataclass(frozen=True)
class Extruded:
    """A planar background flow in a box (3D): the same velocity with w = 0, uniform in
    z, and its pressure with the datum (zero) at x = 0."""

    planar: BackgroundFlow

    @property
    def viscosity(self) -> float:
        return self.planar.viscosity

    @property
    def shear_rate(self) -> float:
        return self.planar.shear_rate if isinstance(self.planar, DoubleCouette) else 0.0

    def velocity(self, x: np.ndarray) -> np.ndarray:
        """Undisturbed velocity at points x (3, n) -> (3, n)."""
        return np.vstack([self.planar.velocity(x[:2]), np.zeros_like(x[0])])

    def pressure(self, x: np.ndarray) -> np.ndarray:
        return self.planar.pressure(x[:2], 0.0)


def make(kind: str, viscosity: float, height: float, wall_speed: float, max_speed: float,
         periodic: bool = False) -> BackgroundFlow:
    """The background flow named in the case file."""
    h = 0.5 * height
    if kind == "double_couette":
        return DoubleCouette(wall_speed, h, viscosity, periodic)
    if kind == "poiseuille":
        return Poiseuille(max_speed, h, viscosity, periodic)
    raise ValueError(f"unknown flow kind {kind!r}")
