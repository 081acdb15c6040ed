"""A 3D run's spheroid against Jeffery's orbit: the period, the orbit constant's drift
and the axis's deviation from the closed form, per results directory.

    .venv/bin/python benchmarks/jeffery_3d_orbit.py RESULTS [RESULTS ...]
    .venv/bin/python benchmarks/jeffery_3d_orbit.py --model 40 80

``--model N``: the time step alone, N steps a period, on a model resistance whose free
motion is Jeffery's (F0 = c (0, omega_J(p)), A = -c I; r = 2 and p0 = [1, 1, 1]/sqrt(3)
unless ``--aspect-ratio`` and ``--axis`` say otherwise; 1.05 periods), the same
measures.

for runs of a spheroid in double Couette flow (e.g. ``fsi run
demos/jeffery_3d/spheroid.toml -o RESULTS``). The period is measured from the phase of
Jeffery's linear solution, atan2(p_x / sqrt(a), p_y / sqrt(b)) with a, b = G (1 +-
lambda) / 2, which grows by 2 pi a period (interpolated between rows; fitted when the
run is shorter than a period). Prints: the steps, the period and its error, the orbit
constant's largest drift and its drift at one period, and the largest angle between the
axis and Jeffery's over the first half period and over the whole run.
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

import numpy as np

from fsi.io.timeseries import read_timeseries
from fsi.physics import flows, theory


def measures(r: float, G: float, t: np.ndarray, p: np.ndarray, C: np.ndarray
             ) -> dict[str, float]:
    T = theory.jeffery_period(r, G)
    lam = (r * r - 1.0) / (r * r + 1.0)
    a, b = 0.5 * G * (1.0 + lam), 0.5 * G * (1.0 - lam)
    psi = np.unwrap(np.arctan2(p[:, 0] / np.sqrt(a), p[:, 1] / np.sqrt(b)))
    psi -= psi[0]
    if psi[-1] >= 2.0 * np.pi:
        k = int(np.searchsorted(psi, 2.0 * np.pi))
        period = t[k - 1] + (2.0 * np.pi - psi[k - 1]) / (psi[k] - psi[k - 1]) * (t[k] - t[k - 1])
    else:
        period = 2.0 * np.pi / np.polyfit(t, psi, 1)[0]
    exact = theory.jeffery_axis(t, p[0], r, G)
    dev = np.degrees(np.arccos(np.clip(np.sum(p * exact, axis=1), -1.0, 1.0)))
    whole = t <= T + 1e-9
    return {"r": r, "steps": len(t) - 1, "period": period, "jeffery": T,
            "C0": C[0], "drift": float(np.abs(C[whole] / C[0] - 1.0).max()),
            "drift_end": float(C[whole][-1] / C[0] - 1.0),
            "dev_half": float(dev[t <= 0.5 * T + 1e-9].max()), "dev": float(dev[whole].max())}


def orbit(results: Path) -> dict[str, float]:
    case = tomllib.loads((results / "case.toml").read_text())
    r = float(case["particles"][0]["aspect_ratio"])
    G = flows.couette_shear_rate(case["flow"]["wall_speed"], case["channel"]["height"])
    ts = read_timeseries(results / "timeseries.csv")
    m = ts["particle"] == 0
    p = np.column_stack([ts["px"][m], ts["py"][m], ts["pz"][m]])
    return measures(r, G, ts["time"][m], p, ts["orbit_constant"][m])


def model(n: int, r: float = 2.0, p0: list[float] | None = None, G: float = 1.0,
          frac: float = 1.05, tolerance: float = 0.0) -> dict[str, float]:
    """The model-resistance run at n steps a period (``tolerance`` > 0: adaptive steps
    from T / n), from p0, over ``frac`` periods (:func:`fsi.analysis.jeffery_model.orbit`)."""
    from fsi.analysis import jeffery_model

    t, p = jeffery_model.orbit(n, r, p0, G, frac, tolerance)
    return measures(r, G, t, p, theory.orbit_constant(p, r))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="*", type=Path)
    ap.add_argument("--model", type=int, nargs="*", default=[], metavar="N")
    ap.add_argument("--axis", type=float, nargs=3, default=[1.0, 1.0, 1.0],
                    help="the model's start (default [1, 1, 1])")
    ap.add_argument("--aspect-ratio", type=float, default=2.0, help="the model's r")
    args = ap.parse_args()
    runs = [(str(d), orbit(d)) for d in args.results]
    runs += [(f"model, {n} steps a period", model(n, args.aspect_ratio, args.axis))
             for n in args.model]
    for d, o in runs:
        print(f"{d}: r = {o['r']:g}, {o['steps']} steps, period {o['period']:.4f} s vs "
              f"{o['jeffery']:.4f} s ({100 * (o['period'] / o['jeffery'] - 1):+.3f} %), "
              f"C = {o['C0']:.4f} drifts by at most {100 * o['drift']:.3f} % "
              f"({100 * o['drift_end']:+.3f} % at one period), the axis at most "
              f"{o['dev_half']:.3f} deg from Jeffery's over the first half period "
              f"({o['dev']:.3f} deg in all)")


if __name__ == "__main__":
    main()
