"""One step's phases at ~192k fluid dofs (step_cost.py's rigid ellipse, mesh sizes x 0.33),
on however many ranks it is started with: run it serial and under mpirun -n 2 and
compare.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/mpi_step_cost.py [--strips 2]
    OMP_NUM_THREADS=1 .venv/bin/mpirun -n 2 .venv/bin/python \
        benchmarks/mpi_step_cost.py [--strips 2]

The last lines give the step against its floor and split the factorisation into
MUMPS's analysis (ordering and symbolic factorisation) and its numerical
factorisation (PETSc's log events, per step).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mpi4py import MPI

from petsc4py import PETSc
from step_cost import measure  # type: ignore[import-not-found]

PHASES = ("meshing", "mesh conversion", "assembly", "factorization", "solves", "transfer")
EVENTS = {"analysis": ("MatCholFctrSym", "MatLUFactorSym"),
          "numerical factorisation": ("MatCholFctrNum", "MatLUFactorNum")}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--scale", type=float, default=0.33)
    ap.add_argument("--strips", type=int, default=1, help="mesh.strips")
    ap.add_argument("--json", type=Path, help="also write the phases [s] here "
                    "(benchmarks/scaling_model.py reads them)")
    args = ap.parse_args()
    comm = MPI.COMM_WORLD
    PETSc.Log.begin()
    t = measure("rigid", args.steps, args.scale, args.strips)
    # the events count the warm-up step's factorisation too: steps + 1 of them
    lu = {k: comm.allreduce(sum(PETSc.Log.Event(e).getPerfInfo()["time"] for e in names),
                            MPI.MAX) / (args.steps + 1) for k, names in EVENTS.items()}
    if comm.rank == 0:
        print(f"ranks {comm.size}, strips {args.strips}, {t['_dofs']} fluid dofs: step "
              f"{1e3 * t['_wall']:.0f} ms; "
              + ", ".join(f"{k} {1e3 * t.get(k, 0.0):.0f} ms" for k in PHASES), flush=True)
        floor = t["meshing"] + t["factorization"] + t["_one_solve"]
        print(f"  step / (meshing + factorization + one solve) = {t['_wall'] / floor:.2f}",
              flush=True)
        print("  per factorisation: " + ", ".join(f"{k} {1e3 * v:.0f} ms"
                                                  for k, v in lu.items()), flush=True)
        if args.json is not None:
            phases = {k: t.get(k, 0.0) for k in PHASES}
            phases["other"] = t["_wall"] - sum(phases.values())
            args.json.write_text(json.dumps({
                "ranks": comm.size, "strips": args.strips, "dofs": t["_dofs"],
                "step": t["_wall"], "phases": phases, "events": lu}, indent=1))


if __name__ == "__main__":
    main()
