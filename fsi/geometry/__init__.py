"""Plane geometry, numpy only (the lowest layer): rigid-body kinematics written once (rotation,
perpendicular, rigid velocity fields and fits, Procrustes turns), closed polygons, the
layout checks that say whether particles can be meshed, and point matching between interface
nodes and loop points."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "kinematics": "kinematics",
    "rotation": "kinematics",
    "perp": "kinematics",
    "rigid_velocity": "kinematics",
    "rigid_modes": "kinematics",
    "rigid_fit": "kinematics",
    "weighted_rigid_fit": "kinematics",
    "procrustes": "kinematics",
    "layout": "layout",
    "LayoutProblem": "layout",
    "problems": "layout",
    "matching": "matching",
    "match_points": "matching",
    "polygon": "polygon",
}

__all__ = [
    "kinematics",
    "rotation",
    "perp",
    "rigid_velocity",
    "rigid_modes",
    "rigid_fit",
    "weighted_rigid_fit",
    "procrustes",
    "layout",
    "LayoutProblem",
    "problems",
    "matching",
    "match_points",
    "polygon",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
