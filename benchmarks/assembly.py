"""The mesh-bound work of one step against dolfinx's own throughput, on the mesh of
step_cost.py's rigid ellipse (21.7k fluid dofs; ``--scale 0.33``: 192k).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/assembly.py [--scale S]

Best of ``--repeat`` each, in ms, on one mesh: gmsh's meshing; dolfinx's
``create_mesh`` from gmsh's arrays (fsi's conversion), against
``dolfinx.io.gmsh.model_to_mesh``; the P2 geometry; the P2-P1 sparsity pattern;
the inversion check of the P2 geometry on every cell and on the curved ones; the
Stokes matrix assembled by dolfinx into its CSR matrix and through PETSc's
``MatSetValuesLocal`` (the same values); the boundary conditions' elimination; the
factorisation. The last line: what dolfinx
needs beyond the floor (``create_mesh`` + sparsity + CSR assembly) over the floor
(meshing + factorisation), the least step / floor while dolfinx builds each mesh.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mpi4py import MPI

import dolfinx
import dolfinx.fem.petsc
import dolfinx.io.gmsh
import gmsh
import numpy as np
from petsc4py import PETSc
from step_cost import CASE  # type: ignore[import-not-found]

from fsi.config import case as case_mod
from fsi.fluid.assembly import assemble_aij
from fsi.mesh import remesh
from fsi.runtime.linalg import mumps_lu
from fsi.simulation.simulation import Simulation


def best(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """The least wall time of ``repeat`` calls (ms), and the last call's result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    comm = MPI.COMM_WORLD
    assert comm.size == 1, "a serial benchmark"
    r = args.repeat
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "case.toml"
        f.write_text(CASE.replace("MODEL", "rigid").replace("DENSITY", "1300.0"))
        sizes = [f"mesh.size_near={0.00012 * args.scale!r}",
                 f"mesh.size_far={0.0009 * args.scale!r}"]
        sim = Simulation(case_mod.load(f, sizes), comm)
    try:
        loops = sim.loops()
        x0, x1 = sim.domain.window(sim.particles)
        h = 0.5 * sim.case.channel.height
        rm = sim.remesher
        t: dict[str, float] = {}
        with remesh.gmsh_options(remesh.FLUID_OPTIONS):
            t["meshing (gmsh)"], _ = best(
                lambda: (rm._model(x0, x1, h, loops), gmsh.model.remove()), r)
            rm._model(x0, x1, h, loops)
            t["create_mesh"], mesh1 = best(rm._to_dolfinx, r)
            # model_to_mesh needs a physical group (fsi's conversion does not)
            gmsh.model.addPhysicalGroup(2, [tag for _, tag in gmsh.model.getEntities(2)])
            t["dolfinx.io.gmsh.model_to_mesh"], _ = best(
                lambda: dolfinx.io.gmsh.model_to_mesh(gmsh.model, comm, 0, gdim=2), r)
            gmsh.model.remove()
        t["P2 geometry"], mesh = best(lambda: dolfinx.fem.interpolate_geometry(mesh1, rm._cmap),
                                      r)
        moved = remesh.curve_interface(mesh, loops)
        t["inversion check, every cell"], _ = best(lambda: remesh.min_jacobian_ratio(mesh), r)
        curved = remesh.cells_with(mesh, moved)
        t["inversion check, curved cells (fsi)"], _ = best(
            lambda: remesh.min_jacobian_ratio(mesh, curved), r)
        fluid = sim.fluid
        W = dolfinx.fem.functionspace(mesh, fluid.element)
        mu = dolfinx.fem.Constant(mesh, dolfinx.default_scalar_type(17.0))
        form = dolfinx.fem.create_form(fluid.compiled, [W, W], mesh, {}, {}, {fluid.mu: mu})
        t["sparsity"], csr = best(lambda: dolfinx.fem.create_matrix(form), r)

        def into_csr() -> None:
            csr.set_value(0.0)
            dolfinx.fem.assemble_matrix(csr, form)

        t["CSR assembly"], _ = best(into_csr, r)
        A = dolfinx.fem.petsc.create_matrix(form)

        def into_petsc() -> None:
            A.zeroEntries()
            dolfinx.fem.petsc.assemble_matrix(A, form)
            A.assemble()

        t["PETSc assembly"], _ = best(into_petsc, r)
        t["sparsity + CSR assembly + wrap (fsi)"], K = best(
            lambda: assemble_aij(form, comm), r)
        same = np.array_equal(K.getValuesCSR()[2], A.getValuesCSR()[2])
        rows = np.arange(0, A.getSize()[0], 20, dtype=PETSc.IntType)  # ~5 % Dirichlet rows

        def eliminate() -> PETSc.Mat:
            Kbc = A.duplicate(copy=True)
            Kbc.zeroRowsColumns(rows, 1.0)
            return Kbc

        t[f"BC elimination ({len(rows)} rows)"], Kbc = best(eliminate, r)
        t["factorization"], ksp = best(lambda: mumps_lu(comm, Kbc, fluid.prefix, "bench"), r)
        ksp.destroy()
        print(f"{W.dofmap.index_map.size_global} fluid dofs, "
              f"{mesh.topology.index_map(2).size_local} triangles (best of {r}, ms):")
        for k, v in t.items():
            print(f"  {k:38s} {v:8.2f}")
        print(f"  PETSc / CSR assembly {t['PETSc assembly'] / t['CSR assembly']:.2f}; "
              f"same values: {same}")
        extra = t["create_mesh"] + t["sparsity"] + t["CSR assembly"]
        floor = t["meshing (gmsh)"] + t["factorization"]
        print(f"(create_mesh + sparsity + CSR assembly) / (meshing + factorization) = "
              f"{extra / floor:.2f}")
        K.destroy()
        A.destroy()
        Kbc.destroy()
    finally:
        sim.close()


if __name__ == "__main__":
    main()
