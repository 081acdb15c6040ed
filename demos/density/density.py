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
# # Role of the particle's density (paper section 4.5, Table 4.5, Fig. 4.10)
#
# The paper's claims, for the 9 mm aspect-3 rectangle in bounded double Couette flow
# (2h = 0.02 m, G = 0.15 1/s) at nine densities 1300 x {1 ... 1000} kg/m^3, dt = 0.03 s:
# the angle is about the same up to 1300 x 75; the heaviest particles (x 500, x 1000)
# turn slower at first and faster than the light ones "from about 20 s until they
# rotate to 180 degrees"; the angular acceleration of the 1300 kg/m^3 particle
# "oscillates intensely", which the paper reads as a slight instability.
#
# The physical scale: a particle relaxes to the flow in m/R, its mass over its
# hydrodynamic resistance, here <= 0.07 s even at 1300 x 1000 (the svk runs print
# 3 m/R). After that, in Stokes flow its motion is fixed
# by the flow alone.
#
# Three studies over `case.toml`:
# - `study.toml`: rigid model, the nine densities, dt = 0.03 s, 0-6 s (Fig. 4.10 a-c);
# - `study_long.toml`: rigid, 1300 x {1, 75, 1000}, dt = 0.25 s, to the half turn;
# - `study_svk.toml`: the paper's own model (svk, E = 37 GPa, zeta = 0) at dt = 0.03 s,
#   coupled strongly (fsi) and explicitly (the paper's scheme), 1300 x {1, 100, 1000}.
#
# From the shell: `fsi study demos/density/study.toml -o results/density` (and
# `study_long.toml -o results/density-long`, `study_svk.toml -o results/density-svk`);
# this notebook (or `python demos/density/density.py`) runs the three (cases already
# done are skipped) and draws the figures. `FSI_DEMO_COARSE=1`: a seconds-long coarse
# version (the tests); `FSI_DEMO_OUTPUT`: where the results go (default `results/`).

# %%
import sys
from pathlib import Path

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

# off-screen drawing (before pyplot is imported) and the results directories
coarse, (out, out_long, out_svk) = pc.start("density", "density-long", "density-svk")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from IPython.display import Image, Markdown, display  # noqa: E402

# coarse: the lightest and the heaviest, a 1 mm mesh, the paper's 0-6 s in steps of
# 0.1 s (2 s a case); svk: the two schemes at 1300 kg/m^3, two steps of the paper's 0.03 s
COARSE = ["mesh.size_near=0.001", "mesh.size_far=0.004", "time.dt=0.1", "time.end=6.0",
          "time.stop_after_turn=0"]
COARSE_VARY = {"particles.0.density": [1300.0, 1300000.0]}
COARSE_SVK = ["mesh.size_near=0.001", "mesh.size_far=0.004", "mesh.solid_size=0.001",
              "time.end=0.06"]
COARSE_SVK_VARY = {"coupling.scheme": ["strong", "explicit"],
                   "particles.0.density": [1300.0]}
print(f"results in {out}, {out_long}, {out_svk}")

# %% [markdown]
# ## Run the studies

# %%
keys = ["case", "status", "steps", "end_time", "wall_s", "half_turn_time",
        "mean_angular_velocity", "mean_coupling_iterations", "message"]
rows = pc.run(here / "study.toml", out, coarse, COARSE, COARSE_VARY)
display(Markdown(pc.markdown_table(rows, keys[:-2])))
if not coarse:
    rows_long = pc.run(here / "study_long.toml", out_long, coarse, COARSE)
    display(Markdown(pc.markdown_table(rows_long, keys[:-2])))
rows_svk = pc.run(here / "study_svk.toml", out_svk, coarse, COARSE_SVK, COARSE_SVK_VARY)
display(Markdown(pc.markdown_table(rows_svk, keys)))

# %% [markdown]
# ## Fig. 4.10 a-c: angle, angular velocity, angular acceleration (rigid, dt = 0.03 s)

# %%
dens = [r["particles.0.density"] for r in rows]
ts = {d: pc.series(out, r["case"]) for d, r in zip(dens, rows, strict=True)}
fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
colors = plt.cm.viridis(np.linspace(0, 0.95, len(dens)))
for (d, s), c in zip(ts.items(), colors, strict=True):
    label = f"1300 x {d / 1300:g}"
    axes[0].plot(s["time"], -np.degrees(s["angle"]), color=c, lw=1.5, label=label)
    axes[1].plot(s["time"], -s["angular_velocity"], color=c, lw=1.5, label=label)
    axes[2].plot(s["time"][1:], -s["angular_acceleration"][1:], color=c, lw=1.5, label=label)
for ax, what in zip(axes, ("(a) angle turned (clockwise) [deg]",
                           "(b) clockwise angular velocity [rad/s]",
                           "(c) clockwise angular acceleration [rad/s^2]"), strict=True):
    ax.set_xlabel("time [s]")
    ax.set_ylabel(what)
    ax.grid(alpha=0.3)
axes[2].set_yscale("symlog", linthresh=1e-4)
axes[0].legend(fontsize="x-small", title="density [kg/m^3]")
fig.suptitle("9 mm rectangle, aspect 3, 2h = 0.02 m, rigid, dt = 0.03 s (paper Fig. 4.10)")
fig.tight_layout()
display(Image(filename=str(pc.save(fig, out, "density_fig_4_10.png", coarse))))

# %% [markdown]
# ## The whole half turn (rigid, dt = 0.25 s) and the svk model's two couplings

# %%
fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
if not coarse:
    for r in rows_long:
        s = pc.series(out_long, r["case"])
        d = r["particles.0.density"]
        axes[0].plot(s["time"], -np.degrees(s["angle"]), lw=1.5, label=f"1300 x {d / 1300:g}")
        axes[1].plot(s["time"], -s["angular_velocity"], lw=1.5, label=f"1300 x {d / 1300:g}")
    axes[0].set_title("rigid, dt = 0.25 s, to the half turn")
    axes[0].set_ylabel("angle turned [deg]")
    axes[1].set_ylabel("clockwise angular velocity [rad/s]")
for r in rows_svk:
    s = pc.series(out_svk, r["case"])
    d = r["particles.0.density"]
    ls = "-" if r["coupling.scheme"] == "strong" else "--"
    end = "" if r["status"] == "done" else f" ({r['status']} at t = {r['end_time']:g} s)"
    axes[2].plot(s["time"][1:], -s["angular_acceleration"][1:], ls, lw=1.5,
                 label=f"{r['coupling.scheme']}, 1300 x {d / 1300:g}{end}")
axes[2].set_yscale("symlog", linthresh=1e-3)
axes[2].set_title("svk (E = 37 GPa), dt = 0.03 s")
axes[2].set_ylabel("clockwise angular acceleration [rad/s^2]")
for ax in axes:
    ax.set_xlabel("time [s]")
    ax.grid(alpha=0.3)
    if ax.lines:
        ax.legend(fontsize="x-small")
fig.tight_layout()
display(Image(filename=str(pc.save(fig, out, "density_long_svk.png", coarse))))

# %% [markdown]
# ## Check: when does the density matter?
#
# Against the 1300 kg/m^3 particle: the largest difference of the angle over the run,
# and of the angular velocity after the first second (after the release transient).
# Coarse: over the paper's 0-6 s the heaviest particle's angle differs from the lightest's
# by 0.069 degrees, as in the full run, and its angular velocity at the end equals the
# lightest's: Stokes flow sets the motion once the particle has relaxed (within ~4 m/R).

# %%
ref = ts[dens[0]]
for d, s in ts.items():
    n = min(len(s["time"]), len(ref["time"]))
    late = ref["time"][:n] > min(1.0, 0.5 * ref["time"][n - 1])  # after the release
    dphi = np.degrees(np.abs(s["angle"][:n] - ref["angle"][:n])).max()
    dw = (np.abs(s["angular_velocity"][:n] - ref["angular_velocity"][:n])[late].max()
          if late.any() else float("nan"))
    print(f"1300 x {d / 1300:6g}: max |angle - angle(1300)| {dphi:.4f} deg; "
          f"after 1 s max |w - w(1300)| {dw:.3g} rad/s "
          f"({100 * dw / np.abs(ref['angular_velocity'][:n][late]).mean():.3g} % of |w|)")
if not coarse:
    long = {r["particles.0.density"]: (r, pc.series(out_long, r["case"])) for r in rows_long}
    for d, (r, s) in long.items():
        t20 = s["time"] >= 20.0
        print(f"long, 1300 x {d / 1300:g}: half turn {r['half_turn_time']:.3f} s; "
              f"mean |w| from 20 s to the half turn "
              f"{np.abs(s['angular_velocity'][t20 & (np.abs(s['angle']) <= np.pi)]).mean():.5f}")
for r in rows_svk:
    s = pc.series(out_svk, r["case"])
    after = s["time"] > min(0.5, 0.5 * s["time"][-1])  # after the release transient
    alpha = np.abs(s["angular_acceleration"][after] if r["status"] == "done"
                   else s["angular_acceleration"])
    print(f"svk {r['coupling.scheme']:8s} 1300 x {r['particles.0.density'] / 1300:g}: "
          f"{r['status']} at t = {r['end_time']:g} s, max |alpha| {alpha.max():.3g} rad/s^2"
          + (f"; {r['message']}" if r["message"] else ""))
svk = {(r["coupling.scheme"], r["particles.0.density"]): r for r in rows_svk}
assert all(r["status"] == "done" for r in rows)
assert svk[("strong", 1300.0)]["status"] == "done"
assert svk[("explicit", 1300.0)]["status"] == "stopped"  # dt = 0.03 s >> 3 m/R = 2e-4 s
w_light, w_heavy = ts[dens[0]]["angular_velocity"][-1], ts[dens[-1]]["angular_velocity"][-1]
print(f"at t = {ts[dens[0]]['time'][-1]:g} s: w(1300) = {w_light:.5g}, "
      f"w(1300 x 1000) = {w_heavy:.5g} rad/s")
assert abs(w_heavy / w_light - 1) < 0.02
