"""The explicit scheme's stable time step (paper §3.3, :class:`fsi.coupling.explicit.Explicit`).

The explicit scheme gives each solid the fluid's nodal forces at t_n, f = f0 - R_f v_n
(v_n the loop velocities, R_f the fluid's resistance on the loop dofs: the Stokes
Schur complement there, :func:`resistance`), held over the Bathe step (Eq. 3.15).

One mode, m a + k u = -r v_n held over the step, x = r dt / m, y = k dt^2 / m. Bathe's
first (trapezoidal) substep also uses the previous step's acceleration; the step's
amplification matrix (:func:`held_force_amplification`) has the characteristic
polynomial (y + 9)(y + 16) z^3 + (96x - xy + 94y - 288) z^2 + (xy - 48x + 25y + 144) z
- 48x, stable by the Jury conditions of :func:`held_force_stable`. Without stiffness
(y = 0, a rigid mode) it is z - 1 times 3 z^2 - (3 - 2x) z + x, i.e.
v_{n+1} = (1 - 2x/3) v_n - (x/3) v_{n-1}: stable iff x < 3, 1.5 times forward Euler's
2. Stiffness lowers the limit, to x = 1.373 at y = 5.44, and raises it again for
y >~ 30 (where x < ~y: the fluid's compliance over a step, r / (k dt), below ~1).

The modes (:func:`interface_modes`): a load held over a step moves the solid by
Z = (M + tau^2 K)^-1 B, tau = dt/4 (Bathe's first substep operator 16/dt^2 M + K
over 16/dt^2), B the loop dofs. The generalized eigenvectors of R_f against the
condensed (B^T Z)^-1 are the loop's modes; each one's m and k are those of its field
Z (B^T Z)^-1 phi, its r the eigenvalue. A soft solid (K tau^2 << M) moves the mass next
to its loop only, so its mesh-scale interface modes, on which the fluid's resistance
is largest (~ mu per node), set the limit, far below 3 m/R; a stiff one moves rigidly
and the rigid modes (whole mass, k = 0) give dt < 3 m/R. Exact for K = 0 (the modes
then decouple) and for a rigidly moving solid; in between, where the solid's
mesh-scale modes have omega dt ~ 1, they are one-mode approximations of modes the
stiffness couples: measured right to 6 % or too low, by up to 2000 times, and the
scheme's stable steps need not be one interval (docs/verification.md). So
:func:`stable_step` is the first unstable dt its search finds, and :func:`stable_at`
judges a given dt by its own modes. The solids' damping is left out.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from fsi.fluid.stokes import StokesSolver
from fsi.particles.protocols import Deformable

SAFE_X = 1.37  # every mode is stable for x below this, at any y (the minimum is 1.3727)
CHUNK = 64  # unit-velocity right-hand sides per multi-right-hand-side Stokes solve

# a particle's response to unit loads on its loop dofs over a time tau: the mass and
# stiffness (Z^T M Z, Z^T K Z) of the fields Z = (M + tau^2 K)^-1 B
Response = Callable[[float], list[tuple[np.ndarray, np.ndarray]]]


@runtime_checkable
class RespondsToHeldLoads(Deformable, Protocol):
    """What the stable-step estimate needs of a deformable particle."""

    def interface_response(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """The solid's answer to unit loads on its loop dofs (order of
        ``loop_velocity().ravel()``) held over a time ~tau: with Z = (M + tau^2 K)^-1 E
        (M its mass, K its tangent stiffness, E the loop dofs' unit columns), the mass
        and stiffness of those fields, Z^T M Z and Z^T K Z (4n x 4n)."""
        ...


def resistance(fluid: StokesSolver, idx: list[int], loops: list[np.ndarray]) -> np.ndarray:
    """R_f on the loop dofs of particles ``idx`` (in order, x and y per node): minus the
    nodal forces of a unit velocity of one loop dof, every other boundary still, from
    one Stokes solve per loop dof on this mesh's factorisation (symmetrised)."""
    unit = [(k, i, c) for k in idx for i in range(len(loops[k])) for c in range(2)]
    cols = []
    for start in range(0, len(unit), CHUNK):
        problems = []
        for k, i, c in unit[start:start + CHUNK]:
            vel: list[np.ndarray | None] = [None] * len(loops)
            v = np.zeros_like(loops[k])
            v[i, c] = 1.0
            vel[k] = v
            problems.append((vel, False))
        for res in fluid.solve_many(problems):
            cols.append(-np.concatenate([res[k].ravel() for k in idx]))
    R = np.column_stack(cols)
    return 0.5 * (R + R.T)


def inertia_time(R: np.ndarray, phi: np.ndarray, mass: float, inertia: float) -> float:
    """m/R: 1 / the largest eigenvalue of M^-1 (phi^T R phi) over the three rigid modes,
    M = diag(m, m, I) (the time the particle's rigid motion takes to follow the flow)."""
    return rigid_inertia_time(phi.T @ R @ phi, mass, inertia)


def rigid_inertia_time(A: np.ndarray, mass: float, inertia: float) -> float:
    """m/R from the 3 x 3 rigid-mode resistance A = phi^T R phi (minus the wrenches of
    the unit rigid modes' forces): 1 / the largest eigenvalue of M^-1 A, M = diag(m, m, I)."""
    s = 1.0 / np.sqrt(np.array([mass, mass, inertia]))
    return 1.0 / float(np.linalg.eigvalsh(0.5 * (A + A.T) * np.outer(s, s)).max())


def held_force_amplification(x: float, y: float) -> np.ndarray:
    """One Bathe step (Eq. 3.15) of m a + k u = f, f = -r v_n held over it, on
    (u, v dt, a dt^2), x = r dt / m, y = k dt^2 / m; a_n is the previous step's."""
    G = np.zeros((3, 3))
    for j in range(3):
        u, v, a = np.eye(3)[j]
        f = -x * v
        uh = (f + 16.0 * u + 8.0 * v + a) / (16.0 + y)  # trapezoidal over dt/2
        vh = 4.0 * (uh - u) - v
        u1 = (f - v + 4.0 * vh - 3.0 * u + 12.0 * uh) / (9.0 + y)  # three-point backward
        v1 = u - 4.0 * uh + 3.0 * u1
        G[:, j] = (u1, v1, v - 4.0 * vh + 3.0 * v1)
    return G


def held_force_stable(r_dt: np.ndarray | float, k_dt2: np.ndarray | float,
                      m: np.ndarray | float = 1.0) -> np.ndarray:
    """Whether :func:`held_force_amplification` at x = r dt / m, y = k dt^2 / m has no
    eigenvalue outside the unit circle (m = 1: the arguments are x and y): the Jury
    conditions P(-1) < 0, |a0| < a3, |a0^2 - a3^2| > |a0 a2 - a3 a1| of its
    characteristic polynomial a3 z^3 + a2 z^2 + a1 z + a0 (P(1) = y^2 + 144 y >= 0
    always; its root z = 1 at y = 0 is the position's), multiplied by m^2 and scaled by
    max(m, k dt^2, r dt)^2 so that a massless or very stiff mode stays finite."""
    r, k, m = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (r_dt, k_dt2, m)))
    scale = np.maximum(np.maximum(m, k), np.maximum(r, 1e-300))
    r, k, m = r / scale, k / scale, m / scale
    a3 = (k + 9.0 * m) * (k + 16.0 * m)
    a2 = 96.0 * r * m - r * k + 94.0 * k * m - 288.0 * m * m
    a1 = r * k - 48.0 * r * m + 25.0 * k * m + 144.0 * m * m
    a0 = -48.0 * r * m
    return ((-a3 + a2 - a1 + a0 < 0.0) & (np.abs(a0) < a3)
            & (np.abs(a0 * a0 - a3 * a3) > np.abs(a0 * a2 - a3 * a1)))


@dataclass(frozen=True)
class Modes:
    """Loop modes at one tau: fluid resistance r, mass m and stiffness k of each."""

    r: np.ndarray
    m: np.ndarray
    k: np.ndarray

    def stable(self, dt: float) -> bool:
        """Every mode stable at dt (:func:`held_force_stable`)."""
        return bool(np.all(held_force_stable(self.r * dt, self.k * dt**2, self.m)))

    def first_unstable(self, start: float, growth: float = 1.01) -> float:
        """The smallest dt >= ``start`` at which one of these modes, kept as they are, is
        unstable: scanned in steps of ``growth``, then bisected (inf: none up to 1e6
        times ``start``)."""
        lo = hi = start
        while self.stable(hi):
            lo, hi = hi, hi * growth
            if hi > 1e6 * start:
                return float("inf")
        if hi == start:
            return start
        while hi - lo > 1e-6 * hi:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.stable(mid) else (lo, mid)
        return hi


def interface_modes(R: np.ndarray, response: list[tuple[np.ndarray, np.ndarray]],
                    tau: float) -> Modes:
    """The loop modes (module docstring) from R_f and each particle's (Z^T M Z,
    Z^T K Z): C = Z^T M Z + tau^2 Z^T K Z = L L^T (block-diagonal; L = V c^1/2 of C's
    eigenvectors, those of compliance c below 1e-13 of the largest left out: too stiff
    to move), L^T R L = Q diag(r) Q^T; mode i's field is Z L^+T q_i, so
    m_i = q_i^T L^+ Z^T M Z L^+T q_i, k_i alike."""
    blocks = []
    at = 0
    for zmz, zkz in response:
        c, V = np.linalg.eigh(zmz + tau**2 * zkz)
        keep = c > 1e-13 * c.max()
        L = V[:, keep] * np.sqrt(c[keep])
        P = V[:, keep] / np.sqrt(c[keep])  # L^+T
        blocks.append((at, L, P.T @ zmz @ P, P.T @ zkz @ P))
        at += len(zmz)
    n = sum(b[1].shape[1] for b in blocks)
    L, Lm, Lk = np.zeros((len(R), n)), np.zeros((n, n)), np.zeros((n, n))
    j = 0
    for at, low, m, k in blocks:
        rows, cols = slice(at, at + len(low)), slice(j, j + low.shape[1])
        L[rows, cols], Lm[cols, cols], Lk[cols, cols] = low, m, k
        j += low.shape[1]
    r, Q = np.linalg.eigh(L.T @ R @ L)
    m = np.einsum("ij,ij->j", Q, Lm @ Q)
    k = np.maximum(np.einsum("ij,ij->j", Q, Lk @ Q), 0.0)
    return Modes(np.maximum(r, 0.0), m, k)


def stable_at(R: np.ndarray, response: Response, dt: float) -> bool:
    """Whether every loop mode at tau = dt/4 is stable at dt (:class:`Modes`)."""
    return interface_modes(R, response(0.25 * dt), 0.25 * dt).stable(dt)


def stable_step(R: np.ndarray, response: Response, rtol: float = 1e-4,
                max_evaluations: int = 60) -> float:
    """The explicit scheme's stable step: the first dt the search finds at which a loop
    mode at tau = dt/4 is unstable (:class:`Modes`), to ``rtol``; inf if none is up to
    1e12 times the start. Each dt tried is judged by its own modes (a bracket [stable,
    unstable] shrinks); the next one is where the last modes, kept as they are, turn
    unstable (from half the last dt: they hold near it only), else four times the
    last stable dt or the bracket's geometric mean. The start: SAFE_X / max(r/m) of the
    modes at tau = 0 (none of which is unstable below it)."""
    start = interface_modes(R, response(0.0), 0.0)
    first = SAFE_X / float(np.max(start.r / start.m))
    lo, hi = 0.0, float("inf")  # stable at lo, unstable at hi
    dt = first
    for _ in range(max_evaluations):
        modes = interface_modes(R, response(0.25 * dt), 0.25 * dt)
        if modes.stable(dt):
            lo = dt
        else:
            hi = dt
        if hi < float("inf") and hi - lo <= rtol * hi:
            return lo
        if lo > 1e12 * first:
            return float("inf")
        guess = modes.first_unstable(0.5 * dt)
        if abs(guess - dt) <= 0.5 * rtol * dt:  # the last modes agree: close the bracket
            guess = dt * (1.0 + rtol) if dt == lo else dt * (1.0 - rtol)
        if not lo < guess < hi:
            guess = (4.0 * lo if hi == float("inf") else 0.25 * hi if lo == 0.0
                     else float(np.sqrt(lo * hi)))
        dt = guess
    return lo
