"""A scaling model of the 2D step from two measured runs of one case, on one rank and
on two (``benchmarks/mpi_step_cost.py --json``):

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/mpi_step_cost.py --strips 2 --json r1.json
    OMP_NUM_THREADS=1 .venv/bin/mpirun -n 2 .venv/bin/python \\
        benchmarks/mpi_step_cost.py --strips 2 --json r2.json
    .venv/bin/python benchmarks/scaling_model.py r1.json r2.json

Each phase p is Amdahl's: T_p(n) = T_p(1) (s_p + (1 - s_p) / n), its serial fraction
s_p = 2 T_p(2) / T_p(1) - 1 from the two runs (clipped to [0, 1]); the factorisation
split into MUMPS's analysis and its numerical factorisation (PETSc's events), the
meshing with as many strips as ranks. The predicted speed-up at n ranks is
T(1) / sum_p T_p(n), and the phase with the largest T_p(n) is what limits it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

RANKS = (2, 4, 8, 16, 64)


def phases(run: dict) -> dict[str, float]:
    """The run's phases [s], the factorisation split in two by its events' shares."""
    out = dict(run["phases"])
    f = out.pop("factorization")
    ev = run["events"]
    share = ev["analysis"] / (ev["analysis"] + ev["numerical factorisation"])
    out["analysis"] = f * share
    out["numerical factorisation"] = f * (1.0 - share)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("one", type=Path)
    ap.add_argument("two", type=Path)
    args = ap.parse_args()
    r1, r2 = (json.loads(p.read_text()) for p in (args.one, args.two))
    assert (r1["ranks"], r2["ranks"]) == (1, 2), "a one-rank and a two-rank run"
    p1, p2 = phases(r1), phases(r2)
    serial = {k: min(max(2.0 * p2[k] / p1[k] - 1.0, 0.0), 1.0) if p1[k] > 0 else 0.0
              for k in p1}
    print(f"{r1['dofs']} fluid dofs, strips {r1['strips']}/{r2['strips']}: measured step "
          f"{r1['step']:.3f} s on 1 rank, {r2['step']:.3f} s on 2 "
          f"({r1['step'] / r2['step']:.2f} x)")
    print(f"  {'phase':24s} {'1 rank [s]':>10s} {'2 ranks [s]':>11s} {'serial fraction':>16s}")
    for k in p1:
        print(f"  {k:24s} {p1[k]:10.3f} {p2[k]:11.3f} {serial[k]:16.2f}")
    total = sum(p1.values())
    for n in RANKS:
        tn = {k: p1[k] * (serial[k] + (1.0 - serial[k]) / n) for k in p1}
        worst = max(tn, key=lambda k: tn[k])
        print(f"  {n:3d} ranks: predicted {total / sum(tn.values()):5.2f} x; largest "
              f"phase {worst} ({tn[worst]:.3f} s of {sum(tn.values()):.3f} s)")


if __name__ == "__main__":
    main()
