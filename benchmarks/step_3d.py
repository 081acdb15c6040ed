"""One 3D step's work, by phase, on however many ranks it is run: the mesh around the
particles, the assembly, the factorisation (or the iterative solver's set-up), the
1 + 6N solves and the wrenches (:meth:`fsi.simulation.simulation3d.Simulation3D.free_velocities`,
what every step does once).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/step_3d.py [--set KEY=VALUE ...]
    OMP_NUM_THREADS=1 .venv/bin/mpirun -n 2 .venv/bin/python benchmarks/step_3d.py [...]

Runs ``--repeat`` steps (each a new mesh and factorisation) of the spheroid demo and
prints, from rank 0, the best step's wall time, its phases and the free angular
velocity, which must agree across rank counts to the solver's tolerance, and, for
the direct solver, how the factorisation splits into MUMPS's analysis (PETSc's
MatLUFactorSym, the ordering) and its numerical factorisation (MatLUFactorNum),
summed over the repeats. Compare
the lines of a serial and a two-rank run for the speed-up. A benchmark, not a test:
the machine is shared, so read the seconds as ratios of runs side by side.
"""

from __future__ import annotations

import argparse
import time

from mpi4py import MPI

from petsc4py import PETSc

from fsi.config import case as case_mod
from fsi.simulation.simulation3d import Simulation3D


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="demos/jeffery_3d/spheroid.toml")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    comm = MPI.COMM_WORLD
    case = case_mod.load(args.case, args.set)
    PETSc.Log.begin()
    best: tuple[float, dict[str, float]] | None = None
    for _ in range(args.repeat):
        sim = Simulation3D(case, comm)
        comm.barrier()
        t0 = time.perf_counter()
        try:
            v = sim.free_velocities()[0]
        finally:
            sim.close()
        wall = comm.allreduce(time.perf_counter() - t0, MPI.MAX)
        if best is None or wall < best[0]:
            best = (wall, dict(sim.timings.values))
    assert best is not None
    if comm.rank == 0:
        phases = ", ".join(f"{k} {t:.2f}" for k, t in best[1].items())
        print(f"{comm.size} rank(s), {sim.solver.active}, {sim.dofs} dofs: step "
              f"{best[0]:.2f} s ({phases}); omega {v[3:]}", flush=True)
    lu = {name: comm.allreduce(PETSc.Log.Event(name).getPerfInfo()["time"], MPI.MAX)
          for name in ("MatLUFactorSym", "MatLUFactorNum")}
    if comm.rank == 0 and any(lu.values()):
        print(f"  over {args.repeat} repeat(s): analysis {lu['MatLUFactorSym']:.2f} s, "
              f"numerical factorisation {lu['MatLUFactorNum']:.2f} s", flush=True)


if __name__ == "__main__":
    main()
