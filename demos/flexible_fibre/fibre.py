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
# # A flexible fibre in Poiseuille flow (paper Table 4.8, Fig. 4.19)
#
# Runs one of the case files next to this script (default `bending.toml`: the paper's
# fibre geometry and flow at E = 370 Pa, density 1300, no damping, strongly coupled)
# until the fibre's end-to-end vector has turned by pi, then draws the pressure
# around the deformed fibre at a sequence of times, the end-to-end length and the
# coupling iterations. `paper.toml` and `undamped.toml` are the paper's E = 3.7 Pa;
# what they do is in docs/flexible-fibre.md.
#
# `python demos/flexible_fibre/fibre.py [case.toml]`, or as a notebook
# (`jupytext --to notebook demos/flexible_fibre/fibre.py`). About 20-40 minutes.
# With `FSI_DEMO_COARSE=1`: the first 4 s at dt = 0.1 s on a coarser far mesh (~20 s),
# into `results/fibre-<case>-coarse-mode` (what tests/test_demos.py runs).

# %%
import sys
from pathlib import Path

# run as a script: this file's folder; as a notebook: the notebook's folder (the cwd)
here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

case_file = Path(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1].endswith(".toml") \
    else here / "bending.toml"
coarse, (out,) = pc.start(f"fibre-{case_file.stem}", suffix="-coarse-mode")
from mpi4py import MPI  # noqa: E402

import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import fsi  # noqa: E402
from fsi.io import plots  # noqa: E402

COARSE = ["time.end=4.0", "time.dt=0.1", "mesh.size_far=0.003", "mesh.refine_distance=0.003",
          "output.every=10"]
case = fsi.load(case_file, COARSE if coarse else [])
summary = fsi.run_case(case, out, MPI.COMM_WORLD)

# %% [markdown]
# ## How far it turned, how it bent, what the coupling cost

# %%
ts = fsi.read_timeseries(out / "timeseries.csv")
turn = np.degrees(np.unwrap(np.arctan2(ts["end_to_end_y"], ts["end_to_end_x"])))
turn -= turn[0]
log = np.loadtxt(out / "coupling.csv", delimiter=",", skiprows=1, ndmin=2)
print(f"t = {ts['time'][-1]:g} s: end-to-end vector turned by {turn[-1]:.1f} deg; "
      f"smallest end-to-end / length {ts['end_to_end_ratio'].min():.3f}; "
      f"coupling iterations mean {log[:, 1].mean():.2f}, max {log[:, 1].max():.0f}")

fig = Figure(figsize=(6.4, 7.0))
FigureCanvasAgg(fig)
axes = fig.subplots(3, 1, sharex=True)
axes[0].plot(ts["time"], turn)
axes[0].set_ylabel("end-to-end turn [deg]")
axes[1].plot(ts["time"], ts["end_to_end_ratio"])
axes[1].set_ylabel("end-to-end / length")
axes[2].plot(log[:, 0], log[:, 1], lw=0.8)
axes[2].set_ylabel("coupling iterations")
axes[2].set_xlabel("time [s]")
for ax in axes:
    ax.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(out / "figures" / "fibre_turn.png", dpi=120)

# %% [markdown]
# ## Snapshot sequence (pyvista): pressure and the deformed fibre

# %%
print(plots.snapshot_sequence(out, n=9))
