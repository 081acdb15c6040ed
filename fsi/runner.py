"""Run a validated case into a results directory, with progress and live output."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from mpi4py import MPI

import numpy as np

from fsi.case import Case
from fsi.coupler import Simulation, SimulationStopped, StepRecord, with_solver_defaults
from fsi.output import ResultWriter
from fsi.progress import Progress, StepWatch


@dataclass
class RunSummary:
    steps: int
    time: float
    wall: float
    stopped: str | None
    dt_stable: float | None
    timings: dict[str, float]


class RunComplete(Exception):
    """The run reached its stop criterion before time.end (not an error)."""


def say(comm: MPI.Comm, text: str) -> None:
    if comm.rank == 0:
        print(text, flush=True)


def run_case(case: Case, outdir: str | Path, comm: MPI.Intracomm = MPI.COMM_WORLD,
             progress: bool | None = None, slow_step: float = 60.0) -> RunSummary:
    """Run ``case``; results go to ``outdir`` as the run goes. A strongly coupled step
    running over ``slow_step`` seconds says where it is, every ``slow_step`` seconds."""
    show = case.output.progress if progress is None else progress
    case = with_solver_defaults(case)
    sim = Simulation(case, comm)
    writer = ResultWriter(outdir, case, comm)
    bar = Progress(case.time.end, enabled=show and comm.rank == 0)
    every = case.output.every
    start = time.perf_counter()
    stopped: str | None = None

    turn_last: float | None = None
    turn_total = 0.0

    def turned() -> float:
        """How far particle 0 has turned [deg] (its turn_angle, unwrapped)."""
        nonlocal turn_last, turn_total
        a = sim.particles[0].turn_angle()
        if turn_last is not None:
            turn_total += (a - turn_last + np.pi) % (2 * np.pi) - np.pi
        turn_last = a
        return abs(np.degrees(turn_total))

    fields_time: dict[str, float | None] = {"t": None}

    def write_solids(t: float) -> None:
        for k, part in enumerate(sim.particles):
            if (u := part.displacement()) is not None:
                writer.solid_fields(k, t, u)
        fields_time["t"] = t

    watch = StepWatch(after=slow_step, every=slow_step)
    counts = {"newton": 0, "retries": 0}

    def solid_counts() -> tuple[int, int]:
        work = [p.solver_work() for p in sim.particles]
        return sum(w[0] for w in work), sum(w[1] for w in work)

    def on_iteration(it: int, resid: float) -> None:
        """A slow step says where it is."""
        if (wall := watch.due()) is None:
            return
        newton, retries = solid_counts()
        if bar.enabled and bar.tty:
            print(file=bar.stream)
        say(comm, f"t = {sim.t:g} s: this step has run {wall:.0f} s: coupling iteration "
                  f"{it} (max {case.coupling.max_iterations}), residual {resid:.2e} "
                  f"(tolerance {case.coupling.tolerance:g}); the solid's Newton took "
                  f"{newton - counts['newton']} iterations, {retries - counts['retries']} "
                  "solves needed the line-search retry")

    sim.on_iteration = on_iteration

    def on_step(rec: StepRecord, s: Simulation) -> None:
        if s.step_index == 0 and s.flexible and s.strong:
            say(comm, f"strong coupling, split {s.split!r} (the explicit scheme's "
                      f"estimated stable time step 3 m/R = {s.dt_stable:.4g} s; "
                      f"dt = {case.time.dt:g} s)")
        elif s.step_index == 0 and s.flexible:
            assert s.dt_stable is not None  # set by the first fluid solve, before step 0's row
            say(comm, f"explicit coupling: estimated stable time step 3 m/R = "
                      f"{s.dt_stable:.4g} s (dt = {case.time.dt:g} s)")
            if case.time.dt > s.dt_stable:
                say(comm, f"WARNING: dt = {case.time.dt:g} s exceeds the explicit scheme's "
                          f"stable step {s.dt_stable:.4g} s: expect oscillation or blow-up "
                          "(raise the density or lower dt)")
        t0 = time.perf_counter()
        writer.row(rec)
        last = rec.time >= case.time.end - 1e-9 * case.time.dt
        if case.output.fields and every > 0 and (s.step_index % every == 0 or last):
            u, p = s.fluid.velocity_pressure()
            writer.fluid_fields(s.step_index, rec.time, u, p)
            write_solids(rec.time)
        s.timings.add("output", time.perf_counter() - t0)
        if not np.all(np.isfinite(np.concatenate([np.ravel(v) for v in rec.velocity]))):
            raise SimulationStopped(f"t = {rec.time:g} s: the particle velocity is not finite")
        extra = f"angle {np.degrees(rec.angle[0]):.1f} deg"
        if s.coupling_log:
            its, res = s.coupling_log[-1]
            writer.coupling_row(rec.time, its, res)
            extra += f"  coupling {its} it, residual {res:.1e}"
        bar.update(s.step_index, rec.time, extra)
        limit = case.time.stop_after_turn
        if limit > 0 and (deg := turned()) >= limit:
            raise RunComplete(f"particle 0 has turned by {deg:.1f} degrees "
                              f"(time.stop_after_turn = {limit:g}) at t = {rec.time:g} s")
        watch.start()
        counts["newton"], counts["retries"] = solid_counts()

    done: str | None = None
    try:
        sim.run(on_step)
    except RunComplete as msg:
        done = str(msg)
    except KeyboardInterrupt:
        if comm.size > 1:  # the ranks cannot agree where they were: just go
            raise
        stopped = f"t = {sim.t:g} s: interrupted (Ctrl-C)"
    except SimulationStopped as err:
        stopped = str(err)
        # the solids as they were when the run stopped (a fold, say), for a look
        if case.output.fields and fields_time["t"] != sim.t:
            write_solids(sim.t)
    finally:
        bar.done()
        writer.close()
        sim.close()
    if stopped:
        say(comm, f"stopped: {stopped} (results so far are in {outdir})")
    if done:
        say(comm, f"done: {done}")
    if case.output.figures and comm.rank == 0:
        from fsi import plots

        try:
            plots.draw(outdir)
        except Exception as err:  # a figure must never lose the results
            print(f"fsi: figures failed: {err}", file=sys.stderr)
    comm.barrier()
    return RunSummary(sim.step_index, sim.t, time.perf_counter() - start, stopped,
                      sim.dt_stable, dict(sim.timings.values))
