"""The deformable solid (paper §3.2): hyperelastic laws as strain energies W(C), and the
Total-Lagrangian solid advanced by the Bathe two-substep scheme (Eq. 3.15) with PETSc SNES.
It knows nothing of fluids: its inputs per step are loads or prescribed motion."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "materials": "materials",
    "solid": "solid",
}

__all__ = [
    "materials",
    "solid",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
