"""The conforming fluid mesh: gmsh builds a curved P2 triangle mesh around the current particle
boundaries once per step (paper §3.3), or in 3D a curved P2 tetrahedral mesh of a box around
the particles, on rank 0, and hands it to dolfinx."""

from fsi.lazy import exports

# public name -> the module of this package that defines it (a module names itself)
_HOME = {
    "box": "box",
    "Box": "box",
    "BoxMesher": "box",
    "Placed": "box",
    "remesh": "remesh",
    "Remesher": "remesh",
    "MeshSizes": "remesh",
    "MeshingError": "remesh",
    "grid": "grid",
    "quadratic_grid": "grid",
}

__all__, __getattr__, __dir__ = exports(__name__, _HOME)
