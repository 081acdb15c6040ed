"""Catalogue of particle shapes: planar outlines and three-dimensional bodies.

Adding a shape is one file here: a frozen dataclass subclassing
:class:`geometries.base.Shape` with a ``name`` and a ``point(t)`` method
(see ``ellipse.py``, 15 lines), or, in 3D, :class:`geometries.body.Body` (see
``spheroid.py``). It is found automatically by :func:`catalogue` and :func:`bodies`.
"""

from __future__ import annotations

import importlib
import pkgutil
from typing import Any

from geometries.base import Shape
from geometries.body import Body


def _find(base: type) -> dict[str, Any]:
    found: dict[str, Any] = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name in ("base", "body"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        for obj in vars(module).values():
            if isinstance(obj, type) and issubclass(obj, base) and obj is not base:
                kind: Any = obj
                found[kind.name] = obj
    return found


def catalogue() -> dict[str, type[Shape]]:
    """All planar shapes in this package, by their ``name``."""
    return _find(Shape)


def bodies() -> dict[str, type[Body]]:
    """All three-dimensional bodies in this package, by their ``name``."""
    return _find(Body)


def make(name: str, length: float, aspect_ratio: float) -> Shape:
    """The shape called ``name`` with the given long axis and aspect ratio."""
    return catalogue()[name](length=length, aspect_ratio=aspect_ratio)


def make_body(name: str, length: float, aspect_ratio: float) -> Body:
    """The body called ``name`` with the given length and aspect ratio."""
    return bodies()[name](length=length, aspect_ratio=aspect_ratio)


__all__ = ["Body", "Shape", "bodies", "catalogue", "make", "make_body"]
