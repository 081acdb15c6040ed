# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Coupling stability (paper §4.5, Table 4.5, Fig. 4.10 c)
#
# The rectangle (9 mm, aspect 3, E = 37 GPa) in bounded double Couette flow at
# densities 1300 x {1, 10, 50, 100, 1000}, with the paper's explicit staggered scheme
# and with fsi's strongly coupled one, at the paper's dt = 0.03 s. Then the measured
# stable-dt limit of the explicit scheme against the estimate 3 m/R the run prints.
#
# `python demos/coupling_stability/study.py [--quick]` writes the runs to
# `results/coupling_stability/` and the figures to `docs/images/`. With
# `FSI_DEMO_COARSE=1` (what tests/test_demos.py runs, ~40 s): densities 1300 x {1, 1000}
# for 1.5 s and the bisection at 1300 x 1000 only, runs and figures in
# `results/coupling_stability-coarse-mode/` (below the working directory).

# %%
import json
import os
import sys
from pathlib import Path

from mpi4py import MPI

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from fsi.app.runner import run_case
from fsi.config import case as case_mod
from fsi.io.output import read_timeseries

# run as a script: this file's folder; as a notebook: the notebook's folder (the cwd)
here = Path(__file__).parent if "__file__" in globals() else Path.cwd()
root = here.parent.parent
coarse = os.environ.get("FSI_DEMO_COARSE") == "1"
out = Path(os.environ.get("FSI_DEMO_OUTPUT", "results")) / "coupling_stability-coarse-mode" \
    if coarse \
    else root / "results" / "coupling_stability"
images = out if coarse else root / "docs" / "images"
quick = "--quick" in sys.argv or coarse
FACTORS = [1, 1000] if coarse else [1, 10, 50, 100, 1000]
SCHEMES = ["explicit", "strong"]
comm = MPI.COMM_WORLD


def run(name: str, overrides: list[str]) -> tuple[dict, object]:
    case = case_mod.load(here / "case.toml", overrides)
    summary = run_case(case, out / name, comm, progress=False)
    return read_timeseries(out / name / "timeseries.csv"), summary


# %% [markdown]
# ## Densities x schemes at dt = 0.03 s

# %%
end = 1.5 if quick else 6.0
results = {}
for scheme in SCHEMES:
    for f in FACTORS:
        name = f"{scheme}-{f}"
        ts, s = run(name, [f"particles.0.density={1300.0 * f}", f"coupling.scheme={scheme}",
                           f"time.end={end}"])
        alpha = ts["angular_acceleration"]
        # bounded: ran to the end, and after the release transient (t > 1 s) the angular
        # acceleration stays at the Jeffery scale (|alpha| ~ 0.01 rad/s^2 here)
        late = ts["time"] > min(1.0, 0.5 * end)
        bounded = s.stopped is None and bool(np.all(np.isfinite(alpha))) \
            and float(np.abs(alpha[late]).max()) < 0.05
        entry = {"bounded": bounded, "stopped": s.stopped, "steps": s.steps,
                 "dt_stable_estimate": s.dt_stable,
                 "max_abs_alpha": float(np.nanmax(np.abs(alpha)))}
        log = out / name / "coupling.csv"
        if log.exists():
            its = np.loadtxt(log, delimiter=",", skiprows=1, ndmin=2)[:, 1]
            entry["iterations_mean"] = float(its.mean())
            entry["iterations_max"] = int(its.max())
        results[name] = entry
        print(name, entry, flush=True)

# %%
def figure(figsize: tuple[float, float]) -> Figure:
    """A figure drawn by Agg (no pyplot)."""
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


images.mkdir(parents=True, exist_ok=True)
fig = figure((11, 4))
axes = fig.subplots(1, 2, sharey=True)
for ax, scheme in zip(axes, SCHEMES, strict=True):
    for f in FACTORS:
        ts = read_timeseries(out / f"{scheme}-{f}" / "timeseries.csv")
        ax.plot(ts["time"], ts["angular_acceleration"], lw=1.2, label=f"1300 x {f}")
    ax.set_title(f"{scheme} coupling, dt = 0.03 s")
    ax.set_xlabel("time [s]")
    ax.set_ylim(-0.05, 0.05)
    ax.grid(alpha=0.3)
axes[0].set_ylabel("angular acceleration [rad/s$^2$]")
axes[1].legend(title="density [kg/m$^3$]")
fig.tight_layout()
fig.savefig(images / "coupling_stability_alpha.png", dpi=120)

fig = figure((6, 3.5))
ax = fig.subplots()
for f in FACTORS:
    log = out / f"strong-{f}" / "coupling.csv"
    if log.exists():
        c = np.loadtxt(log, delimiter=",", skiprows=1, ndmin=2)
        ax.plot(c[:, 0], c[:, 1], lw=1.2, label=f"1300 x {f}")
ax.set_xlabel("time [s]")
ax.set_ylabel("coupling iterations per step")
ax.grid(alpha=0.3)
ax.legend()
fig.tight_layout()
fig.savefig(images / "coupling_stability_iterations.png", dpi=120)


# %% [markdown]
# ## Measured stable step of the explicit scheme
#
# Bisection in dt (geometric) on 40-step runs: a run is unstable when it stops, turns
# non-finite, or its step-to-step oscillation of the angular acceleration (second
# difference) grows from steps 10-20 to steps 30-40.

# %%
def stable(f: float, dt: float) -> bool:
    ts, s = run(f"bisect-{f}-{dt:.4g}", [f"particles.0.density={1300.0 * f}",
                                          "coupling.scheme=explicit", f"time.dt={dt}",
                                          f"time.end={40 * dt}"])
    a = ts["angular_acceleration"]
    if s.stopped is not None or not np.all(np.isfinite(a)) or len(a) < 41:
        return False
    osc = np.abs(np.diff(a, 2))
    return bool(osc[28:38].max() <= osc[8:18].max())


limits = {}
for f in ([1000] if coarse else [100] if quick else [50, 100, 1000]):
    est = results[f"explicit-{f}"]["dt_stable_estimate"]
    lo, hi = est / 4.0, est * 4.0
    assert stable(f, lo), f"density x {f}: unstable at dt = {lo:g}"
    for _ in range(3 if quick else 6):
        mid = np.sqrt(lo * hi)
        if stable(f, mid):
            lo = mid
        else:
            hi = mid
    limits[f] = {"estimate": est, "measured_low": lo, "measured_high": hi,
                 "ratio": np.sqrt(lo * hi) / est}
    print(f"density 1300 x {f}: estimate 3 m/R = {est:.4g} s, measured limit in "
          f"[{lo:.4g}, {hi:.4g}] s (ratio {np.sqrt(lo * hi) / est:.3f})", flush=True)

(out / "summary.json").write_text(json.dumps({"runs": results, "limits": limits}, indent=1))
print(json.dumps({"runs": results, "limits": limits}, indent=1))
