"""The soft fibre (demos/flexible_fibre/bending.toml) to t = 20 s with this code and with
an earlier commit (default fa15336, the code the speed-up is measured against), one after the
other in one run; the same .venv, the earlier code and its own bending.toml from a
temporary git worktree (the case file's settings are part of what is compared).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/fibre_speed.py [--commit C] [--end 20]
        [--equal-dt 0.05]

Prints each run's wall time, steps, mean coupling iterations and the fibre's end-to-end
vector at the end, then the ratios: against this code's case file, and against this
code at the earlier case file's dt (the same time step: the same accuracy).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASE = Path("demos") / "flexible_fibre" / "bending.toml"


def run(code: Path, end: float, out: Path, sets: tuple[str, ...] = ()) -> float:
    """Wall seconds of ``fsi run`` of ``code``'s case file to ``end`` with the fsi package
    in ``code`` (and the ``--set`` overrides)."""
    env = dict(os.environ, PYTHONPATH=str(code), OMP_NUM_THREADS="1")
    # the command-line module of that code's layout (subpackages, or the earlier flat one)
    cli = "fsi.app.cli" if (code / "fsi" / "app" / "cli.py").exists() else "fsi.cli"
    cmd = [sys.executable, "-m", cli, "run", str(code / CASE), "-o", str(out), "--quiet",
           "--set", f"time.end={end!r}", "--set", "output.fields=false",
           "--set", "output.figures=false"]
    for x in sets:
        cmd += ["--set", x]
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, cwd=code, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def summary(out: Path) -> str:
    from fsi.io.timeseries import read_timeseries

    ts = read_timeseries(out / "timeseries.csv")
    e2e = [ts[c][-1] for c in ts if c.startswith("end_to_end")]
    text = f"t = {ts['time'][-1]:g} s, {len(ts['time']) - 1} rows"
    coupling = out / "coupling.csv"
    if coupling.exists():
        it = np.genfromtxt(coupling, delimiter=",", names=True)["iterations"]
        text += f", {np.mean(it):.2f} coupling iterations a step ({len(it)} steps)"
    return text + ", end-to-end " + ", ".join(f"{v:.6e}" for v in e2e)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--commit", default="fa15336")
    ap.add_argument("--end", type=float, default=20.0)
    ap.add_argument("--equal-dt", type=float, default=0.05,
                    help="also this code at the earlier case file's dt (0: skip)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old),
                        args.commit], check=True, capture_output=True)
        try:
            walls = {}
            runs: list[tuple[str, Path, tuple[str, ...]]] = [
                (f"commit {args.commit}", old, ()), ("this code", ROOT, ())]
            if args.equal_dt > 0:
                runs.append((f"this code at dt {args.equal_dt:g} s", ROOT,
                             (f"time.dt={args.equal_dt!r}",)))
            for label, code, sets in runs:
                out = Path(tmp) / label.replace(" ", "_")
                walls[label] = run(code, args.end, out, sets)
                print(f"{label}: {walls[label]:.1f} s wall; {summary(out)}", flush=True)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(old)], check=False, capture_output=True)
    a, *rest = walls.values()
    print(f"wall time: commit {args.commit} / this code = {a / rest[0]:.2f}")
    if len(rest) > 1:
        print(f"wall time: commit {args.commit} / this code at dt {args.equal_dt:g} s "
              f"(the same dt: equal accuracy) = {a / rest[1]:.2f}")


if __name__ == "__main__":
    main()
