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
# # Two particles in Couette flow (paper section 4.7, Table 4.7, Figs. 4.13-4.17)
#
# The paper's claims, for two 3 mm squares in bounded double Couette flow (2h = 0.02 m,
# G = 0.15 1/s): they drift apart vertically, the vertical separation growing until
# about 70 s; the horizontal separation grows without end (they sit in layers of
# different speed); at first each turns more slowly than a square alone, and after
# about 60 s at the same rate.
#
# `study.toml` over `two.toml`: the two squares point-symmetric about the channel
# centre, 5 mm apart in y, (1) side by side at x = 0 and (2) 12 mm apart in x and
# approaching; `study_single.toml` over `single.toml`: the square alone at the upper
# one's start (in the 0.2 m window, and in a 0.1 m one as a check). Rigid model. By the
# symmetry of double Couette flow, y1 + y2 = 0 and x1 + x2 = 0 for all time: the
# notebook checks it to 1e-3 of the side. From the shell:
# `fsi study demos/two_particles/study.toml -o results/two_particles` and
# `fsi study demos/two_particles/study_single.toml -o results/two_particles-single`;
# this notebook (or `python demos/two_particles/two_particles.py`) runs both (cases
# already done are skipped) and draws the figures. `FSI_DEMO_COARSE=1`: a seconds-long
# coarse version (the tests); `FSI_DEMO_OUTPUT`: where the results go (default
# `results/`).

# %%
import sys
from pathlib import Path

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

# off-screen drawing (before pyplot is imported) and the results directories
coarse, (out, out_single) = pc.start("two_particles", "two_particles-single")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from IPython.display import Image, Markdown, display  # noqa: E402

# coarse: the 5 mm pair and its single square, a 0.3 mm mesh, a 0.06 m window, three
# steps of 1 s
COARSE = ["mesh.size_near=0.0003", "mesh.size_far=0.004", "channel.length=0.06",
          "time.dt=1.0", "time.end=3.0", "output.every=1"]
COARSE_VARY = {"particles.0.center": [[0.0, -0.0025]], "particles.1.center": [[0.0, 0.0025]]}
COARSE_SINGLE = {"channel.length": [0.06]}
SIDE = 0.003  # m
print(f"results in {out}, {out_single}")

# %% [markdown]
# ## Run the studies

# %%
keys = ["case", "status", "steps", "wall_s", "mean_angular_velocity", "max_lateral_drift"]
rows = pc.run(here / "study.toml", out, coarse, COARSE, COARSE_VARY)
display(Markdown(pc.markdown_table(rows, keys)))
rows_single = pc.run(here / "study_single.toml", out_single, coarse, COARSE, COARSE_SINGLE)
display(Markdown(pc.markdown_table(rows_single, keys)))
alone = pc.series(out_single, rows_single[0]["case"])  # the 0.2 m window (0.06 coarse)
pairs = []  # (label, particle 1, particle 2)
for r in rows:
    x2 = r["particles.1.center"][0]
    label = "side by side" if x2 == 0 else f"approaching from dx = {2e3 * abs(x2):g} mm"
    pairs.append((label, pc.series(out, r["case"], 0), pc.series(out, r["case"], 1)))


# %% [markdown]
# ## Figs. 4.13-4.14: the two squares and the pressure around them

# %%
shown = [(p[0], out / "cases" / r["case"]) for p, r in zip(pairs, rows, strict=True)]
snap = pc.snapshots(shown, 4, out / "figures" / "two_particles_snapshots.png", 0.012, coarse,
                    t_max=30.0)
if snap is not None:
    display(Image(filename=str(snap)))

# %% [markdown]
# ## Figs. 4.15-4.17: vertical and horizontal positions, angular velocity

# %%
fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
for (label, p1, p2), ls in zip(pairs, ("-", "--"), strict=False):
    axes[0].plot(p1["time"], 1e3 * p1["y"], ls, color="C0", label=f"particle 1, {label}")
    axes[0].plot(p2["time"], 1e3 * p2["y"], ls, color="C1", label=f"particle 2, {label}")
    axes[1].plot(p1["time"], 1e3 * p1["x"], ls, color="C0", label=f"particle 1, {label}")
    axes[1].plot(p2["time"], 1e3 * p2["x"], ls, color="C1", label=f"particle 2, {label}")
    axes[2].plot(p2["time"][1:], -p2["angular_velocity"][1:], ls, color="C1",
                 label=f"particle 2, {label}")
axes[0].plot(alone["time"], 1e3 * alone["y"], color="0.5", lw=1, label="the square alone")
axes[2].plot(alone["time"][1:], -alone["angular_velocity"][1:], color="0.5",
             label="the square alone")
axes[0].set_ylabel("vertical position y [mm] (Fig. 4.15)")
axes[1].set_ylabel("horizontal position x [mm] (Fig. 4.16)")
axes[2].set_ylabel("clockwise angular velocity [rad/s] (Fig. 4.17)")
for ax in axes:
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="x-small")
fig.suptitle("two 3 mm squares in double Couette flow, 2h = 0.02 m, G = 0.15 1/s")
fig.tight_layout()
display(Image(filename=str(pc.save(fig, out, "two_particles.png", coarse))))

# %% [markdown]
# ## Check: separation, rotation against the single square, symmetry
#
# Vertical separation dy = y2 - y1: start, smallest, largest (and when), end; the mean
# angular velocity of particle 2 over the first 20 s and the last 20 s against the
# square alone; and the symmetry y1 + y2 = 0 to 1e-3 of the side (x1 + x2 = 0 to 1e-2)
# over the whole run.

# %%
for label, p1, p2 in pairs:
    t = p1["time"]
    dy, dx = p2["y"] - p1["y"], p2["x"] - p1["x"]
    lo, hi = int(np.argmin(dy)), int(np.argmax(dy))
    n = min(len(t), len(alone["time"]))
    early, late = t[:n] <= 20.0, t[:n] >= t[n - 1] - 20.0
    w2, w1 = p2["angular_velocity"][:n], alone["angular_velocity"][:n]
    sym_y = np.abs(p1["y"] + p2["y"]).max() / SIDE
    sym_x = np.abs(p1["x"] + p2["x"]).max() / SIDE
    print(f"{label}: dy {1e3 * dy[0]:.3f} mm at t = 0, smallest {1e3 * dy[lo]:.3f} mm at "
          f"t = {t[lo]:g} s, largest {1e3 * dy[hi]:.3f} mm at t = {t[hi]:g} s, "
          f"{1e3 * dy[-1]:.3f} mm at t = {t[-1]:g} s; "
          f"dx {1e3 * dx[0]:.1f} -> {1e3 * dx[-1]:.1f} mm")
    print(f"   angular velocity, particle 2 / alone: first 20 s "
          f"{w2[early].mean() / w1[early].mean():.4f}, last 20 s "
          f"{w2[late].mean() / w1[late].mean():.4f}; "
          f"symmetry max|y1 + y2| = {sym_y:.2e}, max|x1 + x2| = {sym_x:.2e} of the side")
    assert sym_y < 1e-3 and sym_x < 1e-2
if len(rows_single) > 1:
    # the first 20 s: the square (0.375 mm/s) is then > 2 channel heights from the ends
    # of the 0.1 m window too
    other = pc.series(out_single, rows_single[1]["case"])
    n = min(len(alone["time"]), len(other["time"]))
    first = alone["time"][:n] <= 20.0
    dw = np.abs(alone["angular_velocity"][:n] - other["angular_velocity"][:n])[first].max()
    dyy = np.abs(alone["y"][:n] - other["y"][:n])[first].max()
    print(f"the square alone, window {rows_single[0]['channel.length']:g} m vs "
          f"{rows_single[1]['channel.length']:g} m over the first 20 s: max |w difference| "
          f"{dw:.2e} rad/s, max |y difference| {1e6 * dyy:.3g} micrometres; y drift alone "
          f"over the run {1e6 * (alone['y'][-1] - alone['y'][0]):+.3g} micrometres")
assert all(r["status"] == "done" for r in rows + rows_single)
