"""Two cases side by side against one alone: ``fsi study --jobs 2`` of two copies of a
case (they differ only in a key that changes nothing: ``output.progress``) against
``fsi run`` of one, each timed from the command line, in turn, ``--repeat`` times.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/study_jobs.py [--case C] [--repeat N]

The last line: best study wall time / best single-case wall time (1 if the two cases
run truly side by side on two cores).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True,
                   env=dict(os.environ, OMP_NUM_THREADS="1"))
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="demos/shape/case.toml")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    case = Path(args.case).resolve()
    with tempfile.TemporaryDirectory() as tmp:
        study = Path(tmp) / "study.toml"
        study.write_text(f'base = "{case}"\nmode = "product"\n[vary]\n'
                         '"output.progress" = [false, true]\n')
        one, two = [], []
        for k in range(args.repeat):
            one.append(timed([str(BIN / "fsi"), "run", str(case), "-o",
                              f"{tmp}/one{k}", "--quiet"]))
            two.append(timed([str(BIN / "fsi"), "study", str(study), "-o",
                              f"{tmp}/two{k}", "--jobs", "2"]))
    print(f"one case alone: {', '.join(f'{t:.1f}' for t in one)} s; two cases with "
          f"--jobs 2: {', '.join(f'{t:.1f}' for t in two)} s")
    print(f"ratio {min(two) / min(one):.2f}")


if __name__ == "__main__":
    main()
