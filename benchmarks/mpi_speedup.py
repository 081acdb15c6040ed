"""Two ranks against one on the whole step, measured in alternating pairs (the machine
is shared, so one pair is not enough): ``mpi_step_cost.py`` serial, then under
``mpirun -n 2``, ``--pairs`` times, each pair's ratio and their median.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/mpi_speedup.py [--pairs 3] [--strips 2]
        [--scale 0.33]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).parent
BIN = Path(sys.executable).parent


def step(ranks: int, args: argparse.Namespace, out: Path) -> dict:
    cmd = [sys.executable, str(HERE / "mpi_step_cost.py"), "--strips", str(args.strips),
           "--scale", str(args.scale), "--steps", str(args.steps), "--json", str(out)]
    if ranks > 1:
        mpirun = shutil.which("mpirun", path=str(BIN)) or "mpirun"
        cmd = [mpirun, "-n", str(ranks), *cmd]
    subprocess.run(cmd, check=True, capture_output=True,
                   env=dict(os.environ, OMP_NUM_THREADS="1"))
    return json.loads(out.read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--strips", type=int, default=2)
    ap.add_argument("--scale", type=float, default=0.33)
    ap.add_argument("--steps", type=int, default=3)
    args = ap.parse_args()
    ratios = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.pairs):
            one = step(1, args, Path(tmp) / f"one{k}.json")
            two = step(2, args, Path(tmp) / f"two{k}.json")
            ratios.append(one["step"] / two["step"])
            print(f"pair {k}: {one['dofs']} dofs, strips {args.strips}: 1 rank "
                  f"{1e3 * one['step']:.0f} ms, 2 ranks {1e3 * two['step']:.0f} ms, "
                  f"{ratios[-1]:.2f} x", flush=True)
    ratios.sort()
    print(f"median {ratios[len(ratios) // 2]:.2f} x (of {', '.join(f'{r:.2f}' for r in ratios)})")


if __name__ == "__main__":
    main()
