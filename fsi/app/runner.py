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

from fsi.config.case import Case, with_mesh_sizes
from fsi.io.output import ResultWriter, versions
from fsi.io.progress import Progress, StepWatch
from fsi.runtime.guard import Guard
from fsi.simulation import checkpoint
from fsi.simulation.simulation import (
    Simulation,
    SimulationStopped,
    StepRecord,
    with_solver_defaults,
)


@dataclass
class RunSummary:
    steps: int
    time: float
    wall: float
    stopped: str | None
    dt_stable: float | None
    timings: dict[str, float]
    retaken: int = 0  # adaptive: steps taken again shorter (error estimate or failure)


class RunComplete(Exception):
    """The run reached its stop criterion before time.end (not an error)."""


def say(comm: MPI.Comm, text: str) -> None:
    if comm.rank == 0:
        print(text, flush=True)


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


@dataclass
class _Checkpoints:
    """The runner's checkpoint bookkeeping: the state at the current step's start, the
    last one written, what writing it cost [s], when [s], steps since."""

    since: float
    state: dict[str, Any] | None = None
    written: dict[str, Any] | None = None
    cost: float = 0.0
    steps: int = 0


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
    outdir = Path(outdir)
    show = case.output.progress if progress is None else progress
    # the case as run (written to outdir, checked on resume): solver defaults and mesh
    # sizes filled in
    case = with_mesh_sizes(with_solver_defaults(case))
    state = _resumable(case, outdir) if resume else None
    guard = Guard(comm, case.time.max_wall_per_step, max_wall)
    sim = Simulation(case, comm, guard=guard)
    if state is not None:
        sim.restore(state["simulation"])
    writer = ResultWriter(outdir, case, comm, resume_at=sim.t if state is not None else None)
    bar = Progress(case.time.end, enabled=show and comm.rank == 0)
    every = case.output.every
    start = time.perf_counter()
    stopped: str | None = None

    turn = _Turn(**state["runner"]) if state is not None else _Turn()

    def turned() -> float:
        """How far particle 0 has turned [deg] (its turn_angle, unwrapped)."""
        a = sim.particles[0].turn_angle()
        if turn.turn_last is not None:
            turn.turn_total += (a - turn.turn_last + np.pi) % (2 * np.pi) - np.pi
        turn.turn_last = a
        return abs(np.degrees(turn.turn_total))

    fields_time: dict[str, float | None] = {"t": None}

    def write_solids(t: float) -> None:
        for k, part in enumerate(sim.particles):
            if (u := part.displacement()) is not None:
                writer.solid_fields(k, t, u)
        fields_time["t"] = t

    as_run, stack = case.to_dict(), versions()
    ckpt = _Checkpoints(since=time.perf_counter())

    def save_checkpoint() -> None:
        """Write the state taken at the start of the current step (rank 0)."""
        if ckpt.state is None or ckpt.written is ckpt.state:
            return
        error = None
        if comm.rank == 0:
            try:
                ckpt.cost = checkpoint.write(outdir / checkpoint.NAME, ckpt.state)
            except OSError as err:
                error = str(err)
        error = comm.bcast(error, root=0)  # every rank stops, not rank 0 alone
        if error is not None:
            raise OSError(error)
        ckpt.written, ckpt.since, ckpt.steps = ckpt.state, time.perf_counter(), 0

    def at_step_start(s: Simulation) -> None:
        """A checkpoint of the state at t_n when due; a stop request honoured here."""
        ckpt.state = {"simulation": s.checkpoint(), "runner": asdict(turn),
                      "case": as_run, "versions": stack}
        n = case.output.checkpoint_every
        ckpt.steps += 1
        due = (ckpt.steps >= n) if n > 0 else \
            time.perf_counter() - ckpt.since >= 50.0 * ckpt.cost
        # rank 0 (which writes, and times the writing) decides for every rank: the
        # write is followed by a broadcast all ranks must reach together
        due = comm.bcast(due, root=0)
        if due or s.step_index == 0:
            save_checkpoint()
        if guard.expired(step=False):
            save_checkpoint()
            raise SimulationStopped(f"t = {s.t:g} s: {guard.reason()}")
        guard.start_step()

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
    last_row: dict[str, float | None] = {"t": None}
    fields_bytes = {"last": 0}

    def on_step(rec: StepRecord, s: Simulation) -> None:
        if s.step_index == 0 and s.flexible and s.strong:
            say(comm, f"strong coupling, split {s.split!r} (rigid-mode inertia time "
                      f"m/R {s.inertia_time:.4g} s; dt = {case.time.dt:g} s)")
        elif s.step_index == 0 and s.flexible:
            assert s.dt_stable is not None  # set by the first fluid solve, before step 0's row
            say(comm, f"explicit coupling: estimated stable time step {s.dt_stable:.4g} s "
                      f"(interface modes; 3 m/R of the rigid modes alone "
                      f"{3.0 * s.inertia_time:.4g} s; dt = {case.time.dt:g} s)")
            if s.dt_stable_at_dt is False:
                say(comm, f"WARNING: dt = {case.time.dt:g} s is above the explicit "
                          f"scheme's estimated stable step {s.dt_stable:.4g} s, and the "
                          "estimate finds it unstable too: expect oscillation or blow-up. Use "
                          "coupling.scheme = \"strong\" (its split \"auto\" takes "
                          "\"motion\" for a soft particle), or time.dt below "
                          f"{s.dt_stable:.4g} s")
            elif s.dt_stable_at_dt:
                say(comm, f"dt = {case.time.dt:g} s is above the estimated stable step, "
                          "but the estimate finds dt itself stable (its stable steps are "
                          "not one interval)")
        if (warning := s.flux_warning(rec)) is not None:
            say(comm, f"WARNING: {warning}")
        t0 = time.perf_counter()
        writer.row(rec)
        last_row["t"] = rec.time
        last = rec.time >= case.time.end - 1e-9 * case.time.dt
        if case.output.fields and every > 0 and (s.fields_due() or last):
            _room_for_fields(outdir, fields_bytes["last"], rec.time, comm)
            size0 = _size(outdir / "fields")
            u, p = s.fluid.velocity_pressure()
            writer.fluid_fields(s.step_index, rec.time, u, p)
            write_solids(rec.time)
            fields_bytes["last"] = _size(outdir / "fields") - size0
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
    with _stop_on_signals(guard, comm, enabled=signals):
        try:
            sim.run(on_step, at_step_start=at_step_start)
        except RunComplete as msg:
            done = str(msg)
        except KeyboardInterrupt:  # a Ctrl-C that reached Python outside the handler
            stopped = f"t = {sim.t:g} s: interrupted (Ctrl-C)"
        except SimulationStopped as err:
            stopped = str(err)
            # the solids as they were when the run stopped (a fold, say), for a look
            # (not onto a full disk)
            if case.output.fields and fields_time["t"] != sim.t and "MB free" not in stopped:
                try:
                    write_solids(sim.t)
                except OSError as err2:
                    say(comm, f"fsi: could not write the solids at the stop: {err2}")
        except OSError as err:  # a full disk, say: the rows so far are whole
            stopped = f"t = {sim.t:g} s: could not write the results: {err}"
        finally:
            bar.done()
            try:
                save_checkpoint()  # the state at the start of the last step taken
            except OSError as err:
                say(comm, f"fsi: could not write the checkpoint: {err}")
            writer.close()
            sim.close()
        if stopped:
            if last_row["t"] is not None and abs(last_row["t"] - sim.t) > 1e-9 * case.time.dt:
                stopped += f"; the last row written is t = {last_row['t']:g} s"
            say(comm, f"stopped: {stopped} (results so far are in {outdir}; "
                      f"continue with fsi run ... --resume)")
        if done:
            say(comm, f"done: {done}")
        if case.output.figures and comm.rank == 0:
            from fsi.io import plots

            try:
                plots.draw(outdir)
            except Exception as err:  # a figure must never lose the results
                print(f"fsi: figures failed: {err}", file=sys.stderr)
        comm.barrier()
    return RunSummary(sim.step_index, sim.t, time.perf_counter() - start, stopped,
                      sim.dt_stable, dict(sim.timings.values), len(sim.rejected))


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

    count = {"n": 0}

    def handler(signum: int, frame: object) -> None:
        name = signal.Signals(signum).name
        count["n"] += 1
        if guard.request is None:
            guard.request = "Ctrl-C" if name == "SIGINT" else name
            print(f"fsi: {name}: stopping after this step (a checkpoint is kept)",
                  file=sys.stderr, flush=True)
        elif count["n"] == 2:
            print(f"fsi: {name}: already stopping (a third one ends the process at once)",
                  file=sys.stderr, flush=True)
        else:  # a solver that never returns (or ranks waiting on each other)
            print(f"fsi: {name}: ending now; the last checkpoint is kept", file=sys.stderr,
                  flush=True)
            os._exit(128 + signum)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
