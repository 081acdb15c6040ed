"""The time loop of one case (paper Fig. 3.2): remesh, fluid, transfer, particles, output, one
step after another; and the checkpoints a run continues from exactly."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "simulation": "simulation",
    "checkpoint": "checkpoint",
}

__all__ = [
    "simulation",
    "checkpoint",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
