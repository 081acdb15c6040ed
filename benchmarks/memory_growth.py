"""Resident memory over a long rigid run: the growth ratio after the first 100 steps.

    .venv/bin/python benchmarks/memory_growth.py [--steps 10000]

Runs the coarse unbounded Jeffery case (demos/jeffery/coarse.toml, rigid) with a
small time step through the ordinary runner (mesh, Stokes, output rows and a
checkpoint as a user's run has them; fields off), samples the resident set size
(VmRSS) every 100 steps, and prints the samples and, as its last line, the ratio
RSS(last) / RSS(step 100). The reliability issue asks for under 1.05 over 10,000 steps.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from mpi4py import MPI

from fsi.app.runner import run_case
from fsi.config import case as case_mod

ROOT = Path(__file__).parents[1]


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return float(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10_000)
    args = ap.parse_args()
    dt = 0.01
    case = case_mod.load(ROOT / "demos" / "jeffery" / "coarse.toml", [
        f"time.dt={dt}", f"time.end={args.steps * dt!r}", "output.fields=false",
        "output.figures=false", "output.progress=false", "mesh.size_near=0.001",
        "mesh.size_far=0.03"])
    samples: list[tuple[int, float]] = []

    import fsi.app.runner as runner_mod

    original = runner_mod.Simulation.advance

    def advance(self, loads):  # type: ignore[no-untyped-def]
        original(self, loads)
        if self.step_index % 100 == 0:
            samples.append((self.step_index, rss_mb()))
            if self.step_index % 1000 == 0:
                print(f"step {self.step_index}: RSS {samples[-1][1]:.1f} MB", flush=True)

    runner_mod.Simulation.advance = advance  # type: ignore[method-assign]
    with tempfile.TemporaryDirectory() as tmp:
        summary = run_case(case, Path(tmp) / "run", MPI.COMM_WORLD, progress=False)
    print(f"{summary.steps} steps in {summary.wall:.0f} s; stopped: {summary.stopped}")
    first = next(m for s, m in samples if s >= 100)
    last = samples[-1][1]
    print("RSS [MB] every 1000 steps:", [round(m, 1) for s, m in samples if s % 1000 == 0])
    print(f"memory growth ratio after step 100: {last / first:.4f}")


if __name__ == "__main__":
    main()
