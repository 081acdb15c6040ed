"""Helpers shared by the demo notebooks: the paper-section-4 studies (demos/boundary_effect,
shape, aspect_ratio, density, lateral_migration, two_particles), demos/jeffery,
demos/study_example and demos/flexible_fibre.

Each notebook starts with the same preamble, which finds this file beside its folder::

    here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
    sys.path.insert(0, str(here.parent))
    import paper_common as pc

    coarse, (out,) = pc.start("name")

A paper study then runs with ``rows = run(here / "study.toml", out, coarse, COARSE)``,
takes its curves from :func:`series` and saves its figure with :func:`save` (into the
results and, for the full run, into docs/images/paper/, the figure
docs/paper-reproduction.md shows).
"""

from __future__ import annotations

import os
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from fsi.app.study import half_turn_time, load_study, read_timeseries, run_study

ROOT = Path(__file__).resolve().parents[1]
IMAGES = ROOT / "docs" / "images" / "paper"


def start(*names: str, suffix: str = "-coarse") -> tuple[bool, list[Path]]:
    """A demo notebook's set-up: matplotlib draws off screen (Agg: call this before
    importing pyplot), pyvista renders off screen, its scenes shown interactive in
    JupyterLab where trame is installed (``make lab``), static images elsewhere
    (:func:`fsi.io.scenes.setup`); (coarse, the results directory of each of ``names``).

    ``FSI_DEMO_COARSE=1``: the seconds-long coarse version (the tests), whose results
    directories end in ``suffix``; ``FSI_DEMO_OUTPUT``: where results go (default the
    repository's ``results/``)."""
    import matplotlib

    from fsi.io import scenes

    matplotlib.use("Agg")
    scenes.setup()
    coarse = os.environ.get("FSI_DEMO_COARSE") == "1"
    root = Path(os.environ.get("FSI_DEMO_OUTPUT", ROOT / "results"))
    return coarse, [root / (f"{name}{suffix}" if coarse else name) for name in names]


def run(study: Path, outdir: Path, coarse: bool, coarse_overrides: list[str],
        coarse_vary: dict[str, list[Any]] | None = None) -> list[dict[str, Any]]:
    """Run ``study`` into ``outdir`` one case at a time (cases already done there are
    skipped). Coarse: ``coarse_overrides`` on every case and, if given, a smaller
    ``[vary]`` (the same base case)."""
    if not coarse:
        return run_study(study, outdir, jobs=1)
    spec = load_study(study)
    data = tomllib.loads(study.read_text())
    data["base"] = str(spec.base)
    if coarse_vary is not None:
        data["vary"] = coarse_vary
    return run_study(data, outdir, jobs=1, overrides=coarse_overrides)


def series(outdir: Path, case: str, particle: int = 0) -> dict[str, np.ndarray]:
    """One particle's time series of one case of a study."""
    ts = read_timeseries(outdir / "cases" / case / "timeseries.csv")
    m = ts["particle"] == particle
    return {k: v[m] for k, v in ts.items()}


def half_turn(ts: dict[str, np.ndarray]) -> float:
    return half_turn_time(ts["time"], ts["angle"])


def save(fig: Any, outdir: Path, name: str, coarse: bool) -> Path:
    """Save a matplotlib figure to ``outdir/figures/name`` and, for the full run, to
    docs/images/paper/name."""
    (outdir / "figures").mkdir(parents=True, exist_ok=True)
    path = outdir / "figures" / name
    fig.savefig(path, dpi=110)
    if not coarse:
        IMAGES.mkdir(parents=True, exist_ok=True)
        fig.savefig(IMAGES / name, dpi=110)
    return path


def markdown_table(rows: list[dict[str, Any]], keys: list[str]) -> str:
    def cell(v: object) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    return "\n".join(["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
                     + ["| " + " | ".join(cell(r.get(k)) for k in keys) + " |" for r in rows])


def _pvd(case_dir: Path) -> list[tuple[float, str]]:
    """(time, step name) of each output step of fields/fluid.pvd."""
    pvd = (case_dir / "fields" / "fluid.pvd").read_text()
    seen: dict[str, float] = {}
    for m in re.finditer(r'timestep="([^"]+)"[^>]*file="([^"]+)"', pvd):
        seen.setdefault(Path(m.group(2)).name.rsplit("_r", 1)[0], float(m.group(1)))
    return sorted((t, s) for s, t in seen.items())


def snapshots(cases: list[tuple[str, Path]], n: int, path: Path, half_width: float,
              coarse: bool, follow: bool = True, t_max: float | None = None,
              ) -> Path | None:
    """pyvista: pressure around the particles (the holes in the fluid mesh) at ``n``
    output times common to all cases (columns) of each case (rows; label, case dir), as
    the paper's snapshot figures; saved to ``path`` and, for the full run, docs/images/paper/.
    ``t_max``: only output times up to this."""
    import pyvista as pv

    pv.OFF_SCREEN = True
    steps = [[(t, s) for t, s in _pvd(d) if t_max is None or t <= t_max] for _, d in cases]
    common = sorted(set.intersection(*[{t for t, _ in st} for st in steps])) if steps else []
    if not common:
        return None
    cols = min(n, len(common))
    at_times = [common[k] for k in np.unique(np.linspace(0, len(common) - 1, cols).round()
                                             .astype(int))]
    cols = len(at_times)
    plotter = pv.Plotter(off_screen=True, shape=(len(cases), cols),
                         window_size=(300 * cols, 260 * len(cases)))
    for i, ((label, d), st) in enumerate(zip(cases, steps, strict=True)):
        ts = read_timeseries(d / "timeseries.csv")
        names = dict(st)
        for j, t in enumerate(at_times):
            step = names[t]
            grid = pv.merge([pv.read(f) for f in sorted((d / "fields").glob(f"{step}_r*.vtu"))])
            at = np.isclose(ts["time"], t)
            cx = float(ts["x"][at].mean()) if follow and at.any() else 0.0
            cy = float(ts["y"][at].mean()) if follow and at.any() else 0.0
            hh = 0.75 * half_width
            box = grid.clip_box([cx - half_width, cx + half_width, cy - hh, cy + hh, -1, 1],
                                invert=False)
            shown = box if box.n_cells else grid
            lim = float(np.percentile(np.abs(shown.point_data["pressure"]), 98)) or 1.0
            plotter.subplot(i, j)
            plotter.add_mesh(shown, scalars="pressure", cmap="coolwarm", clim=[-lim, lim],
                             show_scalar_bar=False, lighting=False)
            turned = ""
            if at.any():
                turned = f", {abs(np.degrees(ts['angle'][at][0] - ts['angle'][0])):.0f} deg"
            plotter.add_text(f"{label}: t = {t:.0f} s{turned}", font_size=8)
            plotter.view_xy()
            plotter.enable_parallel_projection()
            plotter.camera.focal_point = (cx, cy, 0.0)
            plotter.camera.position = (cx, cy, 1.0)
            plotter.camera.parallel_scale = hh
    path.parent.mkdir(parents=True, exist_ok=True)
    plotter.screenshot(str(path))
    if not coarse:
        IMAGES.mkdir(parents=True, exist_ok=True)
        plotter.screenshot(str(IMAGES / path.name))
    plotter.close()
    return path
