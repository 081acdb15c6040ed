"""Command line: ``fsi run CASE.toml -o DIR [--set k=v ...]`` and ``fsi plot DIR``.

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
    plot = sub.add_parser("plot", help="redraw the figures of a results directory")
    plot.add_argument("results")
    return ap


def jeffery_report(results: Path) -> str | None:
    """Half-turn time and angle error against Jeffery, when the case is Jeffery's."""
    from fsi import plots
    from fsi.output import read_timeseries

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
    if args.command == "plot":
        from fsi import plots

        d = Path(args.results)
        if not (d / "timeseries.csv").is_file():
            print(f"fsi: {d}: not a results directory (no timeseries.csv)", file=sys.stderr)
            return 2
        for f in plots.draw(d):
            print(f)
        return 0

    from fsi.case import CaseError, load

    try:
        case = load(args.case, args.set)
    except CaseError as err:
        print(f"fsi: {err}", file=sys.stderr)
        return 2
    out = Path(args.output)
    if out.exists() and any(out.iterdir()) and not args.force:
        print(f"fsi: {out}: results directory is not empty (use --force to overwrite)",
              file=sys.stderr)
        return 2

    from mpi4py import MPI

    from fsi.runner import run_case, say

    comm = MPI.COMM_WORLD
    summary = run_case(case, out, comm, progress=False if args.quiet else None)
    t = summary.timings
    total = sum(t.values())
    say(comm, f"{summary.steps} steps to t = {summary.time:g} s in {summary.wall:.1f} s wall; "
              + ", ".join(f"{k} {100 * v / total:.0f}%" for k, v in t.items()))
    if comm.rank == 0:
        report = jeffery_report(out)
        if report:
            print(report)
        print(f"results: {out}")
    return 1 if summary.stopped else 0


if __name__ == "__main__":
    sys.exit(main())
