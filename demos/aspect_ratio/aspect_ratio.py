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
# # Effect of the aspect ratio (paper section 4.4, Table 4.4, Figs. 4.7-4.8)
#
# The paper's claim: of two rectangles with the same 3 mm long axis in bounded double
# Couette flow (2h = 0.02 m, G = 0.15 1/s), the one of aspect ratio 9 turns faster
# than the one of aspect ratio 3. Jeffery's theory for ellipses says the opposite:
# the half period pi (r + 1/r) / G grows with r (69.8 s at r = 3, 190 s at r = 9),
# because a slender body lying along the flow feels almost no torque. This study runs
# the paper's rectangles and, beside them, ellipses.
#
# `study.toml` over `case.toml` (rigid model). From the shell:
# `fsi study demos/aspect_ratio/study.toml -o results/aspect_ratio`; this notebook
# (or `python demos/aspect_ratio/aspect_ratio.py`) runs the same study (cases already
# done are skipped) and draws the figures. `FSI_DEMO_COARSE=1`: a seconds-long coarse
# version (the tests); `FSI_DEMO_OUTPUT`: where the results go (default `results/`).

# %%
import sys
from pathlib import Path

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

# off-screen drawing (before pyplot is imported) and the results directories
coarse, (out,) = pc.start("aspect_ratio")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from IPython.display import Image, Markdown, display  # noqa: E402

from fsi.physics import theory  # noqa: E402

# coarse: the ellipses only, a 0.15 mm mesh at the particle (2 edges across the
# aspect-9 one), three steps of 1 s
COARSE = ["mesh.size_near=0.00015", "mesh.size_far=0.004", "time.dt=1.0", "time.end=3.0",
          "time.stop_after_turn=0", "output.every=1"]
COARSE_VARY = {"particles.0.shape": ["ellipse"], "particles.0.aspect_ratio": [3.0, 9.0]}
print(f"results in {out}")

# %% [markdown]
# ## Run the study

# %%
rows = pc.run(here / "study.toml", out, coarse, COARSE, COARSE_VARY)
display(Markdown(pc.markdown_table(rows, ["case", "status", "steps", "wall_s",
                                       "half_turn_time", "mean_angular_velocity"])))
ts = {(r["particles.0.shape"], r["particles.0.aspect_ratio"]): pc.series(out, r["case"])
      for r in rows}

# %% [markdown]
# ## Fig. 4.7: angle against time (rectangles, the paper's; ellipses, added)

# %%
G = 0.15
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.0))
for (shape, r), s in ts.items():
    style = "-" if shape == "rectangle" else "--"
    ax1.plot(s["time"], -np.degrees(s["angle"]), style, lw=2, label=f"{shape}, re = {r:g}")
    ax2.plot(-np.degrees(s["angle"][1:]), -s["angular_velocity"][1:], style, lw=2,
             label=f"{shape}, re = {r:g}")
for r in (3.0, 9.0):
    t = np.linspace(0.0, 1.05 * theory.jeffery_half_period(r, G), 300)
    ax1.plot(t, -np.degrees(theory.jeffery_angle(t, r, G)), ":", color="0.4", lw=1,
             label=f"Jeffery, unbounded, re = {r:g}")
ax1.set_xlabel("time [s]")
ax1.set_ylabel("angle turned (clockwise) [deg]")
ax1.set_title("3 mm long axis, 2h = 0.02 m (paper Fig. 4.7)")
ax1.set_ylim(0, 200)
ax2.set_xlabel("angle turned [deg]")
ax2.set_ylabel("clockwise angular velocity [rad/s]")
ax2.set_yscale("log")
ax2.set_title("angular velocity along the orbit")
for ax in (ax1, ax2):
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
fig.tight_layout()
display(Image(filename=str(pc.save(fig, out, "aspect_ratio_angle.png", coarse))))

# %% [markdown]
# ## Fig. 4.8: the rectangles at the same times

# %%
cases = [(f"{s}, re {r:g}", out / "cases" / c["case"])
         for (s, r), c in zip(ts, rows, strict=True) if s == "rectangle" or coarse]
snap = pc.snapshots(cases, 5, out / "figures" / "aspect_ratio_snapshots.png", 0.003, coarse)
if snap is not None:
    display(Image(filename=str(snap)))

# %% [markdown]
# ## Check: which aspect ratio turns faster
#
# Full run: half-turn times of the four, and the ellipses against Jeffery's. Coarse run
# (three steps from the aligned start): the mean angular velocities; aligned with the
# flow an ellipse turns at about G / (r^2 + 1), ten times slower at r = 9 than at r = 3.

# %%
rate = {k: r["mean_angular_velocity"] for k, r in zip(ts, rows, strict=True)}
print("mean angular velocity [rad/s]: "
      + ", ".join(f"{s} {r:g}: {w:.4g}" for (s, r), w in rate.items()))
if not coarse:
    half = {k: r["half_turn_time"] for k, r in zip(ts, rows, strict=True)}
    for (s, r), t in half.items():
        extra = (f" (Jeffery unbounded {theory.jeffery_half_period(r, G):.1f} s)"
                 if s == "ellipse" else "")
        print(f"half-turn time {s} re = {r:g}: {t:.2f} s{extra}")
    for s in ("rectangle", "ellipse"):
        print(f"{s}: re 9 / re 3 half-turn time = {half[(s, 9.0)] / half[(s, 3.0)]:.3f}")
    assert half[("ellipse", 9.0)] > half[("ellipse", 3.0)]
assert all(r["status"] == "done" for r in rows)
assert abs(rate[("ellipse", 9.0)]) < 0.5 * abs(rate[("ellipse", 3.0)])
