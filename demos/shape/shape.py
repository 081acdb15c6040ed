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
# # Effect of the particle's shape (paper section 4.3, Table 4.3, Figs. 4.5-4.6)
#
# The paper's claim: a rectangle turns faster than an ellipse of the same length
# (3 mm) and aspect ratio (3) in bounded double Couette flow (2h = 0.02 m, G = 0.15
# 1/s), the difference in angular velocity largest between about 70 and 110 degrees.
#
# `study.toml` over `case.toml` (rigid model). From the shell:
# `fsi study demos/shape/study.toml -o results/shape`; this notebook (or
# `python demos/shape/shape.py`) runs the same study (cases already done are skipped)
# and draws the figures. `FSI_DEMO_COARSE=1`: a seconds-long coarse version (the
# tests); `FSI_DEMO_OUTPUT`: where the results go (default `results/`).

# %%
import sys
from pathlib import Path

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

# off-screen drawing (before pyplot is imported) and the results directories
coarse, (out,) = pc.start("shape")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from IPython.display import Image, Markdown, display  # noqa: E402

# coarse: a 0.25 mm mesh at the particle, three steps of 1 s
COARSE = ["mesh.size_near=0.00025", "mesh.size_far=0.004", "time.dt=1.0", "time.end=3.0",
          "time.stop_after_turn=0", "output.every=1"]
print(f"results in {out}")

# %% [markdown]
# ## Run the study

# %%
rows = pc.run(here / "study.toml", out, coarse, COARSE)
display(Markdown(pc.markdown_table(rows, ["case", "status", "steps", "wall_s",
                                       "half_turn_time", "mean_angular_velocity"])))
ell, rect = pc.series(out, "shape=ellipse"), pc.series(out, "shape=rectangle")

# %% [markdown]
# ## Fig. 4.5: angle against time; and the angular velocity along the orbit

# %%
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.0))
for ts, label in ((ell, "ellipse"), (rect, "rectangle")):
    ax1.plot(ts["time"], -np.degrees(ts["angle"]), lw=2, label=label)
    ax2.plot(-np.degrees(ts["angle"]), -ts["angular_velocity"], lw=2, label=label)
ax1.set_xlabel("time [s]")
ax1.set_ylabel("angle turned (clockwise) [deg]")
ax1.set_title("3 mm, aspect 3, 2h = 0.02 m (paper Fig. 4.5)")
ax2.set_xlabel("angle turned [deg]")
ax2.set_ylabel("clockwise angular velocity [rad/s]")
ax2.set_title("angular velocity along the orbit")
ax2.axvspan(70, 110, color="0.9", label="paper: 70-110 deg")
for ax in (ax1, ax2):
    ax.grid(alpha=0.3)
    ax.legend()
fig.tight_layout()
display(Image(filename=str(pc.save(fig, out, "shape_angle.png", coarse))))

# %% [markdown]
# ## Fig. 4.6: the two particles at the same times (pressure around them)

# %%
snap = pc.snapshots([("ellipse", out / "cases" / "shape=ellipse"),
                  ("rectangle", out / "cases" / "shape=rectangle")],
                 5, out / "figures" / "shape_snapshots.png", 0.003, coarse)
if snap is not None:
    display(Image(filename=str(snap)))

# %% [markdown]
# ## Check: which turns faster, and where in the orbit
#
# The angular velocities compared at the same angle turned (0..180 degrees): the
# angle where the rectangle's exceeds the ellipse's the most, and the range where the
# difference is above half of that. Coarse run (three steps): the mean angular
# velocities at the start of the orbit.

# %%
w_e, w_r = (r["mean_angular_velocity"] for r in rows)
print(f"mean angular velocity: ellipse {w_e:.4g}, rectangle {w_r:.4g} rad/s")
if not coarse:
    t_e, t_r = (r["half_turn_time"] for r in rows)
    print(f"half-turn time: ellipse {t_e:.2f} s, rectangle {t_r:.2f} s; "
          f"ellipse / rectangle = {t_e / t_r:.3f}")
    phi = np.linspace(0.0, 180.0, 721)
    # from the first step on (the t = 0 row is the particle at rest, before release)
    we = np.interp(phi, -np.degrees(ell["angle"][1:]), -ell["angular_velocity"][1:])
    wr = np.interp(phi, -np.degrees(rect["angle"][1:]), -rect["angular_velocity"][1:])
    d = wr - we
    k, j = int(np.argmax(np.abs(d))), int(np.argmin(d))
    faster = phi[d > 0]
    inner = phi[(d < 0)]
    print(f"rectangle - ellipse angular velocity: largest |difference| {d[k]:+.4g} rad/s "
          f"({100 * d[k] / we[k]:+.0f} % of the ellipse's) at {phi[k]:.1f} deg; "
          f"the rectangle is faster for 0-{faster[faster < 90].max():.0f} and "
          f"{faster[faster > 90].min():.0f}-180 deg, slower for {inner.min():.0f}-"
          f"{inner.max():.0f} deg (most: {d[j]:+.4g} rad/s, {100 * d[j] / we[j]:+.0f} %, "
          f"at {phi[j]:.1f} deg)")
    m = int(np.argmax(d))
    print(f"  largest where the rectangle is faster: {d[m]:+.4g} rad/s "
          f"({100 * d[m] / we[m]:+.0f} %) at {phi[m]:.1f} deg")
    tt_e = np.interp(phi, -np.degrees(ell["angle"]), ell["time"])
    tt_r = np.interp(phi, -np.degrees(rect["angle"]), rect["time"])
    gap = tt_e - tt_r
    for a in (45, 70, 110, 180):
        print(f"  time lag of the ellipse at {a} deg: {np.interp(a, phi, gap):.2f} s")
    assert t_r < t_e
assert all(r["status"] == "done" for r in rows)
assert abs(w_r) > abs(w_e)  # the rectangle turns faster (also at the start)
