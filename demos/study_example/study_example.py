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
# # A parameter study from a notebook
#
# A circle and an aspect-2 ellipse (rigid, 6 mm) in double Couette flow,
# `study.toml` over `case.toml`, run with `fsi.run_study`: the cases run side by
# side, each in its own process, and a rerun skips the cases already done. The same
# from the shell: `fsi study demos/study_example/study.toml -o results/study_example`.
#
# Open it as a notebook with jupytext (`jupytext --to notebook study_example.py`), or
# run it as a script. `FSI_DEMO_COARSE=1` runs a seconds-long coarse version (the
# tests do); `FSI_DEMO_OUTPUT` chooses where the results go (default `results/`).

# %%
import sys
from pathlib import Path

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

# off-screen drawing, pyvista's images kept in the notebook, and the results directory
coarse, (out,) = pc.start("study_example")
import pyvista as pv  # noqa: E402
from IPython.display import Image, Markdown, display  # noqa: E402

import fsi  # noqa: E402

# coarse: a 1 mm mesh at the particle, three steps of 0.5 s
overrides = ["mesh.size_near=0.001", "mesh.size_far=0.005", "mesh.refine_distance=0.005",
             "time.dt=0.5", "time.end=1.5", "output.every=1"] if coarse else []
shear_rate = fsi.load(here / "case.toml").shear_rate
print(f"shear rate {shear_rate:g} 1/s; results in {out}")

# %% [markdown]
# ## Run the study

# %%
rows = fsi.run_study(here / "study.toml", out, jobs=2, overrides=overrides)
keys = ["case", "status", "steps", "end_time", "wall_s", "mean_angular_velocity",
        "max_lateral_drift"]


def cell(v: object) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


display(Markdown("\n".join(
    ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    + ["| " + " | ".join(cell(r[k]) for k in keys) + " |" for r in rows])))

# %% [markdown]
# ## The pressure around the ellipse at the last output step

# %%
fields = sorted((out / "cases" / "aspect_ratio=2" / "fields").glob("fluid_*_r0.vtu"))
grid = pv.read(fields[-1])
box = grid.clip_box([-0.009, 0.009, -0.006, 0.006, -1.0, 1.0], invert=False)
plotter = pv.Plotter(window_size=(700, 450))
plotter.add_mesh(box, scalars="pressure", cmap="coolwarm", lighting=False,
                 scalar_bar_args={"title": "pressure [Pa]"})
plotter.view_xy()
plotter.enable_parallel_projection()
plotter.show()

# %%
display(Image(filename=str(out / "figures" / "angle.png")))

# %% [markdown]
# ## Check: the rotation rates
#
# In simple shear of rate G a free circle turns at -G/2 (clockwise); an ellipse of
# aspect ratio r lying along the flow starts at Jeffery's -G/(r^2 + 1), slower. The
# channel walls (2h = 5 particle lengths) slow both a little.

# %%
rate = {r["particles.0.aspect_ratio"]: r["mean_angular_velocity"] for r in rows}
print(f"circle {rate[1.0]:.4g} rad/s (free: {-shear_rate / 2:.4g}); "
      f"ellipse {rate[2.0]:.4g} rad/s (Jeffery at the start: {-shear_rate / 5:.4g})")
assert all(r["status"] == "done" for r in rows)
assert abs(rate[1.0] / (-shear_rate / 2) - 1) < 0.1
assert -shear_rate / 2 < rate[2.0] < 0 and abs(rate[2.0]) < abs(rate[1.0])
