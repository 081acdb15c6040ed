"""The conforming fluid mesh: gmsh builds a curved P2 triangle mesh around the current particle
boundaries once per step (paper §3.3), on rank 0, and hands it to dolfinx."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "remesh": "remesh",
    "Remesher": "remesh",
    "MeshSizes": "remesh",
    "MeshingError": "remesh",
}

__all__ = [
    "remesh",
    "Remesher",
    "MeshSizes",
    "MeshingError",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
