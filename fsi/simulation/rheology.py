"""A sheared suspension's rheology, measured each step (rheology.csv) and averaged.

In the periodic double Couette channel (walls at y = +-h moving at +-V, shear rate
G = V / h, period L, area A = 2 h L) the x-average of sigma_xy is the same on every
line y = const, so the mean shear stress the walls feel is the suspension's:

    tau_wall = mu G + (1 / A) sum_k S_k,xy

with S_k the stresslet of particle k: the first moment of the traction t the fluid
exerts on it, sum_i (x_i - c) (x) F_i of its nodal forces (symmetric part), less
mu int (u (x) n + n (x) u) ds over its boundary (zero for a rigid one; for a deformable
one the part of its volume-averaged stress that is its own strain rate times mu;
Batchelor 1970, J. Fluid Mech. 41, 545-570, in 2D). A particle the repulsive contact
force holds is not force- and torque-free; the contacts' share of the stress is then
the moment of the particles' net forces and torques (:func:`net_moment`). With the
shear test function (y, 0) the discrete momentum equations sum to exactly this
balance, so walls = stresslets + contacts holds to the inertia m a of the particles:
a check of the solution. N1 is the stresslets' (S_xx - S_yy) / A over mu G; the
orientation tensor a = <p (x) p> of the particles' axes p = (cos angle, sin angle).

:func:`fsi.io.statistics.averages` gives time averages past a transient with the
standard error of batch means.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fsi.fluid.interface import loop_normals


@dataclass(frozen=True)
class RheologyRecord:
    """One step's rheology (SI; viscosities relative to the fluid's)."""

    time: float
    strain: float
    relative_viscosity: float
    relative_viscosity_top: float
    relative_viscosity_bottom: float
    relative_viscosity_stresslet: float
    relative_viscosity_contact: float
    normal_stress_difference: float
    a_xx: float
    a_xy: float
    contacts: int
    min_gap: float


def stresslet(loop: np.ndarray, forces: np.ndarray, center: np.ndarray,
              velocity: np.ndarray, viscosity: float) -> np.ndarray:
    """S (2, 2) of one particle: sym sum_i (x_i - c) (x) F_i (F_i the fluid's nodal
    forces on the loop points x_i) minus mu sum_i (u_i (x) g_i + g_i (x) u_i), g_i the
    nodal normals int phi_i n ds (so the sum is int u (x) n ds of the quadratic loop)."""
    first = (loop - center).T @ forces
    flow = velocity.T @ loop_normals(loop)  # int u (x) n ds
    return 0.5 * (first + first.T) - viscosity * (flow + flow.T)


def orientation(angles: Sequence[float]) -> np.ndarray:
    """a = <p (x) p>, p = (cos angle, sin angle)."""
    p = np.column_stack([np.cos(angles), np.sin(angles)])
    return p.T @ p / max(len(p), 1)


def net_moment(center: np.ndarray, wrench: np.ndarray) -> float:
    """The xy part a particle's net hydrodynamic force and torque (fx, fy, T) add to
    the first moment of its nodal forces about the channel's origin rather than its
    centre: c_y fx - T / 2 (what S_xy of the symmetric stresslet leaves out). Zero for
    a free particle; for one held by the contact force, minus that force's share of
    the stress."""
    return float(center[1] * wrench[0] - 0.5 * wrench[2])


def measure(time: float, shear_rate: float, viscosity: float, area: float,
            wall_shear: tuple[float, float], stresslets: Sequence[np.ndarray],
            angles: Sequence[float], contacts: int, min_gap: float,
            moments: Sequence[float] = ()) -> RheologyRecord:
    """The step's :class:`RheologyRecord` from the walls' mean shear stresses
    (top, bottom) [Pa], the particles' stresslets [N] (per unit depth: N m / m), the
    particles' angles, the pairs in contact, the smallest gap over diameter and the
    particles' :func:`net_moment` [N]."""
    scale = viscosity * shear_rate
    total = np.sum(stresslets, axis=0) if len(stresslets) else np.zeros((2, 2))
    a = orientation(angles)
    top, bottom = (w / scale for w in wall_shear)
    return RheologyRecord(
        time=time, strain=shear_rate * time, relative_viscosity=0.5 * (top + bottom),
        relative_viscosity_top=top, relative_viscosity_bottom=bottom,
        relative_viscosity_stresslet=1.0 + float(total[0, 1]) / (area * scale),
        relative_viscosity_contact=float(np.sum(moments)) / (area * scale),
        normal_stress_difference=float(total[0, 0] - total[1, 1]) / (area * scale),
        a_xx=float(a[0, 0]), a_xy=float(a[0, 1]), contacts=contacts, min_gap=min_gap)
