"""What one step measured (:class:`StepRecord`): the rows the results are written from.

Each particle's own output is its model's :class:`fsi.particles.protocols.ParticleRow`
(``row()``); the simulation adds what it measures of the particle in the fluid (the
hydrodynamic wrench, the fluid's work, the interface flux) and of the whole fluid (the
dissipation). The columns of timeseries.csv are declared on this record in
:mod:`fsi.io.columns`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsi.particles.protocols import ParticleRow
from fsi.simulation.rheology import RheologyRecord


@dataclass
class StepRecord:
    """What one step measured, per particle k = 0, 1, ... (SI)."""

    time: float
    rows: list[ParticleRow]  # each particle's model output (ParticleRow)
    force: list[np.ndarray]  # (fx, fy, torque), hydrodynamic, per unit depth
    fluid_work: list[float]  # work of the fluid on the particle over the last step [J/m]
    dissipation: float  # viscous dissipation rate of the whole fluid at this time [W/m]
    # net outward flux int v . n ds of the particle's fluid Dirichlet data [m^2/s]: the
    # rate its area changes (loop_flux)
    interface_flux: list[float]
    length: list[float]  # each particle's undeformed long axis (the case's length) [m]
    dt: float = 0.0  # the step that ended at this time [s] (0: the first row)
    rheology: RheologyRecord | None = None  # the periodic Couette channel's (rheology.csv)

    @property
    def center(self) -> list[np.ndarray]:
        return [r.center for r in self.rows]

    @property
    def angle(self) -> list[float]:
        return [r.angle for r in self.rows]

    @property
    def velocity(self) -> list[np.ndarray]:
        """(vx, vy, omega) per particle."""
        return [r.velocity for r in self.rows]
