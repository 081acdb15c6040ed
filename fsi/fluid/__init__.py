"""Quasi-static Stokes flow on the current mesh (paper §3.1): P2-P1 Taylor-Hood, one MUMPS
factorisation per mesh and many right-hand sides, and the loads it puts on each particle
boundary."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "stokes": "stokes",
    "StokesSolver": "stokes",
}

__all__ = [
    "stokes",
    "StokesSolver",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
