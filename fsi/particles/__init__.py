"""Particles as the coupler sees them: the protocols (rigid body, deformable), the rigid
particle and its implicit integrator, the deformable particle built on fsi.solid, the
catalogue of models a case file can name, and short-range contact."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "protocols": "protocols",
    "rigid": "rigid",
    "deformable": "deformable",
    "models": "models",
    "contact": "contact",
}

__all__ = [
    "protocols",
    "rigid",
    "deformable",
    "models",
    "contact",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
