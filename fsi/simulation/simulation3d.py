"""One 3D case's time loop: rigid particles in a box of Stokes flow.

Each step: the fluid mesh is rebuilt around the particles where they are
(:class:`fsi.mesh.box.BoxMesher`), the Stokes matrix factorised once, the resistance
F = F0 + A V formed from 1 + 6N solves (:class:`fsi.fluid.stokes3d.Stokes3D`), and the
bodies moved by the Bathe step on the rotation group
(:class:`fsi.particles.rigid3d.RigidIntegrator3D`). Adaptive steps (time.adaptive,
:meth:`Simulation3D.advance`) retake a step shorter on the same mesh
(:class:`fsi.simulation.step3d.RigidStep3D`).
"""

from __future__ import annotations

from dataclasses import dataclass

from mpi4py import MPI

import dolfinx
import numpy as np

from fsi.config import three
from fsi.config.case import Case
from fsi.fluid.stokes3d import Stokes3D
from fsi.mesh.box import Box, BoxMesher
from fsi.mesh.remesh import MeshingError, MeshSizes
from fsi.particles.rigid3d import RigidBody3D, RigidIntegrator3D
from fsi.physics import flows, theory
from fsi.runtime.linalg import SolverError
from fsi.runtime.timings import Timings
from fsi.simulation import scales
from fsi.simulation.step3d import RigidStep3D
from fsi.simulation.stepper import TimeStepper


class LayoutError(RuntimeError):
    """The particles came too close to mesh the fluid between them."""


@dataclass(frozen=True)
class Row3D:
    """One particle at one time (timeseries.csv's 3D row)."""

    time: float
    particle: int
    x: np.ndarray
    v: np.ndarray  # (V, omega)
    axis: np.ndarray
    orbit_constant: float
    force: np.ndarray  # the fluid's force and torque on it at the step's start
    dt: float  # the step that ended at this time (0 before the first)


class Simulation3D:
    """Rigid bodies in a box of Stokes flow, stepped one mesh a step."""

    def __init__(self, case: Case, comm: MPI.Intracomm = MPI.COMM_WORLD) -> None:
        self.case, self.comm = case, comm
        self.timings = Timings()
        ch, m = case.channel, case.mesh
        self.box = Box(ch.length, ch.height, ch.depth)
        self.flow = flows.Extruded(case.background_flow())
        self.bodies = []
        for p, b in zip(case.particles, three.bodies(case), strict=True):
            c, R = three.pose(p)
            self.bodies.append(RigidBody3D(b, p.density, c, R))
        self.integrator = RigidIntegrator3D(self.bodies)
        self.mesher = BoxMesher(comm, MeshSizes(m.size_near, m.size_far, m.refine_distance))
        self.solver = Stokes3D(comm, self.flow, self.timings,
                               petsc_options=case.solver.stokes or None,
                               method=case.solver.stokes3d,
                               iterative_from=case.solver.iterative_from)
        self.t = 0.0
        self.step_index = 0
        self.dt_prev = 0.0  # the last step taken [s]
        self.dofs = 0
        self.cells = 0
        self.wrench = np.zeros(6 * len(self.bodies))
        self.field_time = 0.0
        self.fields: tuple[dolfinx.fem.Function, dolfinx.fem.Function] | None = None

    def rows(self) -> list[Row3D]:
        """The particles now."""
        out = []
        for k, b in enumerate(self.bodies):
            r = b.body.aspect_ratio
            # Jeffery's orbit constant of a spheroid; a fibre's orbits have an effective
            # aspect ratio of their own, which is not its geometric one
            C = (float(theory.orbit_constant(b.axis, r)[0])
                 if b.body.name == "spheroid" else float("nan"))
            out.append(Row3D(self.t, k, b.x.copy(), b.v.copy(), b.axis, C,
                             self.wrench[6 * k:6 * k + 6].copy(), self.dt_prev))
        return out

    def check_layout(self) -> None:
        """Every particle in the box and clear of the others by mesh.size_near / 2."""
        gap = 0.5 * self.case.mesh.size_near
        half = self.box.half
        for k, b in enumerate(self.bodies):
            if three.outside(b.body, b.x, b.R, half, gap) is not None:
                raise LayoutError(f"particle {k} reached the box's face "
                                  f"(closer than mesh.size_near / 2 = {gap:g} m)")
            for j in range(k):
                o = self.bodies[j]
                if three.overlap((b.body, b.x, b.R), (o.body, o.x, o.R), gap):
                    raise LayoutError(f"particles {j} and {k} are closer "
                                      f"than mesh.size_near / 2 = {gap:g} m (no contact "
                                      "model in 3D)")

    def _resistance(self) -> tuple[np.ndarray, np.ndarray]:
        """(F0, A) on a mesh built around the particles where they are now."""
        self.check_layout()
        mesh, tags = self.mesher.build(self.box, [b.placed() for b in self.bodies],
                                       self.timings)
        self.solver.set_mesh(mesh, tags, np.array([b.x for b in self.bodies]))
        self.dofs = self.solver.dofs
        self.cells = mesh.topology.index_map(3).size_global
        return self.solver.resistance()

    def free_velocities(self) -> np.ndarray:
        """The particles' force- and torque-free velocities (N, 6) where they are now,
        -A^-1 F0 on a mesh built around them (the motion of inertia-free particles)."""
        F0, A = self._resistance()
        return np.linalg.solve(A, -F0).reshape(-1, 6)

    def step(self, dt: float, fields: bool = False) -> None:
        """Mesh, factorise, form the resistance, and advance the bodies by dt (the first
        step meshes twice, :meth:`RigidIntegrator3D.first_step`). ``fields``: keep in
        :attr:`fields` the velocity and pressure on this step's mesh (time
        :attr:`field_time`, the step's start) with the particles at their force- and
        torque-free velocities -A^-1 F0 (what they move at, to their inertia). After
        the first step the solver, :attr:`dofs` and :attr:`cells` hold the predicted
        configuration's mesh."""
        F0, A = self._here(fields)
        if not self.integrator.history:
            self.integrator.first_step(F0, A, dt, self.t, self._resistance)
        else:
            self.integrator.step(F0, A, dt, self.t)
        self.t += dt
        self.step_index += 1
        self.dt_prev = dt

    def advance(self, clock: TimeStepper, fields: bool = False) -> None:
        """One step by ``clock`` (time.adaptive: retaken shorter on this step's mesh
        while its estimate, :func:`fsi.simulation.step3d.step_error`, is over
        time.tolerance, or while the first step's predicted configuration cannot be
        meshed); ``fields`` as in :meth:`step`. The clock's time and step count become
        this simulation's."""
        F0, A = self._here(fields)
        clock.advance(RigidStep3D(self.integrator, F0, A, self.t, self._resistance,
                                  self.shear_rate(),
                                  (LayoutError, MeshingError, SolverError,
                                   np.linalg.LinAlgError)))
        self.t, self.step_index = clock.t, clock.step_index
        self.dt_prev = clock.dt_prev or 0.0

    def shear_rate(self) -> float:
        """The flow's rate [1/s]: its velocity scale over the box's half height (the
        adaptive estimate's time scale, as in 2D)."""
        return scales.velocity_scale(self.case.flow) / (0.5 * self.case.channel.height)

    def _here(self, fields: bool) -> tuple[np.ndarray, np.ndarray]:
        """F0 and A on a mesh where the particles are; the first time, the bodies
        started at their free velocities; the wrench at the step's start and
        (``fields``) the flow kept."""
        F0, A = self._resistance()
        if not self.integrator.history:
            self.integrator.start(F0, A, self.t)  # the free velocities
        self.wrench = F0 + A @ np.concatenate([b.v for b in self.bodies])
        if fields:
            self.solver.solve(np.linalg.solve(A, -F0).reshape(-1, 6))
            self.fields = self.solver.velocity_pressure()
            self.field_time = self.t
        return F0, A

    def close(self) -> None:
        self.solver.close()
        self.mesher.close()
