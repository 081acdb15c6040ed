"""The 3D adaptive step on Jeffery's orbit, free of the meshes (the model resistance of
:mod:`fsi.analysis.jeffery_model`):

    .venv/bin/python benchmarks/adaptive_3d.py

1. The estimate against the true local error: one step of T / n from Jeffery's exact
   state (r = 4, p0 = [0.2, 0.9, 0.4], at 0.3 T), the history on the exact orbit. Per
   n: the axis's true error, the estimate's size on the axis, their ratio, and how
   much each falls per halving.
2. One period, fixed steps against adaptive ones, for r = 2 and 4 from [1, 1, 1]:
   the steps, the period's error, the orbit constant's largest drift and the axis's
   largest angle from Jeffery's.

A 3D run with adaptive steps is ``fsi run CASE --set time.adaptive=true --set
time.tolerance=TOL``; ``benchmarks/jeffery_3d_orbit.py RESULTS`` measures it.
"""

from __future__ import annotations

import argparse

import numpy as np

from fsi.analysis import jeffery_model
from fsi.physics import theory


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, nargs="*", default=[20, 40, 80, 160, 320, 640, 1280])
    ap.add_argument("--fixed", type=int, nargs="*", default=[40, 80, 160])
    ap.add_argument("--tolerance", type=float, nargs="*", default=[1e-3, 3e-4, 1e-4])
    args = ap.parse_args()
    p0 = np.array([0.2, 0.9, 0.4])
    print("one step from the exact state, r = 4, p0 = [0.2, 0.9, 0.4], at 0.3 T:")
    print("| n (T / dt) | true |dp| | estimate on the axis | ratio | true falls | estimate falls |")
    print("|---|---|---|---|---|---|")
    last: tuple[float, float] | None = None
    for n in args.steps:
        true, est, _ = jeffery_model.local_error(n, 4.0, p0)
        falls = (f"{last[0] / true:.1f} x | {last[1] / est:.1f} x" if last else " | ")
        print(f"| {n} | {true:.3e} | {est:.3e} | {est / true:.3f} | {falls} |")
        last = (true, est)
    print()
    print("one period from [1, 1, 1] (adaptive: from T / 20):")
    print("| r | steps | how | period | C drift | axis vs Jeffery |")
    print("|---|---|---|---|---|---|")
    for r in (2.0, 4.0):
        T = theory.jeffery_period(r, 1.0)
        runs = [(f"fixed, T / {n}", jeffery_model.orbit(n, r, periods=1.0))
                for n in args.fixed]
        runs += [(f"adaptive, tolerance {tol:g}",
                  jeffery_model.orbit(20, r, periods=1.0, tolerance=tol))
                 for tol in args.tolerance]
        for how, (t, p) in runs:
            C = theory.orbit_constant(p, r)
            exact = theory.jeffery_axis(t, p[0], r, 1.0)
            dev = np.degrees(np.arccos(np.clip(np.sum(p * exact, axis=1), -1.0, 1.0)))
            lam = (r * r - 1.0) / (r * r + 1.0)
            psi = np.unwrap(np.arctan2(p[:, 0] / np.sqrt(1.0 + lam),
                                       p[:, 1] / np.sqrt(1.0 - lam)))
            psi -= psi[0]
            k = int(np.searchsorted(psi, 2.0 * np.pi))
            k = min(max(k, 1), len(t) - 1)
            period = t[k - 1] + (2.0 * np.pi - psi[k - 1]) / (psi[k] - psi[k - 1]) * (
                t[k] - t[k - 1])
            print(f"| {r:g} | {len(t) - 1} | {how} | {100 * (period / T - 1):+.4f} % | "
                  f"{100 * np.abs(C / C[0] - 1).max():.3f} % | {dev.max():.3f} deg |")


if __name__ == "__main__":
    main()
