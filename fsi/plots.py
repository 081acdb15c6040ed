"""Figures from a results directory (``fsi plot DIR`` redraws them)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fsi import theory  # noqa: E402
from fsi.output import read_timeseries  # noqa: E402


def jeffery_reference(case: dict) -> tuple[float, float, float] | None:
    """(aspect ratio, shear rate, initial angle) when Jeffery's orbit applies."""
    parts = case.get("particles", [])
    if case["flow"]["kind"] != "double_couette" or len(parts) != 1:
        return None
    p = parts[0]
    # Jeffery's orbit is for an unbounded fluid: ask for walls >= 20 lengths apart
    if p["shape"] != "ellipse" or case["channel"]["height"] < 20 * p["length"]:
        return None
    shear = case["flow"]["wall_speed"] / (0.5 * case["channel"]["height"])
    return p["aspect_ratio"], shear, np.radians(p["angle"])


def half_turn_time(t: np.ndarray, angle: np.ndarray) -> float:
    """First time the angle has changed by pi from its start (linear interpolation)."""
    turned = np.abs(angle - angle[0])
    idx = np.nonzero(turned >= np.pi)[0]
    if len(idx) == 0:
        return float("nan")
    i = idx[0]
    return float(np.interp(np.pi, turned[i - 1 : i + 1], t[i - 1 : i + 1]))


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
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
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
        ax.legend()
        fig.tight_layout()
        fig.savefig(figdir / fname, dpi=120)
        plt.close(fig)
        out.append(figdir / fname)
    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    for k in ids:
        m = ts["particle"] == k
        ax.plot(ts["x"][m] * 1e3, ts["y"][m] * 1e3, lw=1.5, label=f"particle {k}")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title("centroid trajectories")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(figdir / "trajectory.png", dpi=120)
    plt.close(fig)
    out.append(figdir / "trajectory.png")
    snap = pressure_snapshot(d)
    if snap is not None:
        out.append(snap)
    return out


def pressure_snapshot(results: Path, zoom: float = 4.0) -> Path | None:
    """pyvista picture of the last written pressure field, zoomed on the particles."""
    import pyvista as pv

    fields = sorted((results / "fields").glob("fluid_*_r*.vtu"))
    if not fields:
        return None
    pv.OFF_SCREEN = True
    last = fields[-1].name.rsplit("_r", 1)[0]
    grid = pv.merge([pv.read(f) for f in fields if f.name.rsplit("_r", 1)[0] == last])
    ts = read_timeseries(results / "timeseries.csv")
    last = ts["time"] == ts["time"].max()
    cx, cy = float(np.mean(ts["x"][last])), float(np.mean(ts["y"][last]))
    case = tomllib.loads((results / "case.toml").read_text())
    size = zoom * max(p["length"] for p in case["particles"])
    box = grid.clip_box([cx - size, cx + size, cy - size / 2, cy + size / 2, -1, 1], invert=False)
    plotter = pv.Plotter(off_screen=True, window_size=(900, 500))
    shown = box if box.n_cells else grid
    lim = float(np.percentile(np.abs(shown.point_data["pressure"]), 98)) or 1.0
    plotter.add_mesh(shown, scalars="pressure", cmap="coolwarm", clim=[-lim, lim],
                     scalar_bar_args={"title": "pressure [Pa]"})
    plotter.view_xy()
    plotter.enable_parallel_projection()
    path = results / "figures" / "pressure.png"
    plotter.screenshot(str(path))
    plotter.close()
    return path
