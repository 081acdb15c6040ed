"""A dolfinx field as a pyvista grid: the quadratic cells of a P2 function space with the
vector field and P1 scalars on its points (for the results' .vtu files and for
:meth:`fsi.simulation.simulation.Simulation.fields`)."""

from __future__ import annotations

from typing import Any

import dolfinx
import numpy as np


def quadratic_grid(vec: dolfinx.fem.Function, scalars: dict[str, dolfinx.fem.Function],
                   vec_name: str) -> Any:
    """This rank's cells as a quadratic ``pyvista.UnstructuredGrid``: a P2 vector field
    plus P1 scalars (a P1 field is linear along each edge: midside values are vertex
    averages)."""
    import basix
    import dolfinx.plot
    import pyvista as pv

    V = vec.function_space
    topo, cells, x = dolfinx.plot.vtk_mesh(V)  # type: ignore[arg-type]  # singledispatch overload
    grid = pv.UnstructuredGrid(topo, cells, x)
    gdim = V.mesh.geometry.dim
    tdim = V.mesh.topology.dim
    values = np.zeros((x.shape[0], 3))
    values[:, :gdim] = vec.x.array.reshape(-1, gdim)[: x.shape[0]]
    grid.point_data[vec_name] = values
    n_cells = V.mesh.topology.index_map(tdim).size_local
    vdofs = V.dofmap.list[:n_cells]
    # basix's edges (triangle: (1, 2), (0, 2), (0, 1)), whose midside dofs follow the
    # vertices' in the P2 dofmap
    edges = basix.topology(basix.CellType.triangle if tdim == 2
                           else basix.CellType.tetrahedron)[1]
    nv = tdim + 1
    for name, f in scalars.items():
        pd = f.function_space.dofmap.list[:n_cells]
        pv_ = f.x.array[pd]  # (cells, vertices) vertex values
        out = np.zeros(x.shape[0])
        out[vdofs[:, :nv].ravel()] = pv_.ravel()
        for e, (a, b) in enumerate(edges):
            out[vdofs[:, nv + e]] = 0.5 * (pv_[:, a] + pv_[:, b])
        grid.point_data[name] = out
    return grid
