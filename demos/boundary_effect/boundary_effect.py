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
# # Boundary effect (paper section 4.2, Table 4.2, Fig. 4.4)
#
# The paper's claim: the 9 mm, aspect-3 ellipse turns more slowly between walls
# 2h = 0.02 m apart ("bounded") than in the 2h = 0.36 m channel ("unbounded", where it
# follows Jeffery's orbit), at the same shear rate 0.15 1/s.
#
# `study.toml` over `case.toml` (rigid model; the choices the paper leaves out are
# explained in the case file). From the shell:
# `fsi study demos/boundary_effect/study.toml -o results/boundary_effect`; this
# notebook (or `python demos/boundary_effect/boundary_effect.py`) runs the same study
# (cases already done are skipped) and draws the figure.
# `FSI_DEMO_COARSE=1`: a seconds-long coarse version (the tests);
# `FSI_DEMO_OUTPUT`: where the results go (default `results/`).

# %%
import sys
from pathlib import Path

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

# off-screen drawing (before pyplot is imported) and the results directories
coarse, (out,) = pc.start("boundary_effect")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from IPython.display import Image, Markdown, display  # noqa: E402

from fsi.physics import theory  # noqa: E402

# coarse: a 1 mm mesh at the particle, three steps of 1 s
COARSE = ["mesh.size_near=0.001", "time.dt=1.0", "time.end=3.0",
          "time.stop_after_turn=0", "output.every=1"]
print(f"results in {out}")

# %% [markdown]
# ## Run the study

# %%
rows = pc.run(here / "study.toml", out, coarse, COARSE)
display(Markdown(pc.markdown_table(rows, ["case", "status", "steps", "wall_s",
                                       "half_turn_time", "mean_angular_velocity"])))
bounded, unbounded = (r["case"] for r in rows)  # the study's zip order
b, u = pc.series(out, bounded), pc.series(out, unbounded)

# %% [markdown]
# ## Fig. 4.4: angle against time, bounded and unbounded, with Jeffery's orbit

# %%
G = 0.15
t_j = np.linspace(0.0, u["time"][-1], 400)
fig, ax = plt.subplots(figsize=(6.4, 4.0))
ax.plot(u["time"], -np.degrees(u["angle"]), lw=2, label="unbounded, 2h = 0.36 m")
ax.plot(b["time"], -np.degrees(b["angle"]), lw=2, label="bounded, 2h = 0.02 m")
ax.plot(t_j, -np.degrees(theory.jeffery_angle(t_j, 3.0, G)), "k--", lw=1,
        label="Jeffery (unbounded)")
ax.set_xlabel("time [s]")
ax.set_ylabel("angle turned (clockwise) [deg]")
ax.set_title("9 mm ellipse, aspect 3, G = 0.15 1/s (paper Fig. 4.4)")
ax.grid(alpha=0.3)
ax.legend()
fig.tight_layout()
display(Image(filename=str(pc.save(fig, out, "boundary_effect_angle.png", coarse))))

# %% [markdown]
# ## Pressure around the particle (bounded above, unbounded below)

# %%
snap = pc.snapshots([("bounded", out / "cases" / bounded),
                     ("unbounded", out / "cases" / unbounded)], 4,
                    out / "figures" / "boundary_effect_snapshots.png", 0.012, coarse)
if snap is not None:
    display(Image(filename=str(snap)))

# %% [markdown]
# ## Check: the walls slow the rotation
#
# Full run: the ratio of half-turn times (bounded / unbounded), and the unbounded one
# against Jeffery's pi (r + 1/r) / G = 69.8 s. Coarse run (three steps): the mean
# angular velocities, whose ratio is the same measure at the start of the orbit.

# %%
w_b, w_u = (r["mean_angular_velocity"] for r in rows)
ratio_rate = w_u / w_b
print(f"mean angular velocity: bounded {w_b:.4g}, unbounded {w_u:.4g} rad/s; "
      f"unbounded / bounded = {ratio_rate:.3f}")
if not coarse:
    t_b, t_u = (r["half_turn_time"] for r in rows)
    t_jeff = theory.jeffery_half_period(3.0, G)
    print(f"half-turn time: bounded {t_b:.2f} s, unbounded {t_u:.2f} s "
          f"(Jeffery {t_jeff:.2f} s, {100 * (t_u / t_jeff - 1):+.2f} %); "
          f"bounded / unbounded = {t_b / t_u:.3f}")
    assert abs(t_u / t_jeff - 1) < 0.01
    assert t_b / t_u > 1.2
assert all(r["status"] == "done" for r in rows)
assert ratio_rate > 1.2  # the bounded ellipse turns slower
