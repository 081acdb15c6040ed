"""Figures from a results directory (``fsi plot DIR`` redraws them)."""

from __future__ import annotations

import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from fsi.io.statistics import averages
from fsi.io.timeseries import half_turn_time, read_timeseries
from fsi.physics import flows, theory


def _figure(figsize: tuple[float, float], rows: int = 1, **kwargs: Any) -> tuple[Figure, Any]:
    """A figure drawn by Agg, with its axes (no pyplot: no global figure registry)."""
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, 1, **kwargs)


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


@contextmanager
def quiet_vtk() -> Iterator[None]:
    """VTK's warnings off for the block (an off-screen render window without an X
    server warns "bad X server connection" and then renders fine), then as before."""
    from vtkmodules.vtkCommonCore import vtkObject

    before = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()
    try:
        yield
    finally:
        vtkObject.SetGlobalWarningDisplay(before)


def jeffery_reference(case: dict) -> tuple[float, float, float] | None:
    """(aspect ratio, shear rate, initial angle) when Jeffery's orbit applies."""
    parts = case.get("particles", [])
    if case["flow"]["kind"] != "double_couette" or len(parts) != 1:
        return None
    p = parts[0]
    # Jeffery's orbit is for an unbounded fluid: ask for walls >= 20 lengths apart
    if p["shape"] != "ellipse" or case["channel"]["height"] < 20 * p["length"]:
        return None
    shear = flows.couette_shear_rate(case["flow"]["wall_speed"], case["channel"]["height"])
    return p["aspect_ratio"], shear, np.radians(p["angle"])


def jeffery_comparison(t: np.ndarray, angle: np.ndarray, aspect_ratio: float,
                       shear_rate: float, angle0: float = 0.0) -> tuple[float, float, float]:
    """(half-turn time, Jeffery's half period, largest deviation from Jeffery's angle
    [deg]) of a time series; the half-turn time is nan before a half turn."""
    exact = theory.jeffery_half_period(aspect_ratio, shear_rate)
    ref = theory.jeffery_angle(t, aspect_ratio, shear_rate, angle0)
    return half_turn_time(t, angle), exact, float(np.degrees(np.abs(angle - ref).max()))


def draw(results: str | Path) -> list[Path]:
    """Draw all figures for ``results``; returns the files written."""
    d = Path(results)
    case = tomllib.loads((d / "case.toml").read_text())
    ts = read_timeseries(d / "timeseries.csv")
    figdir = d / "figures"
    figdir.mkdir(exist_ok=True)
    out: list[Path] = []
    if not ts:
        return out
    ids = np.unique(ts["particle"]).astype(int)
    ref = jeffery_reference(case)
    for key, label, fname in (
        ("angle", "angle [deg]", "angle.png"),
        ("angular_velocity", "angular velocity [rad/s]", "angular_velocity.png"),
    ):
        fig, ax = _figure((6.4, 4.0))
        for k in ids:
            m = ts["particle"] == k
            y = np.degrees(ts[key][m]) if key == "angle" else ts[key][m]
            ax.plot(ts["time"][m], y, lw=1.5, label=f"particle {k}")
        if ref is not None:
            t = np.linspace(0.0, ts["time"].max(), 2000)
            th = theory.jeffery_angle(t, *ref)
            if key == "angle":
                ax.plot(t, np.degrees(th), "k--", lw=1, label="Jeffery (Eq. 1.1)")
            else:
                ax.plot(t[1:], np.diff(th) / np.diff(t), "k--", lw=1, label="Jeffery (Eq. 1.1)")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        _legend(ax, len(ids))
        out.append(_save(fig, figdir / fname))
    fig, ax = _figure((6.4, 3.2))
    for k in ids:
        m = ts["particle"] == k
        ax.plot(ts["x"][m] * 1e3, ts["y"][m] * 1e3, lw=1.5, label=f"particle {k}")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title("centroid trajectories")
    ax.grid(alpha=0.3)
    _legend(ax, len(ids))
    out.append(_save(fig, figdir / "trajectory.png"))
    if np.any(np.isfinite(ts["end_to_end_ratio"])) and "svk" in [
            p.get("model") for p in case["particles"]]:
        fig, axes = _figure((6.4, 5.0), 2, sharex=True)
        for k in ids:
            m = ts["particle"] == k
            axes[0].plot(ts["time"][m], ts["end_to_end_ratio"][m], lw=1.5, label=f"particle {k}")
            axes[1].plot(ts["time"][m], ts["deformation"][m], lw=1.5)
        axes[0].set_ylabel("end-to-end / length")
        axes[1].set_ylabel("rms Green strain")
        axes[1].set_xlabel("time [s]")
        for ax in axes:
            ax.grid(alpha=0.3)
        _legend(axes[0], len(ids))
        out.append(_save(fig, figdir / "deformation.png"))
    if (d / "rheology.csv").is_file():
        out.append(rheology_figure(d, figdir / "rheology.png"))
    snap = pressure_snapshot(d)
    if snap is not None:
        out.append(snap)
    seq = snapshot_sequence(d)
    if seq is not None:
        out.append(seq)
    return out


def _legend(ax: Any, n: int) -> None:
    """A legend of the particles, if there are few enough to tell apart."""
    if n <= 8:
        ax.legend()


def rheology_figure(results: Path, path: Path) -> Path:
    """Relative viscosity (walls, stresslets; the average past the transient with its
    standard error) and the orientation tensor against the strain."""
    r = read_timeseries(results / "rheology.csv")
    fig, axes = _figure((6.4, 5.6), 2, sharex=True)
    g = r["strain"]
    axes[0].plot(g, r["relative_viscosity"], lw=1.5, label="walls")
    axes[0].plot(g, r["relative_viscosity_stresslet"], lw=1, ls="--", label="stresslets")
    avg = averages(g, r["relative_viscosity"])
    if np.isfinite(avg.mean):
        axes[0].axhspan(avg.mean - avg.error, avg.mean + avg.error, color="k", alpha=0.15,
                        label=f"mean past strain {avg.since:.3g}: {avg.mean:.4f} "
                              f"+- {avg.error:.1g}")
    axes[0].set_ylabel("relative viscosity")
    axes[0].legend(fontsize=8)
    axes[1].plot(g, r["a_xx"], lw=1.5, label="a_xx")
    axes[1].plot(g, r["a_xy"], lw=1.5, label="a_xy")
    axes[1].set_ylabel("orientation tensor")
    axes[1].set_xlabel("strain")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    return _save(fig, path)


def _fluid_grid(results: Path, step_name: str):
    import pyvista as pv

    files = sorted((results / "fields").glob(f"{step_name}_r*.vtu"))
    return pv.merge([pv.read(f) for f in files]) if files else None


def _add_pressure(plotter: Any, grid: Any, cx: float, cy: float, half_x: float, half_y: float,
                  bar: dict[str, Any]) -> None:
    """The pressure on ``grid`` clipped to the box around (cx, cy) (all of it when the
    box is empty), colours symmetric about 0 at its 98th percentile."""
    box = grid.clip_box([cx - half_x, cx + half_x, cy - half_y, cy + half_y, -1, 1],
                        invert=False)
    shown = box if box.n_cells else grid
    lim = float(np.percentile(np.abs(shown.point_data["pressure"]), 98)) or 1.0
    plotter.add_mesh(shown, scalars="pressure", cmap="coolwarm", clim=[-lim, lim],
                     scalar_bar_args=bar)


@quiet_vtk()
def snapshot_sequence(results: str | Path, n: int = 6, zoom: float = 1.6) -> Path | None:
    """pyvista sequence (paper Fig. 4.19): pressure around the deformed svk particles at
    n output times, each panel centred on the particles, the solid drawn deformed."""
    import pyvista as pv

    d = Path(results)
    fdir = d / "fields"
    solids = sorted(fdir.glob("solid_*_*.vtu"))
    if not solids:
        return None
    steps = sorted({f.name.rsplit("_r", 1)[0] for f in fdir.glob("fluid_*_r*.vtu")})
    if not steps or not (fdir / "fluid.pvd").is_file():
        return None  # no fluid field written (a run stopped in its first step)
    times = _pvd_times(fdir / "fluid.pvd")
    n = min(n, len(steps))
    picks = [int(j) for j in np.unique(np.linspace(0, len(steps) - 1, n).round().astype(int))]
    ks = sorted({int(f.name.split("_")[1]) for f in solids})
    # a run that stopped wrote its solids once more, without a fluid field: a last panel
    stimes = _pvd_times(fdir / f"solid_{ks[0]}.pvd")
    stop = len(stimes) - 1 if len(stimes) > len(steps) else None
    panels = picks + ([stop] if stop is not None else [])
    case = tomllib.loads((d / "case.toml").read_text())
    size = zoom * max(p["length"] for p in case["particles"])
    cols = 3 if len(panels) > 3 else len(panels)
    rows = int(np.ceil(len(panels) / cols))
    plotter = pv.Plotter(off_screen=True, shape=(rows, cols), window_size=[420 * cols, 300 * rows])
    for i, j in enumerate(panels):
        plotter.subplot(i // cols, i % cols)
        parts = []
        for k in ks:  # solids are written at the same output steps as the fluid
            sf = fdir / f"solid_{k}_{j:06d}.vtu"
            if sf.exists():
                g = pv.read(sf)
                parts.append(g.warp_by_vector("displacement", factor=1.0))
        cx, cy = (np.mean([p.center[0] for p in parts]), np.mean([p.center[1] for p in parts])) \
            if parts else (0.0, 0.0)
        if j == stop:
            t = stimes[j]
            plotter.add_text(f"t = {t:.3g} s: stopped (no fluid field)", font_size=10)
        else:
            _add_pressure(plotter, _fluid_grid(d, steps[j]), cx, cy, size, size * 0.6,
                          {"title": "p [Pa]", "n_labels": 3, "title_font_size": 12,
                           "label_font_size": 10})
            t = times[j] if j < len(times) else float("nan")
            plotter.add_text(f"t = {t:.3g} s", font_size=10)
        for g in parts:
            plotter.add_mesh(g, color="dimgray", show_edges=False)
        plotter.view_xy()  # type: ignore[call-arg]  # pyvista's decorator hides self
        plotter.enable_parallel_projection()  # type: ignore[call-arg]
        plotter.camera.focal_point = (cx, cy, 0.0)
        plotter.camera.position = (cx, cy, 1.0)
        plotter.camera.parallel_scale = 0.6 * size
    path = d / "figures" / "snapshots.png"
    plotter.screenshot(str(path))
    plotter.close()
    return path


def _pvd_times(pvd: Path) -> list[float]:
    """Distinct times of a .pvd index, in file order."""
    import re

    seen: list[float] = []
    for m in re.finditer(r'timestep="([^"]+)"', pvd.read_text()):
        t = float(m.group(1))
        if not seen or seen[-1] != t:
            seen.append(t)
    return seen


def _pressure_plotter(results: Path, zoom: float) -> Any:
    """A plotter of the last written pressure field, zoomed on the particles (or None)."""
    import pyvista as pv

    fields = sorted((results / "fields").glob("fluid_*_r*.vtu"))
    if not fields:
        return None
    grid = _fluid_grid(results, fields[-1].name.rsplit("_r", 1)[0])
    ts = read_timeseries(results / "timeseries.csv")
    last = ts["time"] == ts["time"].max()
    cx, cy = float(np.mean(ts["x"][last])), float(np.mean(ts["y"][last]))
    case = tomllib.loads((results / "case.toml").read_text())
    size = zoom * max(p["length"] for p in case["particles"])
    plotter = pv.Plotter(off_screen=True, window_size=[900, 500])
    _add_pressure(plotter, grid, cx, cy, size, size / 2, {"title": "pressure [Pa]"})
    plotter.view_xy()  # type: ignore[call-arg]  # pyvista's decorator hides self
    plotter.enable_parallel_projection()  # type: ignore[call-arg]
    return plotter


@quiet_vtk()
def pressure_snapshot(results: Path, zoom: float = 4.0) -> Path | None:
    """pyvista picture of the last written pressure field, zoomed on the particles."""
    plotter = _pressure_plotter(results, zoom)
    if plotter is None:
        return None
    path = results / "figures" / "pressure.png"
    plotter.screenshot(str(path))
    plotter.close()
    return path


@quiet_vtk()
def show_pressure(results: str | Path, zoom: float = 4.0) -> None:
    """In a notebook: the last written pressure field around the particles as a pyvista
    scene, interactive where pyvista's trame backend is installed
    (:func:`fsi.io.scenes.show`)."""
    from fsi.io import scenes

    plotter = _pressure_plotter(Path(results), zoom)
    if plotter is not None:
        scenes.show(plotter)
