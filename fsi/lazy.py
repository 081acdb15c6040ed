"""A package's names imported on first use (PEP 562): ``import fsi`` or
``import fsi.config`` loads none of the heavy modules (PETSc, dolfinx) behind them."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from typing import Any


def exports(package: str, home: dict[str, str]
            ) -> tuple[list[str], Callable[[str], Any], Callable[[], list[str]]]:
    """``__all__``, ``__getattr__`` and ``__dir__`` for ``package``: ``home`` maps each
    public name to the module below ``package`` that defines it (a module that names
    itself is the module)."""

    def getattr_(name: str) -> Any:
        where = home.get(name)
        if where is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module = importlib.import_module(f"{package}.{where}")
        return module if where == name else getattr(module, name)

    def dir_() -> list[str]:
        return sorted({*vars(sys.modules[package]), *home})

    return list(home), getattr_, dir_
