"""Per-step cost breakdown at ~20k fluid dofs; last line: step / (meshing +
factorization + one solve), the step against its floor while gmsh rebuilds the mesh
every step.

The steps are fsi.simulation.simulation.Simulation.run's, measured through its on_step callback.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/step_cost.py [--steps N]
        [--model rigid|svk|strong|all]

rigid: the rigid model; svk: a 37 GPa svk particle, explicit coupling; strong: the
same particle strongly coupled (also prints strong step / explicit step).

A benchmark, not a test: the machine is shared, so read the ratios, not the seconds.
"""

from __future__ import annotations

import argparse
import tempfile
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mpi4py import MPI

from fsi.config import case as case_mod
from fsi.io.output import ResultWriter
from fsi.simulation.simulation import Simulation, StepRecord

CASE = textwrap.dedent("""
    [flow]
    kind = "double_couette"
    viscosity = 17.0
    wall_speed = 0.0015
    [channel]
    length = 0.04
    height = 0.02
    [[particles]]
    shape = "ellipse"
    length = 0.009
    aspect_ratio = 3.0
    angle = 30.0
    density = DENSITY
    model = "MODEL"
    [time]
    dt = 0.1
    end = 1000.0
    [mesh]
    size_near = 0.00012
    size_far = 0.0009
    refine_distance = 0.004
    solid_size = 0.0003
    [output]
    every = 10
""")


@dataclass
class Window:
    """What the timed steps cost: from Simulation.run's on_step call 0 to call ``steps``
    (each interval: output, advance, prepare, record, i.e. one full step)."""

    steps: int
    calls: int = 0
    start: float = 0.0
    wall: float = 0.0
    rhs: int = 0  # right-hand sides solved in the window
    timings: dict[str, float] = field(default_factory=dict)


def measure(model: str, steps: int, scale: float = 1.0, strips: int = 1) -> dict[str, Any]:
    """model: rigid, svk (explicit coupling) or strong (svk, strongly coupled);
    ``scale`` multiplies the fluid mesh sizes (1: ~21.7k fluid dofs); ``strips``:
    mesh.strips."""
    density = "1.3e8" if model in ("svk", "strong") else "1300.0"
    comm = MPI.COMM_WORLD
    with tempfile.TemporaryDirectory() as own:
        tmp = comm.bcast(own, root=0)  # one directory for every rank (mpirun -n 2)
        f = Path(tmp) / f"case_{comm.rank}.toml"
        text = CASE.replace("MODEL", "rigid" if model == "rigid" else "svk")
        f.write_text(text.replace("DENSITY", density))
        scheme = [f"coupling.scheme={'strong' if model == 'strong' else 'explicit'}"]
        sizes = [f"mesh.size_near={0.00012 * scale!r}", f"mesh.size_far={0.0009 * scale!r}"]
        strip = [f"mesh.strips={strips}"] if strips != 1 else []
        case = case_mod.load(f, scheme + (sizes if scale != 1.0 else []) + strip)
        sim = Simulation(case, MPI.COMM_WORLD)
        writer = ResultWriter(Path(tmp) / "out", case, MPI.COMM_WORLD)
        rhs = [0]
        orig = sim.fluid.solve_many

        def counted(problems, **kwargs):
            rhs[0] += len(problems)
            return orig(problems, **kwargs)

        sim.fluid.solve_many = counted  # type: ignore[method-assign]
        # warm-up step (form compilation, first factorisation) and output (the first
        # field file imports its writer's modules, once a run)
        sim.advance(sim.prepare())
        sim.solve_actual()
        writer.fluid_fields(0, sim.t, *sim.fluid.velocity_pressure())
        # "one solve": a single right-hand side on this factorisation, timed alone
        vel = [p.mode_velocity(p.v, lp) if p.coupling == "rigid" else p.loop_velocity()
               for p, lp in zip(sim.particles, sim.loops_now, strict=True)]
        t0 = time.perf_counter()
        for _ in range(5):
            orig([(vel, True)])
        one_solve = (time.perf_counter() - t0) / 5
        window = Window(steps)

        def on_step(rec: StepRecord, s: Simulation) -> None:
            k = window.calls
            window.calls += 1
            if k == 0:
                s.timings.values.clear()
                rhs[0] = 0
                window.start = time.perf_counter()
            if k == steps:
                window.wall = time.perf_counter() - window.start
                window.timings = dict(s.timings.values)
                window.rhs = rhs[0]
                return
            t0 = time.perf_counter()
            writer.row(rec)
            if k % case.output.every == 0:
                s.solve_actual()
                u, p = s.fluid.velocity_pressure()
                writer.fluid_fields(k, rec.time, u, p)
            s.timings.add("output", time.perf_counter() - t0)

        sim.run(on_step, end=sim.t + steps * case.time.dt)
        assert window.calls == steps + 1
        dofs = sim.fluid.W.dofmap.index_map.size_global
        writer.close()
        sim.close()
        comm.barrier()  # rank 0's directory goes when it leaves the block
    t: dict[str, Any] = {k: v / steps for k, v in window.timings.items()}
    t["_wall"] = window.wall / steps
    t["_dofs"] = dofs
    t["_solves_per_step"] = window.rhs / steps
    t["_one_solve"] = one_solve
    t["_coupling"] = list(sim.coupling_log)
    return t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--model", choices=["rigid", "svk", "strong", "all"], default="all")
    args = ap.parse_args()
    models = ["rigid", "svk", "strong"] if args.model == "all" else [args.model]
    ratio, walls = {}, {}
    for model in models:
        t = measure(model, args.steps)
        one_solve = t["_one_solve"]
        print(f"\n{model}: {t['_dofs']} fluid dofs, {t['_solves_per_step']:.0f} right-hand "
              f"sides/step (one multi-RHS solve), {1e3 * t['_wall']:.1f} ms/step wall; "
              f"one single solve {1e3 * one_solve:.2f} ms")
        for key in ("meshing", "mesh conversion", "assembly", "factorization", "solves",
                    "solid", "transfer", "output"):
            v = t.get(key, 0.0)
            print(f"  {key:16s} {1e3 * v:8.2f} ms  {100 * v / t['_wall']:5.1f} %")
        floor = t["meshing"] + t["factorization"] + one_solve
        ratio[model] = t["_wall"] / floor
        print(f"  step / (factorization + one solve) = "
              f"{t['_wall'] / (t['factorization'] + one_solve):.2f}")
        print(f"  step / (meshing + factorization + one solve) = {ratio[model]:.2f}")
        if model == "strong":
            its = [i for i, _ in t["_coupling"]]
            print(f"  coupling iterations per step: mean {sum(its) / len(its):.2f}, "
                  f"max {max(its)}")
        walls[model] = t["_wall"]
    print(" ".join(f"{m}: {r:.2f}" for m, r in ratio.items()))
    if "svk" in walls and "strong" in walls:
        print(f"strong step / explicit step (same mesh, same particle) = "
              f"{walls['strong'] / walls['svk']:.2f}")
    print(f"ratio {ratio[models[0]]:.2f}")


if __name__ == "__main__":
    main()
