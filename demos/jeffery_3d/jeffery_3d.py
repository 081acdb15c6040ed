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
# # Jeffery's orbits in 3D
#
# A prolate spheroid (length 2 mm, aspect ratio 2, density 1300 kg/m^3) at the centre
# of a 16 mm box of double Couette flow (shear rate G = 1 1/s, viscosity 10 Pa s),
# started with its axis along [1, 1, 1], off the flow-gradient plane. Jeffery (1922):
# the axis p runs around a closed orbit, dp/dt = B p - (p . B p) p with B = Omega +
# lambda E, lambda = (r^2 - 1) / (r^2 + 1), with the period 2 pi (r + 1/r) / G =
# 15.71 s and the orbit constant C = sqrt(p_x^2 / r^2 + p_y^2) / |p_z| fixed.
#
# Runs as a script (`python demos/jeffery_3d/jeffery_3d.py [case.toml]`) or as a
# notebook (`make lab`). The full case is one period at 79 steps (about 30 minutes
# on one core); `FSI_DEMO_COARSE=1` runs one step of 0.25 s on a coarser mesh (what
# tests/test_demos.py runs).

# %%
import sys
from pathlib import Path

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

case_file = Path(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1].endswith(".toml") \
    else here / "spheroid.toml"
coarse, (out,) = pc.start(f"jeffery3d-{case_file.stem}", suffix="-coarse-mode")
from mpi4py import MPI  # noqa: E402

import numpy as np  # noqa: E402
import pyvista as pv  # noqa: E402

import fsi  # noqa: E402
from fsi.io import plots, scenes  # noqa: E402
from fsi.physics import theory  # noqa: E402

COARSE = ["mesh.size_near=0.00025", "time.dt=0.25", "time.end=0.25", "output.every=1"]
case = fsi.load(case_file, COARSE if coarse else [])
summary = fsi.run_case(case, out, MPI.COMM_WORLD)

# %% [markdown]
# ## The axis against Jeffery's orbit

# %%
ts = fsi.read_timeseries(out / "timeseries.csv")
r, G = case.particles[0].aspect_ratio, case.shear_rate
p = np.column_stack([ts["px"], ts["py"], ts["pz"]])
exact = theory.jeffery_axis(ts["time"], p[0], r, G)
angle = np.degrees(np.arccos(np.clip(np.sum(p * exact, axis=1), -1.0, 1.0)))
half = ts["time"] <= 0.5 * theory.jeffery_period(r, G) + 1e-9
C = ts["orbit_constant"]
drift = np.abs(C / C[0] - 1.0).max()
print(f"{len(ts['time']) - 1} steps to t = {ts['time'][-1]:g} s: the axis at most "
      f"{angle[half].max():.3f} deg from Jeffery's over the first half period "
      f"({angle.max():.3f} deg in all), the orbit constant {C[0]:.4f} moved by "
      f"{100 * drift:.3f} %")
assert angle[half].max() < 1.0, "the axis is over 1 degree off Jeffery's orbit"

# %% [markdown]
# ## Pressure on the mid-plane z = 0 around the spheroid (pyvista)

# %%
last = sorted((out / "fields").glob("fluid_*_r0.vtu"))[-1]
grid = pv.read(last)
cut = grid.slice(normal="z", origin=(0.0, 0.0, 0.0))
near = cut.clip_box([-0.003, 0.003, -0.003, 0.003, -1, 1], invert=False)
with plots.quiet_vtk():  # no "bad X server connection" warning off screen
    plotter = pv.Plotter(off_screen=True, window_size=[900, 640])
    plotter.add_mesh(near, scalars="pressure", cmap="coolwarm")
    plotter.add_mesh(near.extract_all_edges(), color="k", opacity=0.15)
    plotter.view_xy()
    scenes.show(plotter, out / "figures" / "pressure_midplane.png")
print("figures in", out / "figures")
