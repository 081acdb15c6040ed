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
# # No lateral migration in Poiseuille flow (paper section 4.6, Table 4.6, Fig. 4.12)
#
# The paper's claim: a 0.5 mm square (density 1300 x 20) released at r = 5, 6 or 7 mm
# off the axis of Poiseuille flow (V_max = 6 mm/s) travels along the channel without
# moving sideways: in Stokes flow there is no inertia, so no Segre-Silberberg
# migration.
#
# `study.toml` over `case.toml` (rigid model, a window that follows the particle: an
# infinitely long channel). From the shell:
# `fsi study demos/lateral_migration/study.toml -o results/lateral_migration`; this
# notebook (or `python demos/lateral_migration/lateral_migration.py`) runs the same
# study (cases already done are skipped) and draws the figure. `FSI_DEMO_COARSE=1`:
# a seconds-long coarse version (the tests); `FSI_DEMO_OUTPUT`: where the results go
# (default `results/`).

# %%
import sys
from pathlib import Path

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

# off-screen drawing (before pyplot is imported) and the results directories
coarse, (out,) = pc.start("lateral_migration")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from IPython.display import Image, Markdown, display  # noqa: E402

# coarse: r = 5 and 7 mm, a 0.1 mm mesh at the square, three steps of 0.2 s
COARSE = ["mesh.size_near=0.0001", "mesh.size_far=0.004", "time.dt=0.2", "time.end=0.6"]
COARSE_VARY = {"particles.0.center": [[0.0, 0.005], [0.0, 0.007]]}
SIDE = 0.0005  # m, the square's side (case.toml)
print(f"results in {out}")

# %% [markdown]
# ## Run the study

# %%
rows = pc.run(here / "study.toml", out, coarse, COARSE, COARSE_VARY)
display(Markdown(pc.markdown_table(rows, ["case", "status", "steps", "wall_s",
                                       "max_lateral_drift", "mean_angular_velocity"])))
ts = {r["particles.0.center"][1]: pc.series(out, r["case"]) for r in rows}

# %% [markdown]
# ## Fig. 4.12: lateral position against the distance travelled
#
# Left as the paper draws it (the channel's half height on the scale); right the drift
# y - y0 in micrometres.

# %%
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.0))
for r0, s in ts.items():
    ax1.plot(1e3 * s["x"], 1e3 * s["y"], lw=2, label=f"r = {1e3 * r0:g} mm")
    ax2.plot(1e3 * s["x"], 1e6 * (s["y"] - s["y"][0]), lw=1.5, label=f"r = {1e3 * r0:g} mm")
ax1.set_ylim(0, 10)
ax1.set_ylabel("lateral position y [mm] (wall at 10 mm)")
ax1.set_title("0.5 mm square in Poiseuille flow (paper Fig. 4.12)")
ax2.set_ylabel("lateral drift y - y0 [micrometre]")
ax2.set_title(f"drift (the square's side is {1e6 * SIDE:g} micrometres)")
for ax in (ax1, ax2):
    ax.set_xlabel("distance travelled x [mm]")
    ax.grid(alpha=0.3)
    ax.legend()
fig.tight_layout()
display(Image(filename=str(pc.save(fig, out, "lateral_migration.png", coarse))))

# %% [markdown]
# ## Check: the drift as a fraction of the particle's size
#
# The largest |y - y0| over the run, and the net drift y(end) - y0, over the side.
# A square has a centre of symmetry, so in Stokes flow its lateral velocity can only
# oscillate with its orientation (and vanish on average over a quarter turn).

# %%
for r0, s in ts.items():
    drift = np.abs(s["y"] - s["y"][0]).max()
    print(f"r = {1e3 * r0:g} mm: travelled {1e3 * (s['x'][-1] - s['x'][0]):.1f} mm, "
          f"turned {np.degrees(abs(s['angle'][-1] - s['angle'][0])):.0f} deg; "
          f"max |y - y0| = {1e6 * drift:.3g} micrometres = {drift / SIDE:.2e} of the side; "
          f"net {1e6 * (s['y'][-1] - s['y'][0]):+.3g} micrometres")
assert all(r["status"] == "done" for r in rows)
assert max(r["max_lateral_drift"] for r in rows) < 0.01 * SIDE
