"""gmsh's 2D meshing rate on step_cost.py's channel (the 9 mm ellipse, 64 boundary
vertices, in the 0.04 m x 0.02 m channel): `gmsh.model.mesh.generate(2)` alone, best of
5, with fsi's distance-threshold size field and with sizes interpolated from the
boundary points; what bounds the step / (factorisation + solve) ratio from below.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/gmsh_rate.py
"""

from __future__ import annotations

import time

import gmsh

import geometries
from fsi.mesh.remesh import FLUID_OPTIONS, gmsh_options

NEAR, FAR, DISTANCE, H, L = 0.00012, 0.0012, 0.005, 0.01, 0.02


def model(field: bool) -> None:
    """The channel minus the ellipse, sizes NEAR at the ellipse and FAR at the corners;
    ``field``: fsi.mesh.remesh's Distance + Threshold background field."""
    verts, _ = geometries.make("ellipse", 0.009, 3.0).sample(64)
    gmsh.model.add("rate")
    geo = gmsh.model.geo
    c = [geo.addPoint(-L, -H, 0, FAR), geo.addPoint(L, -H, 0, FAR),
         geo.addPoint(L, H, 0, FAR), geo.addPoint(-L, H, 0, FAR)]
    outer = [geo.addLine(c[i], c[(i + 1) % 4]) for i in range(4)]
    pts = [geo.addPoint(float(x), float(y), 0, NEAR) for x, y in verts]
    lines = [geo.addLine(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
    geo.addPlaneSurface([geo.addCurveLoop(outer), geo.addCurveLoop(lines)])
    geo.synchronize()
    if field:
        f = gmsh.model.mesh.field
        d = f.add("Distance")
        f.setNumbers(d, "PointsList", pts)
        t = f.add("Threshold")
        f.setNumber(t, "InField", d)
        f.setNumber(t, "SizeMin", NEAR)
        f.setNumber(t, "SizeMax", FAR)
        f.setNumber(t, "DistMin", 0.0)
        f.setNumber(t, "DistMax", DISTANCE)
        f.setAsBackgroundMesh(t)


def main() -> None:
    gmsh.initialize(interruptible=False)
    try:
        for field, extra in ((True, {}), (False, {"Mesh.MeshSizeFromPoints": 1,
                                                  "Mesh.MeshSizeExtendFromBoundary": 1})):
            with gmsh_options({**FLUID_OPTIONS, **extra}):
                best, n = float("inf"), 0
                for _ in range(5):
                    model(field)
                    t0 = time.perf_counter()
                    gmsh.model.mesh.generate(2)
                    best = min(best, time.perf_counter() - t0)
                    n = len(gmsh.model.mesh.getElements(2)[1][0])
                    gmsh.model.remove()
            label = "distance-threshold field" if field else "sizes from the boundary points"
            print(f"{label}: {n} triangles, generate {1e3 * best:.1f} ms, "
                  f"{1e6 * best / n:.2f} microseconds a triangle")
    finally:
        gmsh.finalize()


if __name__ == "__main__":
    main()
