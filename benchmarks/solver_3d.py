"""The 3D Stokes factorisation's choices, side by side on one mesh: MUMPS LU with its
automatic ordering (the default), LU with the approximate minimum fill ordering
(ICNTL(7) = 2), and the symmetric indefinite LDL^T (pc cholesky) with each.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/solver_3d.py
        [--case demos/jeffery_3d/spheroid.toml] [--set KEY=VALUE ...] [--repeat 2]

Prints, per choice: the factorisation's seconds (best of ``--repeat``), MUMPS's memory
for it (INFOG(22), MB) and the spheroid's free angular velocity, which must agree.
A benchmark, not a test: the machine is shared, so read the seconds as ratios.
"""

from __future__ import annotations

import argparse

from mpi4py import MPI

import numpy as np

from fsi.config import case as case_mod
from fsi.fluid.stokes3d import Stokes3D
from fsi.simulation.simulation3d import Simulation3D

CHOICES = {
    "LU, automatic ordering": {},
    "LU, AMF (icntl_7 2)": {"mat_mumps_icntl_7": 2},
    "LDL^T, automatic ordering": {"pc_type": "cholesky"},
    "LDL^T, AMF": {"pc_type": "cholesky", "mat_mumps_icntl_7": 2},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="demos/jeffery_3d/spheroid.toml")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    base = case_mod.load(args.case, args.set)
    print(f"{args.case} {args.set}")
    for name, opts in CHOICES.items():
        best, mem, w, dofs = np.inf, 0, np.zeros(3), 0
        for _ in range(args.repeat):
            sim = Simulation3D(base, MPI.COMM_WORLD)
            sim.solver.close()
            sim.solver = Stokes3D(MPI.COMM_WORLD, sim.flow, sim.timings,
                                  prefix="fsi_bench3d_", petsc_options=opts)
            try:
                v = sim.free_velocities()[0]
                assert sim.solver.ksp is not None
                mem = sim.solver.ksp.getPC().getFactorMatrix().getMumpsInfog(22)
            finally:
                sim.close()
            best = min(best, sim.timings.values["factorization"])
            w, dofs = v[3:], sim.dofs
        print(f"{name:28s} {dofs:8d} dofs  factorisation {best:7.2f} s  {mem:6d} MB  "
              f"omega {w}", flush=True)


if __name__ == "__main__":
    main()
