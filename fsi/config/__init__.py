"""The case file: its schema (every key declared once, with type, default, unit and help), TOML
loading, validation and defaults, and the automatic mesh sizes. Numpy and the standard
library only: importing it loads neither PETSc nor dolfinx, so a case can be read and
checked anywhere. ``python -m fsi.config`` writes docs/case-format.md."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "case": "case",
    "Case": "case",
    "load": "case",
    "to_toml": "case",
    "apply_override": "case",
    "schema": "schema",
    "CaseError": "schema",
    "option": "schema",
    "section": "schema",
    "mesh_sizes": "mesh_sizes",
}

__all__ = [
    "case",
    "Case",
    "load",
    "to_toml",
    "apply_override",
    "schema",
    "CaseError",
    "option",
    "section",
    "mesh_sizes",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
