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
    import dolfinx.plot
    import pyvista as pv

    V = vec.function_space
    topo, cells, x = dolfinx.plot.vtk_mesh(V)  # type: ignore[arg-type]  # singledispatch overload
    grid = pv.UnstructuredGrid(topo, cells, x)
    values = np.zeros((x.shape[0], 3))
    values[:, :2] = vec.x.array.reshape(-1, 2)[: x.shape[0]]
    grid.point_data[vec_name] = values
    n_cells = V.mesh.topology.index_map(2).size_local
    vdofs = V.dofmap.list[:n_cells]
    for name, f in scalars.items():
        pd = f.function_space.dofmap.list[:n_cells]
        pv_ = f.x.array[pd]  # (cells, 3) vertex values
        out = np.zeros(x.shape[0])
        out[vdofs[:, :3].ravel()] = pv_.ravel()
        # basix triangle: edge 0 = (1, 2), edge 1 = (0, 2), edge 2 = (0, 1)
        out[vdofs[:, 3]] = 0.5 * (pv_[:, 1] + pv_[:, 2])
        out[vdofs[:, 4]] = 0.5 * (pv_[:, 0] + pv_[:, 2])
        out[vdofs[:, 5]] = 0.5 * (pv_[:, 0] + pv_[:, 1])
        grid.point_data[name] = out
    return grid
