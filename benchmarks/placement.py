"""How long [suspension]'s placement takes: disks and aspect-3 ellipses (2 mm) in the
periodic channel 0.04 m x 0.02 m at area fractions 0.1-0.4, the gap mesh.size_near of
each (the automatic size: perimeter / 64), seed 1.

    .venv/bin/python benchmarks/placement.py
"""

from __future__ import annotations

import time

import numpy as np

import geometries
from fsi.config import suspension

L, H = 0.04, 0.02
# (aspect ratio, area fraction, gap [m])
CASES = ((1.0, 0.1, 9.817e-5), (1.0, 0.3, 9.817e-5), (1.0, 0.4, 9.817e-5),
         (3.0, 0.1, 6.961e-5), (3.0, 0.3, 6.961e-5), (3.0, 0.4, 6.961e-5))

for ar, phi, gap in CASES:
    shape = geometries.make("ellipse", 0.002, ar)
    n = suspension.count_for_fraction(phi, L * H, [shape], [1.0], 0.0)
    angles = np.random.default_rng(1).uniform(0, np.pi, n)
    t = time.time()
    try:
        suspension.place(np.random.default_rng([1, 1]), [shape] * n, list(angles), L,
                         H / 2, gap, True)
        print(f"aspect {ar:g}, area fraction {phi:g}: {n} placed in {time.time() - t:.1f} s")
    except suspension.PlacementError as e:
        print(f"aspect {ar:g}, area fraction {phi:g}: {n} refused after "
              f"{time.time() - t:.1f} s: {e}")
