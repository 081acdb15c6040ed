"""Step cost against fluid dofs, ~5k to ~200k: the rigid ellipse of step_cost.py with
its fluid mesh sizes scaled, each phase per step, peak memory, and the fitted
exponents (cost ~ dofs^p), all in one run.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/cost_vs_dofs.py [--steps N]

Peak memory is the process's resident maximum so far (the sizes run smallest first,
so each row's is that size's). A benchmark, not a test: read the exponents and ratios.
"""

from __future__ import annotations

import argparse
import resource

import numpy as np
from step_cost import measure  # type: ignore[import-not-found]

SCALES = (2.0, 1.4, 1.0, 0.7, 0.5, 0.33)
PHASES = ("meshing", "mesh conversion", "assembly", "factorization", "solves", "transfer")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=5)
    args = ap.parse_args()
    rows = []
    print("| fluid dofs | step [ms] | " + " | ".join(f"{p} [ms]" for p in PHASES)
          + " | step / (factorisation + solve) | peak memory [MB] |")
    print("|---" * (len(PHASES) + 4) + "|")
    for s in SCALES:
        t = measure("rigid", args.steps, s)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        ratio = t["_wall"] / (t["factorization"] + t["_one_solve"])
        rows.append((t["_dofs"], t["_wall"], *(t.get(p, 0.0) for p in PHASES)))
        print(f"| {t['_dofs']} | {1e3 * t['_wall']:.0f} | "
              + " | ".join(f"{1e3 * t.get(p, 0.0):.1f}" for p in PHASES)
              + f" | {ratio:.2f} | {peak:.0f} |", flush=True)
    a = np.array(rows)
    x = np.log(a[:, 0])
    for j, name in enumerate(("step", *PHASES), start=1):
        if np.all(a[:, j] > 0):
            p = np.polyfit(x, np.log(a[:, j]), 1)[0]
            print(f"{name}: cost ~ dofs^{p:.2f}")


if __name__ == "__main__":
    main()
