"""Command line: ``fsi run CASE.toml -o DIR [--set k=v ...]``, ``fsi plot DIR``,
``fsi study STUDY.toml -o DIR`` and ``fsi animate DIR``.

Exit status: 0 done, 1 the run stopped early (results kept), 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

import numpy as np


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="fsi", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a case file")
    run.add_argument("case", help="case file (TOML, SI units)")
    run.add_argument("-o", "--output", required=True, help="results directory")
    run.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                     help="override a case key (repeatable); particles.0.angle=30 for one "
                          "particle, particles.density=2600 for all")
    run.add_argument("--force", action="store_true",
                     help="write into a results directory that already has results")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument("--resume", action="store_true",
                     help="continue from the results directory's checkpoint (the same case; "
                          "time.end may be larger)")
    run.add_argument("--max-wall", type=float, default=0.0, metavar="SECONDS",
                     help="stop cleanly (results and checkpoint kept) past this wall time")
    resume = sub.add_parser("resume", help="continue a run from its results directory's "
                                           "checkpoint (its case.toml)")
    resume.add_argument("results", help="results directory")
    resume.add_argument("--set", action="append", default=[], metavar="time.end=VALUE",
                        help="extend the run (only time.end may change)")
    resume.add_argument("--quiet", action="store_true", help="no progress bar")
    resume.add_argument("--max-wall", type=float, default=0.0, metavar="SECONDS",
                        help="stop cleanly past this wall time")
    plot = sub.add_parser("plot", help="redraw the figures of a results directory")
    plot.add_argument("results")
    study = sub.add_parser("study", help="run a parameter study (fsi.app.study)")
    study.add_argument("study", help="study file (TOML: base, mode, [vary], [set])")
    study.add_argument("-o", "--output", required=True, help="study results directory")
    study.add_argument("--jobs", type=int, default=None,
                       help="cases run at a time (default: the number of CPUs)")
    study.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run the cases on this Dask distributed scheduler (the "
                            "results directory must be on a file system the workers see)")
    study.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                       help="override a key in every case (repeatable)")
    study.add_argument("--force", action="store_true",
                       help="start afresh in a directory holding another (or this) study")
    study.add_argument("--quiet", action="store_true", help="no progress lines")
    anim = sub.add_parser("animate", help="animate the fields of a run (or of each case "
                                          "of a study)")
    anim.add_argument("results", help="results directory (or study directory)")
    anim.add_argument("-o", "--output", default=None, metavar="FILE.mp4|FILE.gif",
                      help="output file (default DIR/animation.mp4)")
    anim.add_argument("--field", default="pressure", help="pressure | speed")
    anim.add_argument("--full", action="store_true",
                      help="the whole channel window (default: zoom on the particles)")
    anim.add_argument("--fps", type=float, default=5.0, help="frames per second")
    return ap


def study_main(args: argparse.Namespace) -> int:
    """``fsi study``: 0 all cases done, 1 some failed or stopped, 2 bad input."""
    from fsi.app.study import run_study
    from fsi.config.case import CaseError

    try:
        rows = run_study(args.study, args.output, jobs=args.jobs, scheduler=args.scheduler,
                         overrides=args.set, force=args.force, progress=not args.quiet)
    except CaseError as err:
        print(f"fsi: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"fsi: study interrupted; the same command resumes it ({args.output})",
              file=sys.stderr)
        return 1
    bad = [r for r in rows if r["status"] != "done"]
    for r in bad:
        print(f"fsi: case {r['case']} {r['status']}: {r['message']}", file=sys.stderr)
    print(f"results: {args.output} ({len(rows) - len(bad)} of {len(rows)} cases done)")
    return 1 if bad else 0


def animate_main(args: argparse.Namespace) -> int:
    """``fsi animate``: 0 written, 2 bad input (no fields, unknown field, bad output)."""
    from fsi.io.animate import AnimateError, animate_dir

    try:
        for f in animate_dir(args.results, args.output, field=args.field, full=args.full,
                             fps=args.fps):
            print(f)
    except AnimateError as err:
        print(f"fsi: {err}", file=sys.stderr)
        return 2
    return 0


def jeffery_report(results: Path) -> str | None:
    """Half-turn time and angle error against Jeffery, when the case is Jeffery's."""
    from fsi.io import plots
    from fsi.io.output import read_timeseries

    case = tomllib.loads((results / "case.toml").read_text())
    ref = plots.jeffery_reference(case)
    if ref is None:
        return None
    ts = read_timeseries(results / "timeseries.csv")
    t = ts["time"]
    got, exact, dev = plots.jeffery_comparison(t, ts["angle"], *ref)
    if np.isnan(got):
        return (f"Jeffery: the particle has not turned by pi yet (t_end = {t.max():g} s, "
                f"half period {exact:.4g} s); max angle deviation {dev:.3f} deg")
    return (f"Jeffery: half-turn time {got:.5g} s vs pi (r + 1/r)/shear rate = {exact:.5g} s: "
            f"error {100 * (got - exact) / exact:+.3f} %; max angle deviation {dev:.3f} deg")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "study":
        return study_main(args)
    if args.command == "animate":
        return animate_main(args)
    if args.command == "resume":
        return run_main(args)
    if args.command == "plot":
        from fsi.io import plots

        d = Path(args.results)
        if not (d / "timeseries.csv").is_file():
            print(f"fsi: {d}: not a results directory (no timeseries.csv)", file=sys.stderr)
            return 2
        from fsi.io.output import read_timeseries

        if not read_timeseries(d / "timeseries.csv"):
            print(f"fsi: {d / 'timeseries.csv'}: no rows (the run wrote none): nothing to "
                  "draw", file=sys.stderr)
            return 2
        for f in plots.draw(d):
            print(f)
        return 0

    return run_main(args)


def _check_input(args: argparse.Namespace, source: Path, out: Path, resume: bool
                 ) -> str | None:
    """Why the run cannot start (None: it can): the case, the checkpoint to resume
    from, the results directory."""
    from fsi.config.case import CaseError, load

    try:
        case = load(source, args.set)
    except CaseError as err:
        return str(err)
    if resume:
        from fsi.app.runner import resumable
        from fsi.simulation.checkpoint import CheckpointError

        try:
            resumable(case, out)
        except CheckpointError as err:
            return str(err)
    else:
        try:
            busy = out.is_dir() and any(out.iterdir())
        except OSError:
            busy = False
        if busy and not args.force:
            return (f"{out}: results directory is not empty (use --force to overwrite, "
                    "--resume to continue)")
    return writable_dir(out)


def writable_dir(out: Path) -> str | None:
    """Why ``out`` cannot be a results directory (None: it can): made if missing, and a
    file written and removed in it, before any work starts."""
    try:
        if out.exists() and not out.is_dir():
            return f"{out}: exists and is not a directory"
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".fsi-write-test"
        probe.write_text("ok")
        probe.unlink()
    except OSError as err:
        return f"{out}: cannot be used as a results directory: {err.strerror or err}"
    return None


def run_main(args: argparse.Namespace) -> int:
    """``fsi run`` and ``fsi resume``: 0 done, 1 stopped early, 2 bad input."""
    from mpi4py import MPI

    from fsi.app.runner import run_case, say

    comm = MPI.COMM_WORLD
    resume = args.command == "resume" or args.resume
    out = Path(args.results if args.command == "resume" else args.output)
    source = out / "case.toml" if args.command == "resume" else Path(args.case)
    # rank 0 checks the input and the results directory, the others learn its verdict
    # (each rank probing the directory itself would race with the others)
    error = None
    if comm.rank == 0:
        try:
            error = _check_input(args, source, out, resume)
        except Exception as err:  # rank 0 must reach the broadcast whatever happens
            error = f"{source}: {type(err).__name__}: {err}"
    error = comm.bcast(error, root=0)
    if error is not None:
        if comm.rank == 0:
            print(f"fsi: {error}", file=sys.stderr)
        return 2
    from fsi.config.case import load

    case = load(source, args.set)
    comm = MPI.COMM_WORLD
    summary = run_case(case, out, comm, progress=False if args.quiet else None,
                       resume=resume, max_wall=args.max_wall)
    t = summary.timings
    total = sum(t.values())
    retaken = f" ({summary.retaken} retaken shorter)" if summary.retaken else ""
    say(comm, f"{summary.steps} steps{retaken} to t = {summary.time:g} s in "
              f"{summary.wall:.1f} s wall; "
              + ", ".join(f"{k} {100 * v / total:.0f}%" for k, v in t.items()))
    if comm.rank == 0:
        report = jeffery_report(out)
        if report:
            print(report)
        print(f"results: {out}")
    return 1 if summary.stopped else 0


if __name__ == "__main__":
    sys.exit(main())
