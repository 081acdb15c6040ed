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
# # The intrinsic viscosity of rigid disks in 2D
#
# A dilute suspension of rigid disks has the relative viscosity
# eta_r = 1 + [eta] phi, with [eta] = 2 in two dimensions (Brady's n-dimensional
# Einstein coefficient (n + 2) / 2). In the periodic double Couette channel one disk of
# radius a in a channel of height 2h and period L is the area fraction
# phi = pi a^2 / (2 h L); its walls make [eta] a function of the confinement a / h,
# which tends to 2 as (a / h)^2. This study runs one 2 mm disk at a / h = 0.2, 0.1,
# 0.05, 0.025 (`study_dilute.toml` over `dilute.toml`), reads each run's
# `rheology.csv` (the walls' mean shear stress over mu G) and extrapolates.
#
# From the shell: `fsi study demos/suspension/study_dilute.toml -o results/dilute`.
# `FSI_DEMO_COARSE=1`: a / h = 0.1 and 0.05 only (the tests).

# %%
import sys
from pathlib import Path

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

coarse, (out,) = pc.start("dilute")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from IPython.display import Image, Markdown, display  # noqa: E402

from fsi.io.timeseries import read_timeseries  # noqa: E402

COARSE_VARY = {"channel.height": [0.02, 0.04], "channel.length": [0.04, 0.08],
               "flow.wall_speed": [0.0015, 0.003]}
rows = pc.run(here / "study_dilute.toml", out, coarse, ["time.end=2.0"], COARSE_VARY)
display(Markdown(pc.markdown_table(rows, ["case", "status", "steps", "wall_s",
                                       "relative_viscosity"])))

# %% [markdown]
# ## [eta] against the confinement, and its limit

# %%
a = 0.001
conf, intrinsic, stresslet = [], [], []
for r in rows:
    h, length = 0.5 * r["channel.height"], r["channel.length"]
    phi = np.pi * a**2 / (2 * h * length)
    rh = read_timeseries(out / "cases" / r["case"] / "rheology.csv")
    conf.append(a / h)
    intrinsic.append((rh["relative_viscosity"][-1] - 1.0) / phi)
    stresslet.append((rh["relative_viscosity_stresslet"][-1] - 1.0) / phi)
conf, intrinsic = np.array(conf), np.array(intrinsic)
# the last two, extrapolated in (a/h)^2
limit = intrinsic[-1] + (intrinsic[-1] - intrinsic[-2]) / ((conf[-2] / conf[-1]) ** 2 - 1)
for c, e, s in zip(conf, intrinsic, stresslet, strict=True):
    print(f"a/h = {c:.3g}: [eta] = {e:.5f} (walls), {s:.5f} (stresslets)")
print(f"extrapolated to a/h = 0: [eta] = {limit:.5f} ({100 * (limit / 2 - 1):+.3f} % of 2)")
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(conf**2, intrinsic, "o-", label="fsi, one disk a period")
ax.plot([0.0], [limit], "s", label=f"extrapolated: {limit:.4f}")
ax.axhline(2.0, color="k", ls="--", lw=1, label="[eta] = 2 (dilute, 2D)")
ax.set_xlabel("(a / h)^2")
ax.set_ylabel("[eta] = (eta_r - 1) / phi")
ax.grid(alpha=0.3)
ax.legend()
fig.tight_layout()
display(Image(filename=str(pc.save(fig, out, "intrinsic_viscosity.png", coarse))))
assert all(r["status"] == "done" for r in rows)
assert abs(limit - 2.0) < 0.04  # within 2 %
