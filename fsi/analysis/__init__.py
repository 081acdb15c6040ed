"""Studies of a configuration without time stepping: the force-free velocities of rigid
particles held in place, from one mesh and one factorisation."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "mobility": "mobility",
    "free_velocities": "mobility",
    "half_turn_error": "mobility",
}

__all__ = [
    "mobility",
    "free_velocities",
    "half_turn_error",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
