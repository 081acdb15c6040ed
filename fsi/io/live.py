"""A figure that follows a run in a notebook: redrawn every ``every`` steps from the step
records (``Simulation.run(on_step=LiveFigure(...))``), shown in place of its last drawing."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from fsi.io.progress import in_notebook

# quantity -> (axis label, the value of particle k in a StepRecord)
QUANTITIES: dict[str, tuple[str, Any]] = {
    "angle": ("angle [deg]", lambda rec, k: np.degrees(rec.angle[k])),
    "angular_velocity": ("angular velocity [1/s]", lambda rec, k: rec.velocity[k][2]),
    "dissipation": ("dissipation [W/m]", lambda rec, k: rec.dissipation),
}


class LiveFigure:
    """Curves of ``quantities`` (keys of :data:`QUANTITIES`) against time, one per particle,
    redrawn every ``every`` steps (in a notebook: in place; elsewhere only kept)."""

    def __init__(self, quantities: tuple[str, ...] = ("angle",), every: int = 5) -> None:
        unknown = set(quantities) - set(QUANTITIES)
        if unknown:
            raise ValueError(f"unknown quantities {sorted(unknown)}: {sorted(QUANTITIES)}")
        self.quantities, self.every = quantities, max(1, every)
        self.t: list[float] = []
        self.values: dict[str, list[list[float]]] = {q: [] for q in quantities}
        self.figure = Figure(figsize=(6, 2.2 * len(quantities)))
        FigureCanvasAgg(self.figure)
        self.handle: Any = None
        self.drawn = 0  # redraws so far

    def __call__(self, rec: Any, sim: Any = None) -> None:
        self.t.append(rec.time)
        for q in self.quantities:
            self.values[q].append([float(QUANTITIES[q][1](rec, k))
                                   for k in range(len(rec.angle))])
        if (len(self.t) - 1) % self.every == 0:
            self.draw()

    def draw(self) -> None:
        """Redraw the curves (and, in a notebook, show them in place of the last)."""
        self.figure.clear()
        axes = self.figure.subplots(len(self.quantities), 1, sharex=True, squeeze=False)[:, 0]
        for ax, q in zip(axes, self.quantities, strict=True):
            v = np.array(self.values[q])
            for k in range(v.shape[1] if v.ndim == 2 else 0):
                ax.plot(self.t, v[:, k], label=f"particle {k}")
            ax.set_ylabel(QUANTITIES[q][0])
        axes[-1].set_xlabel("t [s]")
        self.figure.tight_layout()
        self.drawn += 1
        if in_notebook():
            import io

            from IPython.display import Image, display

            png = io.BytesIO()
            self.figure.savefig(png, format="png", dpi=90)
            image = Image(data=png.getvalue(), format="png")
            if self.handle is None:
                self.handle = display(image, display_id=True)
            else:
                self.handle.update(image)
