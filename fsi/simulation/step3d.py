"""One step of the 3D rigid bodies as :class:`fsi.simulation.stepper.TimeStepper`
drives it (:class:`fsi.simulation.stepper.Step`), and its local error estimate.

The step needs one mesh, at t_n (F0 and A there; the rest of the step extrapolates them
from the history), so a step retaken shorter costs only the integrator's two small
solves: the mesh and the factorisation at t_n are kept. Only the first step, which
meshes where its prediction lands (:meth:`RigidIntegrator3D.first_step`), meshes again.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from fsi.particles.rigid3d import RigidIntegrator3D
from fsi.simulation.stepper import StepFailed

# the most a 3D step may grow over the last (:attr:`TimeStepper.growth`): the quadratic
# through the last three meshes carries each mesh's noise to t + dt with weights of
# norm 4.4 after equal steps, 5.6 after a step 1.25 x longer and 10.4 after one 2 x
# longer, and the estimate's cubic-against-quadratic term 4.5, 6.8 and 17.9
GROWTH = 1.25


def step_error(e: np.ndarray, off: np.ndarray, mid: np.ndarray, gamma: float,
               lengths: np.ndarray) -> float:
    """The 3D step's local error estimate, as a time shift over the flow's time scale
    1/gamma (the 2D :func:`fsi.simulation.stepper.local_error`'s measure): the largest,
    over the bodies, of gamma |e| / |v_mid| for the centre and for the orientation.

    ``e`` (6N,): the step's change against the trapezoidal rule's on the free
    velocities at both ends (:attr:`RigidIntegrator3D.last_change`), dt^3/24 times the
    velocity's second derivative for the Bathe step (Eq. 3.15; on the rotation group,
    its exponentials' arguments): the size of its own second-order error. ``off``
    (6N,): the change the F0 and A extrapolation's leading error makes (zeros where
    not known), added in norm. ``mid``
    (6N,): the mean of the end velocities (V, omega). The orientation's error is over
    |omega_mid| (at least 0.01 gamma); the centre's over the body's speed, the larger
    of |V_mid| and its surface's |omega_mid| L / 2: a body turning in place (a
    spheroid at the box's centre) has V near zero but for the meshes' noise, which
    over V alone would shrink the steps without end."""
    err = 0.0
    for i, length in enumerate(lengths):
        s = slice(6 * i, 6 * i + 6)
        ei, oi, mi = e[s], off[s], mid[s]
        rate = max(float(np.linalg.norm(mi[3:])), 0.01 * gamma)
        speed = max(float(np.linalg.norm(mi[:3])), 0.5 * rate * float(length))
        centre = float(np.linalg.norm(ei[:3]) + np.linalg.norm(oi[:3]))
        turn = float(np.linalg.norm(ei[3:]) + np.linalg.norm(oi[3:]))
        err = max(err, gamma * centre / speed, gamma * turn / rate)
    return err


class RigidStep3D:
    """The step of every body from t_n by the Bathe scheme on F0 and A at t_n (the
    first step: :meth:`RigidIntegrator3D.first_step`, meshing where it lands through
    ``resistance``). A failure to mesh or solve there raises :class:`StepFailed`
    (retake shorter); ``failures`` are the exceptions that mean so."""

    def __init__(self, integrator: RigidIntegrator3D, F0: np.ndarray, A: np.ndarray,
                 t: float, resistance: Callable[[], tuple[np.ndarray, np.ndarray]],
                 gamma: float, failures: tuple[type[Exception], ...] = ()) -> None:
        self.integrator = integrator
        integrator.estimating = True
        self.F0, self.A, self.t = F0, A, t
        self.resistance = resistance
        self.gamma = gamma
        self.failures = failures
        self.lengths = np.array([b.body.length for b in integrator.bodies])
        self.kept: tuple[list[dict[str, Any]], dict[str, Any]] | None = None

    def keep(self) -> None:
        it = self.integrator
        self.kept = ([b.checkpoint() for b in it.bodies], it.checkpoint())

    def take(self, dt: float) -> None:
        it = self.integrator
        kept = ([b.checkpoint() for b in it.bodies], it.checkpoint())
        try:
            if not it.history:
                it.first_step(self.F0, self.A, dt, self.t, self.resistance)
            else:
                it.step(self.F0, self.A, dt, self.t)
        except self.failures as err:
            self._restore(kept)
            raise StepFailed(err) from err

    def error(self, dt: float) -> float:
        assert self.integrator.last_change is not None
        return step_error(*self.integrator.last_change, self.gamma, self.lengths)

    def undo(self) -> None:
        assert self.kept is not None
        self._restore(self.kept)

    def forget(self) -> None:
        """Nothing: the integrator's state is its bodies and history (:meth:`undo`)."""

    def _restore(self, kept: tuple[list[dict[str, Any]], dict[str, Any]]) -> None:
        bodies, history = kept
        for b, state in zip(self.integrator.bodies, bodies, strict=True):
            b.restore_checkpoint(state)
        self.integrator.restore_checkpoint(history)
