"""The particle models a case file can name (``particles.model``), and their factory.

A model is a class implementing :class:`fsi.particles.protocols.RigidBody` or
:class:`fsi.particles.protocols.Deformable`; this module maps the case's names to constructors.
Models used from Python need no entry here: pass them to
:class:`fsi.simulation.simulation.Simulation` as ``particles=`` (docs/architecture.md).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fsi.config import case as case_mod
from fsi.particles.deformable import DeformableParticle, n_boundary
from fsi.particles.protocols import Particle
from fsi.particles.rigid import RigidParticle

Factory = Callable[[case_mod.Case, int, "Callable[[], bool] | None"], Particle]


def _rigid(case: case_mod.Case, k: int, should_stop: Callable[[], bool] | None) -> Particle:
    p = case.particles[k]
    shape = p.shape_object()
    q = np.array([p.center[0], p.center[1], np.radians(p.angle)])
    v = np.array([p.velocity[0], p.velocity[1], 0.0])
    return RigidParticle(shape, p.density, n_boundary(shape.perimeter(), case.mesh.size_near), q,
                         v)


def _svk(case: case_mod.Case, k: int, should_stop: Callable[[], bool] | None) -> Particle:
    return DeformableParticle.from_case(case.particles[k], case.mesh, f"fsi_svk_{k}_",
                                 case.solver.svk, should_stop)


def catalogue() -> dict[str, Factory]:
    """Case-file model name -> factory(case, particle index, should_stop): a particle
    with a solver of its own aborts it when ``should_stop()`` says so."""
    return {"rigid": _rigid, "svk": _svk}


def make(case: case_mod.Case, should_stop: Callable[[], bool] | None = None) -> list[Particle]:
    """The case's particles."""
    models = catalogue()
    return [models[p.model](case, k, should_stop) for k, p in enumerate(case.particles)]
