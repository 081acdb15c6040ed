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
# # Jeffery's orbit (paper Table 4.1, Fig. 4.2)
#
# A rigid ellipse (long axis 9 mm, aspect ratio 3, density 1300 kg/m^3) in double
# Couette flow (shear rate 0.15 1/s, viscosity 17 Pa s) in the "unbounded" channel
# 2h = 0.36 m, forty long axes tall. Jeffery (1922) predicts the orbit
# phi(t) = atan(r tan(gamma t / (r + 1/r))) and a half turn in pi (r + 1/r) / gamma.
#
# Runs as a script (`python demos/jeffery/jeffery.py [case.toml]`) or as a notebook
# (`make lab` opens this file as one). In a notebook the run shows a progress bar and the
# pressure is a scene you can turn and zoom (where pyvista's trame backend is installed;
# a static picture elsewhere). With `FSI_DEMO_COARSE=1` it runs a coarse version
# (dt = 1 s, far mesh size 3 cm: ~10 s, half turn +0.7 %) into
# `results/jeffery-<case>-coarse-mode` (what tests/test_demos.py runs).

# %%
import sys
from pathlib import Path

# run as a script: this file's folder; as a notebook: the notebook's folder (the cwd)
here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

case_file = Path(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1].endswith(".toml") \
    else here / "coarse.toml"
coarse, (out,) = pc.start(f"jeffery-{case_file.stem}", suffix="-coarse-mode")
from mpi4py import MPI  # noqa: E402

import pyvista as pv  # noqa: E402

import fsi  # noqa: E402
from fsi.io import plots, scenes  # noqa: E402

COARSE = ["time.dt=1.0", "mesh.size_far=0.03"]
case = fsi.load(case_file, COARSE if coarse else [])
summary = fsi.run_case(case, out, MPI.COMM_WORLD)

# %% [markdown]
# ## Angle against Jeffery's curve

# %%
ts = fsi.read_timeseries(out / "timeseries.csv")
r, gamma = case.particles[0].aspect_ratio, case.shear_rate
got, exact, dev = plots.jeffery_comparison(ts["time"], ts["angle"], r, gamma)
print(f"half turn {got:.4f} s, Jeffery {exact:.4f} s, error {100 * (got / exact - 1):+.3f} %")
print(f"largest angle deviation from Jeffery's curve: {dev:.3f} deg")
assert abs(got / exact - 1) < 0.01, "the half turn is over 1 % off Jeffery's"

# %% [markdown]
# ## Pressure around the particle (pyvista)

# %%
last = sorted((out / "fields").glob("fluid_*_r0.vtu"))[-1]
grid = pv.read(last)
c = ts["x"][-1], ts["y"][-1]
box = grid.clip_box([c[0] - 0.02, c[0] + 0.02, c[1] - 0.012, c[1] + 0.012, -1, 1], invert=False)
with plots.quiet_vtk():  # no "bad X server connection" warning off screen
    plotter = pv.Plotter(off_screen=True, window_size=[900, 540])
    plotter.add_mesh(box, scalars="pressure", cmap="coolwarm", show_edges=False)
    plotter.add_mesh(box.extract_all_edges(), color="k", opacity=0.15)
    plotter.view_xy()
    scenes.show(plotter, out / "figures" / "pressure_mesh.png")  # saved, and shown
print("figures in", out / "figures")
