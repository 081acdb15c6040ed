"""The explicit scheme's stable step, measured against the printed estimate
(docs/verification.md, "The explicit scheme's stable step").

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/explicit_limit.py CASE.toml
        [--factors 0.9,1.1] [--steps 200] [--set KEY=VALUE ...] [--linear [--bisect]]

(--steps 0: only what the run's check of its own dt says at each factor.)

Runs CASE (coupling.scheme = "explicit") at each factor times its printed stable step
for --steps steps and prints the step-to-step oscillation |v_n+1 - 2 v_n + v_n-1| of
particle 0's loop velocities, max over the loop and over each twentieth of the run:
it decays where the scheme is stable and grows where it is not. Each factor also says
what the run's check of its own dt (fsi.coupling.stability.stable_at) says of it.

--linear: instead, the spectral radius of the linearised scheme's amplification
matrix at each factor (the solid's mass M and tangent stiffness K at the first mesh,
the fluid's resistance R_f on the loop dofs, the force held over the Bathe step; one
dense 3N x 3N matrix for N solid dofs, so small solids only), the neutral z = 1 of
the positions left out; --bisect: the factor at which it crosses 1 (12 halvings of
[0.5, 2] in log).
"""

from __future__ import annotations

import argparse
import time

from mpi4py import MPI

import dolfinx.fem.petsc
import numpy as np

from fsi.config import case as case_mod
from fsi.coupling import stability
from fsi.simulation.simulation import Simulation, SimulationStopped, with_solver_defaults


def simulation(path: str, overrides: list[str], dt: float, steps: int) -> Simulation:
    case = case_mod.load(path, [*overrides, "coupling.scheme=explicit", f"time.dt={dt!r}",
                                f"time.end={steps * dt!r}", "output.every=0"])
    return Simulation(with_solver_defaults(case), MPI.COMM_WORLD)


def oscillation(path: str, overrides: list[str], dt: float, steps: int
                ) -> tuple[np.ndarray, int, str]:
    """Particle 0's loop-velocity oscillation per step, the steps taken, and how the run
    ended."""
    sim = simulation(path, overrides, dt, steps)
    v: list[np.ndarray] = []
    end = "ran to the end"
    try:
        sim.run(lambda rec, s: v.append(s.flexible[0].loop_velocity().ravel()))
    except SimulationStopped as err:
        end = f"stopped: {str(err)[:100]}"
    finally:
        sim.close()
    d2 = np.abs(np.diff(np.array(v), 2, axis=0)).max(axis=1) if len(v) > 2 else np.zeros(0)
    return d2, len(v) - 1, end


def amplification(M: np.ndarray, K: np.ndarray, Rs: np.ndarray, dt: float) -> np.ndarray:
    """One Bathe step of M a + K u = -Rs v_n (held), on (u, v dt, a dt^2)."""
    n = len(M)
    eye = np.eye(n)
    A1, A2 = np.linalg.inv(16.0 / dt**2 * M + K), np.linalg.inv(9.0 / dt**2 * M + K)
    cols = []
    zero = np.zeros_like(eye)
    for cu, cv, ca, cf in ((eye, zero, zero, zero), (zero, eye, zero, -Rs),
                           (zero, zero, eye, zero)):  # the columns of u_n, v_n, a_n
        uh = A1 @ (cf + M @ (16.0 / dt**2 * cu + 8.0 / dt * cv + ca))
        vh = 4.0 / dt * (uh - cu) - cv
        u1 = A2 @ (cf - M @ ((cv - 4.0 * vh) / dt + 3.0 / dt**2 * (cu - 4.0 * uh)))
        v1 = (cu - 4.0 * uh + 3.0 * u1) / dt
        cols.append(np.vstack([u1, v1 * dt, (cv - 4.0 * vh + 3.0 * v1) / dt * dt**2]))
    G = np.hstack(cols)
    scale = np.concatenate([np.ones(n), np.full(n, 1.0 / dt), np.full(n, 1.0 / dt**2)])
    return G * scale[None, :]


def radius(M: np.ndarray, K: np.ndarray, Rs: np.ndarray, dt: float) -> float:
    z = np.linalg.eigvals(amplification(M, K, Rs, dt))
    return float(np.abs(z[np.abs(z - 1.0) > 1e-6]).max())


def verdict(sim: Simulation, R: np.ndarray, dt: float) -> str:
    """What the run's check of its own dt says (:func:`fsi.coupling.stability.stable_at`)."""
    ok = stability.stable_at(R, lambda tau: [p.interface_response(tau) for p in sim.flexible],
                             dt)
    return "its own modes: " + ("stable" if ok else "unstable")


def linear(path: str, overrides: list[str], factors: list[float], bisect: bool) -> None:
    sim = simulation(path, overrides, 1e-9, 1)
    try:
        sim.prepare()
        p = sim.flexible[0]
        R = stability.resistance(sim.fluid, sim.flexible_idx, sim.loops_now)
        solid = p.solver
        solid.uk.x.array[:] = solid.u.x.array
        Kp = dolfinx.fem.petsc.assemble_matrix(solid.K_form)
        Kp.assemble()
        K = Kp.convert("dense").getDenseArray().copy()
        M = solid.M.convert("dense").getDenseArray().copy()
        Kp.destroy()
        dofs = (2 * p.loop_nodes[:, None] + np.arange(2)[None, :]).ravel()
        Rs = np.zeros_like(M)
        Rs[np.ix_(dofs, dofs)] = R
        est = sim.dt_stable
        assert est is not None
        print(f"printed stable step {est:.5g} s, 3 m/R {3 * sim.inertia_time:.5g} s, "
              f"{len(M)} solid dofs", flush=True)
        for f in factors:
            print(f"  {f:g} x: spectral radius {radius(M, K, Rs, f * est):.6f}; "
                  f"{verdict(sim, R, f * est)}", flush=True)
        if bisect:
            lo, hi = 0.5, 2.0
            if radius(M, K, Rs, lo * est) > 1 + 1e-9 or radius(M, K, Rs, hi * est) <= 1 + 1e-9:
                print("  the limit is not in [0.5, 2] x printed")
                return
            for _ in range(12):
                mid = float(np.sqrt(lo * hi))
                lo, hi = (lo, mid) if radius(M, K, Rs, mid * est) > 1 + 1e-9 else (mid, hi)
            print(f"  the linearised scheme's limit: [{lo:.4f}, {hi:.4f}] x printed")
    finally:
        sim.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case")
    ap.add_argument("--factors", default="0.9,1.1")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--linear", action="store_true")
    ap.add_argument("--bisect", action="store_true")
    args = ap.parse_args()
    factors = [float(f) for f in args.factors.split(",")]
    if args.linear:
        linear(args.case, args.set, factors, args.bisect)
        return
    probe = simulation(args.case, args.set, 1e-9, 1)
    try:
        probe.prepare()
        est = probe.dt_stable
        assert est is not None
        R = stability.resistance(probe.fluid, probe.flexible_idx, probe.loops_now)
        print(f"printed stable step {est:.5g} s, 3 m/R {3 * probe.inertia_time:.5g} s; "
              + ", ".join(f"{f:g} x: {verdict(probe, R, f * est)}" for f in factors),
              flush=True)
    finally:
        probe.close()
    for f in factors if args.steps > 0 else []:  # --steps 0: the checks only
        t0 = time.perf_counter()
        d2, taken, end = oscillation(args.case, args.set, f * est, args.steps)
        block = max(1, args.steps // 20)
        blocks = " ".join(f"{d2[i:i + block].max():.2e}" for i in range(0, len(d2), block))
        print(f"  {f:g} x ({f * est:.4g} s), {taken} steps, {end} "
              f"({time.perf_counter() - t0:.0f} s); oscillation per {block} steps: {blocks}",
              flush=True)


if __name__ == "__main__":
    main()
