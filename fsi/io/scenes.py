"""pyvista scenes in a Jupyter notebook: interactive (pyvista's trame backend: turn,
zoom, pan) where it is installed (``make lab``), static PNG images elsewhere.

Static when: not in a Jupyter kernel (a script renders off screen only), ``FSI_STATIC_PLOTS=1``
(the tests; a headless machine), or trame is not installed. ``PYVISTA_JUPYTER_BACKEND``
(pyvista's own variable), when set, wins."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from typing import Any

from fsi.io.progress import in_notebook

STATIC = "FSI_STATIC_PLOTS"
TRAME = ("trame", "trame_vtk", "trame_vuetify", "trame_pyvista")


def interactive_available() -> bool:
    """Whether pyvista's interactive Jupyter backend (trame) is installed."""
    return all(importlib.util.find_spec(m) is not None for m in TRAME)


def jupyter_backend() -> str:
    """The pyvista Jupyter backend fsi uses here: "trame" or "static" (see the module)."""
    if chosen := os.environ.get("PYVISTA_JUPYTER_BACKEND"):
        return chosen
    if os.environ.get(STATIC) == "1" or not in_notebook() or not interactive_available():
        return "static"
    return "trame"


def setup() -> str:
    """Set pyvista for this process: its Jupyter backend (:func:`jupyter_backend`), off-screen
    rendering; with the trame backend in JupyterLab, the scene is served through the
    Jupyter server (jupyter-server-proxy) when it is installed. The backend."""
    import pyvista as pv

    backend = jupyter_backend()
    pv.set_jupyter_backend(backend)
    pv.OFF_SCREEN = True
    if backend != "static" and importlib.util.find_spec("jupyter_server_proxy") is not None:
        pv.global_theme.trame.server_proxy_enabled = True
    return backend


def show(plotter: Any, path: str | Path | None = None) -> None:
    """Save ``plotter``'s picture to ``path`` (if given), then, in a notebook, show the scene
    (interactive or a PNG, :func:`jupyter_backend`); outside one, close it."""
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        plotter.screenshot(str(path))
    if in_notebook():
        plotter.show(jupyter_backend=jupyter_backend())
    else:
        plotter.close()
