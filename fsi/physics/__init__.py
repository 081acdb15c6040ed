"""Analytic physics without a mesh: the undisturbed background flows (Couette, double Couette,
Poiseuille) that set the channel's boundary data, and Jeffery's theory of an ellipse turning
in shear, the reference for demos, figures and tests."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "flows": "flows",
    "DoubleCouette": "flows",
    "Poiseuille": "flows",
    "theory": "theory",
    "jeffery_rate": "theory",
    "jeffery_half_period": "theory",
    "jeffery_angle": "theory",
}

__all__ = [
    "flows",
    "DoubleCouette",
    "Poiseuille",
    "theory",
    "jeffery_rate",
    "jeffery_half_period",
    "jeffery_angle",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
