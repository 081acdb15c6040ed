"""Time order of the motion split on the flexible fibres.

1. demos/flexible_fibre/bending.toml (the neo-Hookean fibre, E = 370 Pa, motion split) to
   ``--end`` (5 s) per dt: the angle there, its successive differences and orders.
2. The paper's fibre (tests/test_fibre.py's PAPER: E = 3.7 Pa, density 1300) to
   t = 0.25 s per dt: its force and torque imbalance at t + dt on a mesh rebuilt at the
   solid's configuration (the fluid's force at the solid's interface velocity against
   m a; scale the held-still force, torque x L/2), which a force-free body makes zero
   up to the time error.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/fibre_time_order.py
[--dts 0.2 0.1 0.05] [--paper-dts 0.05 0.025 0.0125] [--tolerance 1e-6] [--set KEY=VALUE ...]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from mpi4py import MPI

import numpy as np

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_fibre import PAPER  # noqa: E402

from fsi.app.runner import run_case  # noqa: E402
from fsi.config import case as case_mod  # noqa: E402
from fsi.geometry.kinematics import wrench  # noqa: E402
from fsi.io.output import read_timeseries  # noqa: E402
from fsi.simulation.simulation import Simulation  # noqa: E402

from conftest import load_case  # noqa: E402


def orders(values: list[float]) -> str:
    d = np.diff(values)
    o = np.log2(np.abs(d[:-1] / d[1:])) if len(d) > 1 else np.array([])
    return ("differences " + " ".join(f"{x:.3e}" for x in d) + "  observed orders "
            + " ".join(f"{x:.2f}" for x in o))


def bending_angle(dt: float, end: float, tolerance: float, since: float,
                  sets: list[str]) -> tuple[float, float]:
    """(the angle at ``end``, its change from ``since``)."""
    case = case_mod.load(ROOT / "demos" / "flexible_fibre" / "bending.toml", [
        f"time.dt={dt}", f"time.end={end}", f"coupling.tolerance={tolerance}",
        "output.every=0", "output.figures=false", *sets])
    with tempfile.TemporaryDirectory() as d:
        summary = run_case(case, Path(d), MPI.COMM_WORLD, progress=False)
        if summary.stopped is not None:
            raise SystemExit(f"bending dt {dt}: {summary.stopped}")
        ts = read_timeseries(Path(d) / "timeseries.csv")
        k = int(np.argmin(np.abs(ts["time"] - since)))
        return float(ts["angle"][-1]), float(ts["angle"][-1] - ts["angle"][k])


def paper_imbalance(dt: float, end: float, tolerance: float) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as d:
        case = load_case(Path(d), PAPER, [f"time.dt={dt}",
                                          f"coupling.tolerance={tolerance}"])
        sim = Simulation(case, MPI.COMM_WORLD)
        try:
            for _ in range(round(end / dt)):
                sim.advance(sim.prepare())
            p = sim.particles[0]
            held = wrench(sim.last_coupling.background[0], sim.loops_now[0], p.center)
            scale = np.abs(held[:2]).max()
            fresh = wrench(sim.prepare().forces[0], p.loop_points(), p.center)
            ma = np.array([p.mass * p.a[0], p.mass * p.a[1], p.inertia * p.a[2]])
            return (float(np.linalg.norm(fresh[:2] - ma[:2]) / scale),
                    float(abs(fresh[2] - ma[2]) / (0.5 * p.shape.length * scale)))
        finally:
            sim.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dts", type=float, nargs="*", default=[0.2, 0.1, 0.05])
    ap.add_argument("--end", type=float, default=5.0)
    ap.add_argument("--since", type=float, default=1.0)
    ap.add_argument("--paper-dts", type=float, nargs="*", default=[0.05, 0.025, 0.0125])
    ap.add_argument("--paper-end", type=float, default=0.25)
    ap.add_argument("--tolerance", type=float, default=1e-6)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an override of bending.toml (repeatable)")
    args = ap.parse_args()
    if args.dts:
        got = [bending_angle(dt, args.end, args.tolerance, args.since, args.set)
               for dt in args.dts]
        for what, col in ((f"angle at {args.end:g} s", 0),
                          (f"angle change from {args.since:g} s", 1)):
            th = [g[col] for g in got]
            print(f"bending fibre: {what}", " ".join(f"{a:.7f}" for a in th))
            print("bending fibre:  ", orders(th), flush=True)
    if args.paper_dts:
        got = [paper_imbalance(dt, args.paper_end, args.tolerance) for dt in args.paper_dts]
        print(f"paper fibre at {args.paper_end:g} s: force imbalance",
              " ".join(f"{g[0]:.3e}" for g in got), "torque imbalance",
              " ".join(f"{g[1]:.3e}" for g in got))
        for name, col in (("force", 0), ("torque", 1)):
            e = np.array([g[col] for g in got])
            print(f"paper fibre: {name} imbalance ratios per halving",
                  " ".join(f"{r:.2f}" for r in e[:-1] / e[1:]), flush=True)


if __name__ == "__main__":
    main()
