"""The 3D time step alone, on a model resistance whose free motion is Jeffery's: F0 =
c (0, omega_J(p)), A = -c I (:func:`fsi.physics.theory.jeffery_spin`), no mesh. What a
3D run's step adds to the orbit's error, free of the meshes' (``benchmarks/
jeffery_3d_orbit.py --model``, ``benchmarks/adaptive_3d.py``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

import geometries
from fsi.config.case import Output, Time
from fsi.geometry import rotation3d
from fsi.particles.rigid3d import RigidBody3D, RigidIntegrator3D
from fsi.physics import theory
from fsi.simulation.step3d import GROWTH, RigidStep3D, step_error
from fsi.simulation.stepper import TimeStepper

# the model's resistance coefficient c [N s/m]: any positive value gives the same
# (inertia-free) motion
RESISTANCE = 10.0
LENGTH = 2.0  # the model body's length (the estimate's centre scale) [m]


def spheroid(p: np.ndarray, r: float) -> RigidBody3D:
    """A model body (a spheroid of aspect ratio r, nearly massless) with axis p."""
    p = np.asarray(p, dtype=float)
    return RigidBody3D(geometries.make_body("spheroid", LENGTH, r), 1e-6, np.zeros(3),
                       R=rotation3d.aligning(p / np.linalg.norm(p)))


def resistance_at(p: np.ndarray, r: float, G: float) -> tuple[np.ndarray, np.ndarray]:
    """F0 and A of the model with the axis at p."""
    F0 = RESISTANCE * np.concatenate([np.zeros(3), theory.jeffery_spin(p, r, G)])
    return F0, -RESISTANCE * np.eye(6)


def resistance(body: RigidBody3D, r: float, G: float
               ) -> Callable[[], tuple[np.ndarray, np.ndarray]]:
    """F0 and A of the model where ``body`` is when called (a mesh there, in a run)."""
    return lambda: resistance_at(body.axis, r, G)


def orbit(n: int, r: float = 2.0, p0: np.ndarray | list[float] | None = None,
          G: float = 1.0, periods: float = 1.05, tolerance: float = 0.0
          ) -> tuple[np.ndarray, np.ndarray]:
    """The model run from p0 (default [1, 1, 1]) over ``periods`` of Jeffery's period
    T: n steps a period, or (``tolerance`` > 0) adaptive steps from T / n
    (:class:`fsi.simulation.stepper.TimeStepper` driving
    :class:`fsi.simulation.step3d.RigidStep3D`, as a 3D run does). The times and the
    axes (one row per step)."""
    T = theory.jeffery_period(r, G)
    dt = T / n
    body = spheroid(np.ones(3) if p0 is None else np.asarray(p0, dtype=float), r)
    it = RigidIntegrator3D([body])
    here = resistance(body, r, G)
    ps, ts = [body.axis], [0.0]
    if tolerance > 0.0:
        clock = TimeStepper(Time(dt=dt, end=periods * T, adaptive=True,
                                 tolerance=tolerance), Output(fields=False),
                            growth=GROWTH, even_landing=True)
        while clock.t < clock.end * (1.0 - 1e-12):
            clock.advance(RigidStep3D(it, *here(), clock.t, here, G))
            ps.append(body.axis)
            ts.append(clock.t)
    else:
        for k in range(int(np.ceil(periods * n - 1e-9))):
            if k == 0:
                it.first_step(*here(), dt, 0.0, here)
            else:
                it.step(*here(), dt, k * dt)
            ps.append(body.axis)
            ts.append((k + 1) * dt)
    return np.array(ts), np.array(ps)


def local_error(n: int, r: float, p0: np.ndarray, G: float = 1.0, at: float = 0.3
                ) -> tuple[float, float, float]:
    """One step of T / n from Jeffery's exact state at ``at`` x T (p0's orbit), the
    history's meshes on the exact orbit at the three step times before. (the true
    error of the axis, |p_1 - p(t + dt)|; the estimate's size on the axis, |e_omega x
    p_1|, e from :attr:`RigidIntegrator3D.last_change`; the step's estimate,
    :func:`fsi.simulation.step3d.step_error`)."""
    T = theory.jeffery_period(r, G)
    h, t = T / n, at * T
    p0 = np.asarray(p0, dtype=float) / np.linalg.norm(p0)

    def exact(s: float) -> np.ndarray:
        return np.asarray(theory.jeffery_axis(np.array([s]), p0, r, G)[0])

    body = spheroid(exact(t), r)
    it = RigidIntegrator3D([body])
    it.estimating = True
    it.history = [(t - 2.0 * h, *resistance_at(exact(t - 2.0 * h), r, G)),
                  (t - h, *resistance_at(exact(t - h), r, G))]
    it.older = (t - 3.0 * h, *resistance_at(exact(t - 3.0 * h), r, G))
    F0, A = resistance_at(exact(t), r, G)
    body.v = np.linalg.solve(A, -F0)
    it.step(F0, A, h, t)
    assert it.last_change is not None
    e, off, mid = it.last_change
    true = float(np.linalg.norm(body.axis - exact(t + h)))
    on_axis = float(np.linalg.norm(np.cross(e[3:], body.axis))
                    + np.linalg.norm(np.cross(off[3:], body.axis)))
    return true, on_axis, step_error(e, off, mid, G, np.array([LENGTH]))
