"""The 3D rigid-particle solver against Jeffery (1922) under mesh refinement: a
sphere's rotation rate (G / 2 about the vorticity axis) and a spheroid's axis rate
dp/dt at one orientation, each at three sizes of mesh.size_near (the far size and
the grading as the case has them), and a box twice as wide.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/jeffery_3d_convergence.py
        [--case demos/jeffery_3d/spheroid.toml] [--near 2e-4 1e-4 5e-5]
        [--box 1 2] [--set KEY=VALUE ...]

Prints, per mesh: size_near, fluid dofs, the seconds of the solve, and the relative
error of |omega_z| / (G/2) (sphere) or of |dp/dt| against Jeffery's B p - (p.Bp) p
(spheroid; also the angle between the two rates, degrees).
"""

from __future__ import annotations

import argparse
import time

from mpi4py import MPI

import numpy as np

from fsi.config import case as case_mod
from fsi.physics import theory
from fsi.simulation.simulation3d import Simulation3D


def measure(path: str, sets: list[str]) -> tuple[int, float, float, float]:
    """(dofs, seconds, relative error, angle error in degrees) of one case."""
    case = case_mod.load(path, sets)
    t0 = time.perf_counter()
    sim = Simulation3D(case, MPI.COMM_WORLD)
    try:
        v = sim.free_velocities()[0]
    finally:
        sim.close()
    wall = time.perf_counter() - t0
    G = case.shear_rate
    b = sim.bodies[0]
    if b.body.name == "sphere":
        return sim.dofs, wall, float(v[5] / (-0.5 * G) - 1.0), float("nan")
    p = b.axis
    exact = theory.jeffery_axis_rate(p, b.body.aspect_ratio, G)
    got = np.cross(v[3:], p)
    err = float(np.linalg.norm(got - exact) / np.linalg.norm(exact))
    cos = float(got @ exact / (np.linalg.norm(got) * np.linalg.norm(exact)))
    return sim.dofs, wall, err, float(np.degrees(np.arccos(min(1.0, cos))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="demos/jeffery_3d/spheroid.toml")
    ap.add_argument("--near", type=float, nargs="+", default=[2e-4, 1e-4, 5e-5])
    ap.add_argument("--box", type=float, nargs="+", default=[1.0],
                    help="box sides times the case's")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    base = case_mod.load(args.case, args.set)
    ch = base.channel
    print(f"{args.case}: {base.particles[0].shape}, aspect ratio "
          f"{base.particles[0].aspect_ratio:g}, axis {base.particles[0].axis}")
    print(f"{'box':>5} {'size_near':>10} {'dofs':>8} {'s':>7} {'rel. error':>11} "
          f"{'angle':>7}")
    for scale in args.box:
        for near in args.near:
            sets = [*args.set, f"mesh.size_near={near!r}",
                    f"channel.length={ch.length * scale!r}",
                    f"channel.height={ch.height * scale!r}",
                    f"channel.depth={ch.depth * scale!r}",
                    f"flow.wall_speed={base.flow.wall_speed * scale!r}"]
            dofs, wall, err, ang = measure(args.case, sets)
            print(f"{scale:5g} {near:10.3g} {dofs:8d} {wall:7.1f} {err:+11.3e} {ang:7.3f}",
                  flush=True)


if __name__ == "__main__":
    main()
