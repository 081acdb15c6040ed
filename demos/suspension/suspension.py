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
# # Fifty ellipses sheared to strain 50
#
# `ellipses.toml`: fifty rigid ellipses (2 mm, aspect ratio 3, random orientations)
# at area fraction 0.1 in the periodic double Couette channel (2h = 0.01 m, period
# 0.052 m, shear rate 0.15 1/s), one step a second to strain 50. Each step's
# `rheology.csv` row has the relative viscosity from the walls and from the
# particles' stresslets (with the contact force's share), N1 and the orientation
# tensor; the run's last lines average them past the first 20 % of the strain.
#
# From the shell: `fsi run demos/suspension/ellipses.toml -o results/ellipses` (about
# 13 minutes on one core), then `fsi animate results/ellipses`.
# `FSI_DEMO_COARSE=1`: ten ellipses for four steps (the tests).

# %%
import sys
from pathlib import Path

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
sys.path.insert(0, str(here.parent))
import paper_common as pc  # noqa: E402

coarse, (out,) = pc.start("ellipses")
from mpi4py import MPI  # noqa: E402

import numpy as np  # noqa: E402
from IPython.display import Image, display  # noqa: E402

from fsi.app.runner import rheology_summary, run_case  # noqa: E402
from fsi.config import case as case_mod  # noqa: E402
from fsi.io import plots  # noqa: E402
from fsi.io.timeseries import read_timeseries  # noqa: E402

COARSE = ["suspension.area_fraction=0.0", "suspension.count=10", "channel.length=0.012",
          "time.end=4.0", "output.every=2"]
case = case_mod.load(here / "ellipses.toml", (COARSE if coarse else []) +
                     ["output.progress=false"])
print(f"{len(case.particles)} particles, period {case.channel.length:g} m")
if not (out / "rheology.csv").is_file() or coarse:
    summary = run_case(case, out, MPI.COMM_WORLD, progress=False)
    print(f"{summary.steps} steps in {summary.wall:.0f} s wall")
print(rheology_summary(out))

# %% [markdown]
# ## Viscosity and orientation against the strain

# %%
display(Image(filename=str(plots.rheology_figure(out, out / "figures" / "rheology.png"))))
snap = plots.pressure_snapshot(out)
if snap is not None:
    display(Image(filename=str(snap)))

# %% [markdown]
# ## Check: the walls' viscosity is the stresslets' plus the contacts'
#
# The discrete momentum equations under the shear test function (y, 0) make this an
# identity of the solution, whatever the mesh; past the first row (the particles
# start at rest, held by nothing) it holds to round-off.

# %%
r = read_timeseries(out / "rheology.csv")
balance = (r["relative_viscosity"] - r["relative_viscosity_stresslet"]
           - r["relative_viscosity_contact"])[1:]
print(f"walls - stresslets - contacts: at most {np.abs(balance).max():.2e}")
print(f"smallest gap over the run: {np.nanmin(r['min_gap']):.3g} of a length")
assert np.abs(balance).max() < 1e-7
assert np.all(r["relative_viscosity"][1:] > 1.0)
