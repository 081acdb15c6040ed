"""How deformable particles and the fluid exchange interface data in a step: the explicit
scheme and its stable time step, the strong load and motion splits, and the IQN-ILS
acceleration of their fixed point."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "schemes": "schemes",
    "stability": "stability",
    "iqn": "iqn",
}

__all__ = [
    "schemes",
    "stability",
    "iqn",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
