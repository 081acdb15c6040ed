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
# # A run you drive: `fsi.Simulation` step by step
#
# The Table 4.1 ellipse in a small channel (2h = 2 cm), run in pieces: `sim.run(end=...)`
# goes on from where the last call stopped, `sim.state` is where it is now, `sim.fields()`
# the fluid as a pyvista mesh, and `sim.set_flow(wall_speed=...)` changes the walls'
# speed between calls (Stokes flow is linear: twice the speed turns it twice as fast).
# A `LiveFigure` redraws the angle every few steps. Nothing is written to disk.

# %%
import sys
from pathlib import Path

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

coarse, _ = pc.start("driven")
import pyvista as pv  # noqa: E402

import fsi  # noqa: E402
from fsi.io import plots, scenes  # noqa: E402
from fsi.io.live import LiveFigure  # noqa: E402

SMALL = ["channel.length=0.04", "channel.height=0.02", "mesh.size_near=0.0008",
         "mesh.size_far=0.004", "mesh.refine_distance=0.004", "time.dt=0.5",
         "flow.wall_speed=0.0015"]  # shear rate 0.15 1/s, as in the wide channel
case = fsi.load(here / "coarse.toml", SMALL)
sim = fsi.Simulation(case)
live = LiveFigure(("angle", "angular_velocity"), every=2)

# %%
sim.run(end=1.5, on_step=live)
earlier = sim.state
sim.run(end=2.0, on_step=live)
before = sim.state
print(before.t, before.step, before.particles[0])

# %% [markdown]
# Twice the wall speed from here on. The fluid's forces on the ellipse held still double
# at once (Stokes flow is linear: tests/test_driven_run.py), and so does its turn over
# the next step: the step after the change holds the fluid's loads rather than
# extrapolating them from the meshes of the slower flow (measured: 2.01 times the step
# before; the rest is the angle's change of Jeffery's rate).

# %%
sim.set_flow(wall_speed=2 * case.flow.wall_speed)
sim.run(end=2.5, on_step=live)
after = sim.state
ratio = (after.particles[0].angle - before.particles[0].angle) / (
    before.particles[0].angle - earlier.particles[0].angle)
print(f"t = {after.t:g} s, step {after.step}: turn over the step x {ratio:.2f}")
assert abs(ratio - 2.0) < 0.03, ratio
sim.run(end=6.0, on_step=live)
print(f"t = {sim.state.t:g} s: turned to {sim.state.particles[0].angle:.3f} rad")

# %% [markdown]
# The fluid now, as a pyvista mesh (turn and zoom it in JupyterLab with `make lab`).

# %%
grid = sim.fields()
grid["speed"] = (grid["velocity"] ** 2).sum(axis=1) ** 0.5
with plots.quiet_vtk():
    plotter = pv.Plotter(off_screen=True, window_size=[800, 420])
    plotter.add_mesh(grid, scalars="speed", cmap="viridis")
    plotter.view_xy()
    scenes.show(plotter)
sim.close()
