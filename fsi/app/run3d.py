"""``fsi run`` of a 3D case (``channel.depth`` > 0): results written as the run goes.

- ``case.toml``: the case as run (defaults and mesh sizes filled in);
- ``timeseries.csv``: one row per step and particle (:data:`COLUMNS`, SI units): the
  centre, velocity, angular velocity, the symmetry axis p, Jeffery's orbit constant
  (:func:`fsi.physics.theory.orbit_constant`, a spheroid's; nan for the others), and
  the fluid's force and torque at the step's start, and the step that ended at the
  row's time (``dt``, 0 in the first row);
- ``fields/``: the fluid's velocity and pressure every ``output.every`` steps (at the
  step's start, the particles at their free velocities), a quadratic VTK grid per mesh
  and rank, ``fluid_<step>_r<rank>.vtu``, indexed by ``fluid.pvd`` (ParaView, pyvista);
- ``figures/``: the axis against Jeffery's orbit, the orbit on the unit sphere
  (:mod:`fsi.io.plots3d`).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from mpi4py import MPI

import numpy as np

from fsi.app.summary import RunSummary, say
from fsi.config.case import Case
from fsi.io.output import case_toml, versions, write_pvd, write_vtu
from fsi.io.progress import Progress
from fsi.mesh.remesh import MeshingError
from fsi.runtime.linalg import SolverError
from fsi.simulation.simulation3d import LayoutError, Row3D, Simulation3D
from fsi.simulation.step3d import GROWTH
from fsi.simulation.stepper import StepFailed, TimeStepper

COLUMNS = ["time", "particle", "x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz",
           "px", "py", "pz", "orbit_constant", "fx", "fy", "fz", "tx", "ty", "tz", "dt"]


def _line(r: Row3D) -> str:
    vals = [r.time, r.particle, *r.x, *r.v, *r.axis, r.orbit_constant, *r.force, r.dt]
    return ",".join(str(int(v)) if i == 1 else repr(float(v)) for i, v in enumerate(vals))


def run_case_3d(case: Case, outdir: Path, comm: MPI.Intracomm = MPI.COMM_WORLD,
                progress: bool | None = None) -> RunSummary:
    """Run the 3D ``case`` into ``outdir``."""
    start = time.perf_counter()
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / "fields").mkdir(exist_ok=True)
    if comm.rank == 0:
        (outdir / "case.toml").write_text(case_toml(case, versions()))
    show = case.output.progress if progress is None else progress
    bar = Progress(case.time.end, enabled=show and comm.rank == 0)
    sim = Simulation3D(case, comm)
    dt, end = case.time.dt, case.time.end
    n_steps = max(1, int(np.ceil(end / dt - 1e-9)))
    stopped: str | None = None
    ts = outdir / "timeseries.csv"
    index: list[tuple[float, str, int]] = []

    def write(rows: list[Row3D], mode: str = "a") -> None:
        if comm.rank == 0:
            with open(ts, mode, newline="") as fh:
                if mode == "w":
                    fh.write(",".join(COLUMNS) + "\r\n")
                fh.writelines(_line(r) + "\r\n" for r in rows)

    clock = (TimeStepper(case.time, case.output, growth=GROWTH,
                         even_landing=True) if case.time.adaptive
             else None)
    try:
        write(sim.rows(), "w")
        k = 0
        while (k < n_steps if clock is None else clock.t < end - 1e-9 * dt):
            if clock is None:
                h = min(dt, end - sim.t) if k == n_steps - 1 else dt
                every = case.output.every
                fields = bool(case.output.fields and every
                              and (k % every == 0 or k == n_steps - 1))
            else:  # at the output times, and (as fixed steps) at the last step's start
                fields = clock.fields_due() or bool(
                    case.output.fields and case.output.every
                    and clock.t + clock.next_dt() >= end * (1.0 - 1e-12))
            try:
                if clock is None:
                    sim.step(h, fields)
                else:
                    sim.advance(clock, fields)
            except (LayoutError, MeshingError, SolverError, StepFailed) as err:
                stopped = f"t = {sim.t:g} s: {err}"
                break
            write(sim.rows())
            if fields:
                _write_fields(sim, outdir / "fields", k, index)
            bar.update(sim.step_index, sim.t, f"{sim.dofs} dofs")
            k += 1
    finally:
        bar.done()
        sim.close()
    wall = time.perf_counter() - start
    parts = ", ".join(f"{name} {v:.1f} s" for name, v in sim.timings.values.items())
    retaken = len(clock.rejected) if clock is not None else 0
    again = f" ({retaken} taken again shorter)" if retaken else ""
    say(comm, f"fsi: 3D, {sim.step_index} steps{again} to t = {sim.t:g} s in {wall:.1f} s "
              f"({sim.dofs} dofs, {sim.cells} tetrahedra on the last mesh, the "
              f"{sim.solver.active} Stokes solver; {parts})")
    if stopped:
        say(comm, f"stopped: {stopped} (results so far are in {outdir})")
    if case.output.figures and comm.rank == 0:
        from fsi.io import plots3d

        try:
            plots3d.draw(outdir)
        except Exception as err:  # a figure must never lose the results
            print(f"fsi: figures failed: {err}", file=sys.stderr)
    comm.barrier()
    return RunSummary(sim.step_index, sim.t, wall, stopped, None, dict(sim.timings.values),
                      retaken=retaken)


def _write_fields(sim: Simulation3D, fields: Path, step: int,
                  index: list[tuple[float, str, int]]) -> None:
    """The last step's flow (:meth:`Simulation3D.step` with ``fields``), at the step's
    start, and the index ``fluid.pvd``."""
    assert sim.fields is not None
    u, p = sim.fields
    name = f"fluid_{step:05d}"
    write_vtu(fields / f"{name}_r{sim.comm.rank}.vtu", u, {"pressure": p}, "velocity")
    index += [(sim.field_time, f"{name}_r{r}.vtu", r) for r in range(sim.comm.size)]
    if sim.comm.rank == 0:
        write_pvd(fields / "fluid.pvd", index)
