"""Catalogue of particle shapes.

Adding a shape is one file here: a frozen dataclass subclassing
:class:`geometries.base.Shape` with a ``name`` and a ``point(t)`` method
(see ``ellipse.py``, 15 lines). It is found automatically by :func:`catalogue`.
"""

from __future__ import annotations

import importlib
import pkgutil

from geometries.base import Shape


def catalogue() -> dict[str, type[Shape]]:
    """All shapes in this package, by their ``name``."""
    found: dict[str, type[Shape]] = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name == "base":
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        for obj in vars(module).values():
            if isinstance(obj, type) and issubclass(obj, Shape) and obj is not Shape:
                found[obj.name] = obj
    return found


def make(name: str, length: float, aspect_ratio: float) -> Shape:
    """The shape called ``name`` with the given long axis and aspect ratio."""
    return catalogue()[name](length=length, aspect_ratio=aspect_ratio)


__all__ = ["Shape", "catalogue", "make"]
