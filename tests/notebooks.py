"""Run a jupytext demo (``.py``, percent format) as a notebook, for tests.

    from notebooks import execute_notebook, images
    nb = execute_notebook(DEMOS / "study_example" / "study_example.py", output_dir=tmp_path)
    assert images(nb)

The notebook runs in a fresh ipykernel of *this* Python (``sys.executable -m
ipykernel_launcher``: no kernelspec needs installing), with its cells' working
directory the notebook's folder and, in the kernel's environment:

- ``FSI_DEMO_COARSE=1``: the demo should run its coarse, seconds-long version;
- ``FSI_DEMO_OUTPUT=output_dir`` (when given): where the demo should write results;
- ``OMP_NUM_THREADS=1`` and this checkout first on ``PYTHONPATH``;
- ``FSI_STATIC_PLOTS=1``: pyvista scenes as static PNG images (fsi.io.scenes), also where
  the interactive backend is installed.

A first cell is added that sets pyvista's static Jupyter backend and off-screen
rendering, so that ``Plotter.show()`` leaves a PNG in the executed notebook (demos
should set it themselves too, for their readers). A cell that raises fails the call
with nbclient's ``CellExecutionError`` (the cell and its traceback).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SETUP = ("# added by tests/notebooks.py\n"
         "import pyvista as _pv\n"
         "_pv.set_jupyter_backend('static')\n"
         "_pv.OFF_SCREEN = True")


def _kernel_manager(env: dict[str, str]) -> Any:
    """A KernelManager that starts ipykernel under this interpreter with ``env``."""
    from jupyter_client.kernelspec import KernelSpec, KernelSpecManager
    from jupyter_client.manager import KernelManager

    spec = KernelSpec(argv=[sys.executable, "-m", "ipykernel_launcher", "-f",
                            "{connection_file}"],
                      display_name=f"Python ({sys.executable})", language="python", env=env)

    class ThisPython(KernelSpecManager):
        def find_kernel_specs(self) -> dict[str, str]:
            return {"python3": ""}

        def get_kernel_spec(self, kernel_name: str) -> KernelSpec:
            return spec

    return KernelManager(kernel_name="python3", kernel_spec_manager=ThisPython())


def execute_notebook(path: str | Path, output_dir: str | Path | None = None,
                     cwd: str | Path | None = None, timeout: int = 600,
                     env: dict[str, str] | None = None, save: str | Path | None = None,
                     ) -> Any:
    """Execute the jupytext file ``path``; the executed notebook (nbformat node).

    ``timeout``: seconds per cell; ``env``: more kernel environment variables;
    ``save``: also write the executed notebook there (``.ipynb``)."""
    import jupytext
    import nbformat
    from nbclient import NotebookClient

    p = Path(path)
    nb = jupytext.read(p)
    cell = nbformat.v4.new_code_cell(SETUP)
    cell.metadata["tags"] = ["fsi-test-setup"]
    nb.cells.insert(0, cell)
    kernel_env = {"FSI_DEMO_COARSE": "1", "OMP_NUM_THREADS": "1", "FSI_STATIC_PLOTS": "1",
                  "PYTHONPATH": os.pathsep.join(
                      [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    if output_dir is not None:
        kernel_env["FSI_DEMO_OUTPUT"] = str(output_dir)
    kernel_env.update(env or {})
    km = _kernel_manager(kernel_env)
    client = NotebookClient(nb, km=km, timeout=timeout,
                            kernel_name="python3",
                            resources={"metadata": {"path": str(cwd or p.parent)}})
    try:
        client.execute()
    finally:
        # nbclient leaves a kernel it was given running: shut it down (a test run
        # otherwise keeps one ~400 MB process per notebook until it ends)
        if km.has_kernel:
            km.shutdown_kernel(now=True)
        if save is not None:
            nbformat.write(nb, str(save))
    return nb


def images(nb: Any, mime: str = "image/png") -> list[str]:
    """The images (base64) the notebook's cells displayed."""
    return [out["data"][mime] for c in nb.cells if c.cell_type == "code"
            for out in c.get("outputs", []) if mime in out.get("data", {})]


def text(nb: Any) -> str:
    """All text the cells printed, returned or displayed (markdown before plain)."""
    parts: list[str] = []
    for c in nb.cells:
        for out in c.get("outputs", []) if c.cell_type == "code" else []:
            if out.get("output_type") == "stream":
                parts.append(out["text"])
            else:
                data = out.get("data", {})
                for mime in ("text/markdown", "text/plain"):
                    if mime in data:
                        parts.append(data[mime] + "\n")
                        break
    return "".join(parts)
