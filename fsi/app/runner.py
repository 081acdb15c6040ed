"""Run a validated case into a results directory, with progress and live output."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from mpi4py import MPI

import numpy as np

from fsi.app.summary import RunSummary, say
from fsi.config.case import Case, with_mesh_sizes
from fsi.io.output import ResultWriter, versions
from fsi.io.progress import Progress, StepWatch
from fsi.io.statistics import averages
from fsi.io.timeseries import read_timeseries
from fsi.runtime.guard import Guard
from fsi.simulation import checkpoint
from fsi.simulation.record import StepRecord
from fsi.simulation.simulation import Simulation, SimulationStopped, with_solver_defaults


class RunComplete(Exception):
    """The run reached its stop criterion before time.end (not an error)."""


def _resumable(case: Case, outdir: Path) -> dict[str, Any]:
    """The results directory's checkpoint, if it belongs to ``case`` (the same case as
    run but for time.end, the same fsi and stack versions)."""
    state = checkpoint.read(outdir / checkpoint.NAME)
    saved, now = _flat(state["case"]), _flat(case.to_dict())
    diff = sorted(k for k in set(saved) | set(now)
                  if k != "time.end" and saved.get(k) != now.get(k))
    if diff:
        raise checkpoint.CheckpointError(
            f"{outdir}: its checkpoint is of another case (differs in {', '.join(diff)}); "
            "only time.end may change on --resume (use another results directory, or "
            "--force to start again)")
    mine = {k: v for k, v in versions().items() if k != "mpi_ranks"}
    theirs = {k: v for k, v in state["versions"].items() if k != "mpi_ranks"}
    if mine != theirs:
        changed = ", ".join(f"{k} {theirs.get(k)} -> {v}" for k, v in mine.items()
                            if theirs.get(k) != v)
        raise checkpoint.CheckpointError(
            f"{outdir}: its checkpoint was written by another version ({changed}); a "
            "resumed run would not repeat the uninterrupted one: start again (--force)")
    if state["simulation"]["t"] > case.time.end + 1e-9 * case.time.dt:
        raise checkpoint.CheckpointError(
            f"{outdir}: its checkpoint is at t = {state['simulation']['t']:g} s, past "
            f"time.end = {case.time.end:g} s")
    return state


@dataclass
class _Turn:
    """How far particle 0 has turned (unwrapped), for time.stop_after_turn."""

    turn_last: float | None = None
    turn_total: float = 0.0

    def turned(self, a: float) -> float:
        """Particle 0's turn_angle is now ``a`` [rad]: how far it has turned [deg]."""
        if self.turn_last is not None:
            self.turn_total += (a - self.turn_last + np.pi) % (2 * np.pi) - np.pi
        self.turn_last = a
        return abs(np.degrees(self.turn_total))


@dataclass
class _Checkpoints:
    """The runner's checkpoint bookkeeping: the state at the current step's start, the
    last one written, what writing it cost [s], when [s], steps since."""

    path: Path
    comm: MPI.Intracomm
    since: float
    state: dict[str, Any] | None = None
    written: dict[str, Any] | None = None
    cost: float = 0.0
    steps: int = 0

    def take(self, state: dict[str, Any], every: int) -> bool:
        """``state`` is the one at the start of this step: whether a checkpoint is due
        (every ``every`` steps; 0: when 50 x its write time has passed)."""
        self.state = state
        self.steps += 1
        due = (self.steps >= every) if every > 0 else \
            time.perf_counter() - self.since >= 50.0 * self.cost
        # rank 0 (which writes, and times the writing) decides for every rank: the
        # write is followed by a broadcast all ranks must reach together
        return bool(self.comm.bcast(due, root=0))

    def save(self) -> None:
        """Write the state taken at the start of the current step (rank 0)."""
        if self.state is None or self.written is self.state:
            return
        error = None
        if self.comm.rank == 0:
            try:
                self.cost = checkpoint.write(self.path, self.state)
            except OSError as err:
                error = str(err)
        error = self.comm.bcast(error, root=0)  # every rank stops, not rank 0 alone
        if error is not None:
            raise OSError(error)
        self.written, self.since, self.steps = self.state, time.perf_counter(), 0


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    """A nested case dict as {"section.key": value}, lists of tables indexed."""
    if isinstance(d, dict):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    if isinstance(d, list) and d and all(isinstance(v, dict) for v in d):
        out = {}
        for i, v in enumerate(d):
            out.update(_flat(v, f"{prefix}{i}."))
        return out
    return {prefix[:-1]: list(d) if isinstance(d, tuple) else d}


def resumable(case: Case, outdir: str | Path) -> dict[str, Any]:
    """The checkpoint a resumed run of ``case`` in ``outdir`` would continue from;
    :class:`fsi.simulation.checkpoint.CheckpointError` with the reason if there is none."""
    return _resumable(with_solver_defaults(case), Path(outdir))


def run_case(case: Case, outdir: str | Path, comm: MPI.Intracomm = MPI.COMM_WORLD,
             progress: bool | None = None, slow_step: float = 60.0, resume: bool = False,
             max_wall: float = 0.0, signals: bool = True) -> RunSummary:
    """Run ``case``; results go to ``outdir`` as the run goes. A strongly coupled step
    running over ``slow_step`` seconds says where it is, every ``slow_step`` seconds.
    ``resume``: continue from ``outdir``'s checkpoint. ``max_wall`` [s, 0: none]: stop
    cleanly past this wall time. ``signals``: SIGINT and SIGTERM stop the run at the
    next safe point with a checkpoint (main thread only)."""
    if case.channel.depth > 0.0:
        if resume:
            raise ValueError("a 3D run does not resume yet: run it again without --resume")
        from fsi.app.run3d import run_case_3d

        return run_case_3d(case, Path(outdir), comm, progress)
    return CaseRun(case, Path(outdir), comm, progress, slow_step, resume, max_wall).run(signals)


class CaseRun:
    """One run of a case into its results directory: the observer of
    :meth:`fsi.simulation.simulation.Simulation.run` (:meth:`at_step_start`,
    :meth:`on_step`, :meth:`on_iteration`) and what the run does at its end
    (:meth:`run`)."""

    def __init__(self, case: Case, outdir: Path, comm: MPI.Intracomm,
                 progress: bool | None, slow_step: float, resume: bool,
                 max_wall: float) -> None:
        self.outdir, self.comm = outdir, comm
        show = case.output.progress if progress is None else progress
        # the case as run (written to outdir, checked on resume): solver defaults and mesh
        # sizes filled in
        self.case = case = with_mesh_sizes(with_solver_defaults(case))
        state = _resumable(case, outdir) if resume else None
        self.guard = Guard(comm, case.time.max_wall_per_step, max_wall)
        self.sim = sim = Simulation(case, comm, guard=self.guard)
        if state is not None:
            sim.restore(state["simulation"])
        self.writer = ResultWriter(outdir, case, comm,
                                   resume_at=sim.t if state is not None else None)
        self.bar = Progress(case.time.end, enabled=show and comm.rank == 0)
        self.start = time.perf_counter()
        self.turn = _Turn(**state["runner"]) if state is not None else _Turn()
        self.fields_time: float | None = None  # when the solids were last written
        self.as_run, self.stack = case.to_dict(), versions()
        self.ckpt = _Checkpoints(outdir / checkpoint.NAME, comm, since=time.perf_counter())
        self.watch = StepWatch(after=slow_step, every=slow_step)
        # the solids' Newton iterations and retries when this step began
        self.newton, self.retries = 0, 0
        sim.on_iteration = self.on_iteration
        self.last_row: float | None = None  # the time of the last row written
        self.fields_bytes = 0  # what the last field output took on disk

    def say(self, text: str) -> None:
        say(self.comm, text)

    def write_solids(self, t: float) -> None:
        for k, part in enumerate(self.sim.particles):
            if (u := part.displacement()) is not None:
                self.writer.solid_fields(k, t, u)
        self.fields_time = t

    def solid_counts(self) -> tuple[int, int]:
        work = [p.solver_work() for p in self.sim.particles]
        return sum(w[0] for w in work), sum(w[1] for w in work)

    def at_step_start(self, s: Simulation) -> None:
        """A checkpoint of the state at t_n when due; a stop request honoured here."""
        state = {"simulation": s.checkpoint(), "runner": asdict(self.turn),
                 "case": self.as_run, "versions": self.stack}
        due = self.ckpt.take(state, self.case.output.checkpoint_every)
        if due or s.step_index == 0:
            self.ckpt.save()
        if self.guard.expired(step=False):
            self.ckpt.save()
            raise SimulationStopped(f"t = {s.t:g} s: {self.guard.reason()}")
        self.guard.start_step()

    def on_iteration(self, it: int, resid: float) -> None:
        """A slow step says where it is."""
        if (wall := self.watch.due()) is None:
            return
        newton, retries = self.solid_counts()
        if self.bar.enabled and self.bar.tty:
            print(file=self.bar.stream)
        coupling = self.case.coupling
        self.say(f"t = {self.sim.t:g} s: this step has run {wall:.0f} s: coupling iteration "
                 f"{it} (max {coupling.max_iterations}), residual {resid:.2e} "
                 f"(tolerance {coupling.tolerance:g}); the solid's Newton took "
                 f"{newton - self.newton} iterations, {retries - self.retries} "
                 "solves needed the line-search retry")

    def on_step(self, rec: StepRecord, s: Simulation) -> None:
        """The state at t_n recorded: its rows and fields written, the run checked."""
        case = self.case
        if s.step_index == 0:
            for line in _coupling_notes(s, case.time.dt):
                self.say(line)
        if (warning := s.flux_warning(rec)) is not None:
            self.say(f"WARNING: {warning}")
        t0 = time.perf_counter()
        self.writer.row(rec)
        if rec.rheology is not None:
            self.writer.rheology_row(rec.rheology)
        self.last_row = rec.time
        last = rec.time >= case.time.end - 1e-9 * case.time.dt
        if case.output.fields and case.output.every > 0 and (s.fields_due() or last):
            _room_for_fields(self.outdir, self.fields_bytes, rec.time, self.comm)
            size0 = _size(self.outdir / "fields")
            u, p = s.fluid.velocity_pressure()
            self.writer.fluid_fields(s.step_index, rec.time, u, p)
            self.write_solids(rec.time)
            self.fields_bytes = _size(self.outdir / "fields") - size0
        s.timings.add("output", time.perf_counter() - t0)
        if not np.all(np.isfinite(np.concatenate([np.ravel(v) for v in rec.velocity]))):
            raise SimulationStopped(f"t = {rec.time:g} s: the particle velocity is not finite")
        extra = f"angle {np.degrees(rec.angle[0]):.1f} deg"
        if s.coupling_log:
            its, res = s.coupling_log[-1]
            self.writer.coupling_row(rec.time, its, res)
            extra += f"  coupling {its} it, residual {res:.1e}"
        self.bar.update(s.step_index, rec.time, extra)
        limit = case.time.stop_after_turn
        if limit > 0 and (deg := self.turn.turned(s.particles[0].turn_angle())) >= limit:
            raise RunComplete(f"particle 0 has turned by {deg:.1f} degrees "
                              f"(time.stop_after_turn = {limit:g}) at t = {rec.time:g} s")
        self.watch.start()
        self.newton, self.retries = self.solid_counts()

    def run(self, signals: bool = True) -> RunSummary:
        """Step to the end (or a stop), then :meth:`finish`; what the run did."""
        sim, case = self.sim, self.case
        stopped: str | None = None
        done: str | None = None
        with _stop_on_signals(self.guard, self.comm, enabled=signals):
            try:
                sim.run(self.on_step, at_step_start=self.at_step_start)
            except RunComplete as msg:
                done = str(msg)
            except KeyboardInterrupt:  # a Ctrl-C that reached Python outside the handler
                stopped = f"t = {sim.t:g} s: interrupted (Ctrl-C)"
            except SimulationStopped as err:
                stopped = str(err)
                # the solids as they were when the run stopped (a fold, say), for a look
                # (not onto a full disk)
                if case.output.fields and self.fields_time != sim.t and "MB free" not in stopped:
                    try:
                        self.write_solids(sim.t)
                    except OSError as err2:
                        self.say(f"fsi: could not write the solids at the stop: {err2}")
            except OSError as err:  # a full disk, say: the rows so far are whole
                stopped = f"t = {sim.t:g} s: could not write the results: {err}"
            finally:
                self.bar.done()
                try:
                    self.ckpt.save()  # the state at the start of the last step taken
                except OSError as err:
                    self.say(f"fsi: could not write the checkpoint: {err}")
                self.writer.close()
                sim.close()
            self.finish(stopped, done)
        return RunSummary(sim.step_index, sim.t, time.perf_counter() - self.start, stopped,
                          sim.dt_stable, dict(sim.timings.values), len(sim.rejected))

    def finish(self, stopped: str | None, done: str | None) -> None:
        """Why the run ended, then the figures (rank 0; a failed figure loses nothing)."""
        if stopped:
            if self.last_row is not None and \
                    abs(self.last_row - self.sim.t) > 1e-9 * self.case.time.dt:
                stopped += f"; the last row written is t = {self.last_row:g} s"
            self.say(f"stopped: {stopped} (results so far are in {self.outdir}; "
                     f"continue with fsi run ... --resume)")
        if done:
            self.say(f"done: {done}")
        if (line := rheology_summary(self.outdir)) is not None:
            self.say(line)
        if self.case.output.figures and self.comm.rank == 0:
            from fsi.io import plots

            try:
                plots.draw(self.outdir)
            except Exception as err:  # a figure must never lose the results
                print(f"fsi: figures failed: {err}", file=sys.stderr)
        self.comm.barrier()


def rheology_summary(outdir: Path) -> str | None:
    """The run's rheology past the transient (:func:`fsi.io.statistics.averages`, the
    first 20 % of the strain left out), or None without rheology.csv."""
    path = outdir / "rheology.csv"
    if not path.is_file():
        return None
    r = read_timeseries(path)
    if not r or len(r["strain"]) < 2:
        return None
    parts = []
    for key, label in (("relative_viscosity", "relative viscosity (walls)"),
                       ("relative_viscosity_stresslet", "(stresslets)"),
                       ("normal_stress_difference", "N1 / (mu G)"),
                       ("a_xx", "a_xx"), ("a_xy", "a_xy")):
        avg = averages(r["strain"], r[key])
        parts.append(f"{label} {avg.mean:.6g} +- {avg.error:.2g}")
    since = averages(r["strain"], r["relative_viscosity"]).since
    return (f"rheology from strain {since:.3g} to {r['strain'][-1]:.3g} (standard errors of "
            "10 batch means): " + ", ".join(parts))


def _coupling_notes(s: Simulation, dt: float) -> list[str]:
    """What the coupling of deformable particles chose at the first step, and whether
    ``dt`` is stable (nothing without deformable particles)."""
    if s.flexible and s.strong:
        return [f"strong coupling, split {s.split!r} (rigid-mode inertia time "
                f"m/R {s.inertia_time:.4g} s; dt = {dt:g} s)"]
    if not s.flexible:
        return []
    assert s.dt_stable is not None  # set by the first fluid solve, before step 0's row
    notes = [f"explicit coupling: estimated stable time step {s.dt_stable:.4g} s "
             f"(interface modes; 3 m/R of the rigid modes alone "
             f"{3.0 * s.inertia_time:.4g} s; dt = {dt:g} s)"]
    if s.dt_stable_at_dt is False:
        notes.append(f"WARNING: dt = {dt:g} s is above the explicit scheme's estimated "
                     f"stable step {s.dt_stable:.4g} s, and the estimate finds it "
                     "unstable too: expect oscillation or blow-up. Use "
                     "coupling.scheme = \"strong\" (its split \"auto\" takes "
                     "\"motion\" for a soft particle), or time.dt below "
                     f"{s.dt_stable:.4g} s")
    elif s.dt_stable_at_dt:
        notes.append(f"dt = {dt:g} s is above the estimated stable step, but the "
                     "estimate finds dt itself stable (its stable steps are not one "
                     "interval)")
    return notes


def _size(d: Path) -> int:
    """Bytes in the files of ``d`` (0 if it is missing)."""
    try:
        return sum(f.stat().st_size for f in d.iterdir() if f.is_file())
    except OSError:
        return 0


def _room_for_fields(outdir: Path, last: int, t: float, comm: MPI.Intracomm) -> None:
    """Stop before writing fields onto a nearly full disk (a full disk made the VTK
    writer crash): at least 50 MB and three times the last output's size free (rank 0
    decides, for every rank)."""
    need = max(50_000_000, 3 * comm.allreduce(last, op=MPI.MAX))
    free = shutil.disk_usage(outdir).free if comm.rank == 0 else 0
    free = comm.bcast(free, root=0)
    if free < need:
        raise SimulationStopped(
            f"t = {t:g} s: the disk holding {outdir} has {free / 1e6:.0f} MB free, under "
            f"the {need / 1e6:.0f} MB the next fields need (output.fields; the rows so far "
            "are whole): free space, then fsi resume")


@contextlib.contextmanager
def _stop_on_signals(guard: Guard, comm: MPI.Comm, enabled: bool = True) -> Iterator[None]:
    """SIGINT and SIGTERM ask the run to stop at the next safe point (the guard); a
    second one says it is already stopping. The previous handlers are restored after,
    so a signal while the figures are drawn is no traceback either."""
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield
        return
    handler = _SignalStop(guard)
    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@dataclass
class _SignalStop:
    """The handler of SIGINT and SIGTERM: the first asks ``guard`` to stop, the second
    says it is stopping, the third ends the process."""

    guard: Guard
    count: int = 0

    def __call__(self, signum: int, frame: object) -> None:
        name = signal.Signals(signum).name
        self.count += 1
        if self.guard.request is None:
            self.guard.request = "Ctrl-C" if name == "SIGINT" else name
            print(f"fsi: {name}: stopping after this step (a checkpoint is kept)",
                  file=sys.stderr, flush=True)
        elif self.count == 2:
            print(f"fsi: {name}: already stopping (a third one ends the process at once)",
                  file=sys.stderr, flush=True)
        else:  # a solver that never returns (or ranks waiting on each other)
            print(f"fsi: {name}: ending now; the last checkpoint is kept", file=sys.stderr,
                  flush=True)
            os._exit(128 + signum)
