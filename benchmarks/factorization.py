"""MUMPS options for the Stokes factorisation, measured side by side on one matrix.

The eliminated P2-P1 Stokes matrix of a case's first mesh (default: the coarse Jeffery
demo, ~21k dofs) is factorised (analysis + numeric, as every remeshed step does) with
LU and with symmetric-indefinite LDL^T (PETSc ``cholesky`` on MUMPS: SYM = 2), each
with the orderings MUMPS offers here (ICNTL(7)), and with block low-rank compression
(ICNTL(35), CNTL(7) the tolerance). Prints per option set: the best of ``--repeat``
factorisation times, its ratio to the default (LU, MUMPS's automatic ordering) measured
in the same run, the largest relative difference of the solution to the default's,
and MUMPS's factor size (INFOG(29), entries) and peak memory (INFOG(21), MB).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/factorization.py [case.toml] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from mpi4py import MPI

import numpy as np
from petsc4py import PETSc

from fsi.config import case as case_mod
from fsi.simulation.simulation import Simulation

ORDERINGS = {0: "AMD", 2: "AMF", 3: "SCOTCH", 4: "PORD", 5: "METIS", 6: "QAMD", 7: "auto"}


def factorise(K: PETSc.Mat, b: PETSc.Vec, options: dict[str, str | int | float],
              repeat: int) -> tuple[float, np.ndarray, int, int] | str:
    """(best time, solution, factor entries, peak MB) or the failure's message."""
    best = np.inf
    x = K.createVecRight()
    opts = PETSc.Options()
    prefix = "bench_fact_"
    options = {"pc_factor_mat_solver_type": "mumps", **options}
    for k, v in options.items():
        opts[prefix + k] = v
    try:
        for _ in range(repeat):
            ksp = PETSc.KSP().create(K.getComm())
            ksp.setOptionsPrefix(prefix)
            ksp.setOperators(K)
            ksp.setType("preonly")
            ksp.setFromOptions()
            t0 = time.perf_counter()
            ksp.setUp()
            best = min(best, time.perf_counter() - t0)
            F = ksp.getPC().getFactorMatrix()
            if F.getMumpsInfog(1) < 0:
                return f"INFOG(1) = {F.getMumpsInfog(1)}"
            ksp.solve(b, x)
            if not ksp.is_converged:
                return f"KSP reason {ksp.getConvergedReason()}"
            size, peak = F.getMumpsInfog(29), F.getMumpsInfog(21)
            ksp.destroy()
        return best, x.array.copy(), int(size), int(peak)
    finally:
        for k in options:
            opts.delValue(prefix + k)
        x.destroy()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("case", nargs="?",
                    default=str(Path(__file__).parents[1] / "demos/jeffery/coarse.toml"))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    case = case_mod.load(Path(args.case), ["output.fields=false", "output.figures=false"])
    sim = Simulation(case, MPI.COMM_WORLD)
    try:
        sim.prepare()
        K = sim.fluid.K_bc  # with the Dirichlet rows and columns eliminated
        b = K.createVecLeft()
        # the right-hand side of the particle held still in the moving walls' flow
        col = np.zeros(b.getLocalSize())
        sim.fluid._rhs([None] * len(sim.particles), True, col)
        b.array[:] = col
        n = K.getSize()[0]
        print(f"matrix: {n} dofs, {K.getInfo()['nz_used']:.0f} nonzeros; "
              f"symmetric to {_asymmetry(K):.1e}")
        sets: list[tuple[str, dict[str, str | int | float]]] = []
        for kind in ("lu", "cholesky"):
            for icntl, name in ORDERINGS.items():
                sets.append((f"{'LU' if kind == 'lu' else 'LDLT'} {name}",
                             {"pc_type": kind, "mat_mumps_icntl_7": icntl}))
        for kind in ("lu", "cholesky"):
            for tol in (1e-12, 1e-10):
                sets.append((f"{'LU' if kind == 'lu' else 'LDLT'} auto BLR {tol:g}",
                             {"pc_type": kind, "mat_mumps_icntl_35": 2,
                              "mat_mumps_cntl_7": tol}))
        factorise(K, b, {"pc_type": "lu"}, 1)  # warm-up
        ref = factorise(K, b, {"pc_type": "lu"}, args.repeat)
        assert not isinstance(ref, str)
        t_ref, x_ref = ref[0], ref[1]
        scale = np.abs(x_ref).max()
        print(f"{'options':24s} {'time [s]':>9s} {'/ LU auto':>9s} {'solution diff':>13s} "
              f"{'factor entries':>14s} {'peak MB':>8s}")
        for name, opts in sets:
            got = factorise(K, b, opts, args.repeat)
            if isinstance(got, str):
                print(f"{name:24s} failed: {got}")
                continue
            t, x, size, peak = got
            diff = np.abs(x - x_ref).max() / scale
            print(f"{name:24s} {t:9.4f} {t / t_ref:9.3f} {diff:13.1e} {size:14d} {peak:8d}",
                  flush=True)
    finally:
        sim.close()


def _asymmetry(K: PETSc.Mat) -> float:
    Kt = K.duplicate(copy=True)
    Kt.transpose()
    Kt.axpy(-1.0, K)
    out = Kt.norm(PETSc.NormType.INFINITY) / K.norm(PETSc.NormType.INFINITY)
    Kt.destroy()
    return float(out)


if __name__ == "__main__":
    main()
