"""The automatic mesh (fsi/config/mesh_sizes.py) against the Jeffery half turn, without time
stepping: the mesh's share of the error (fsi.analysis.mobility.half_turn_error), its fluid dofs
and seconds per mesh (mesh + factorisation + 4 solves), in one run.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/mesh_defaults.py

Rows: the channel's size (the paper's 0.36 m is the second), the near size and the
growth about the defaults, the whole case scaled in length (the defaults must not
care), and the held-out ellipse of aspect ratio 2.
"""

from __future__ import annotations

from pathlib import Path

from fsi.analysis.mobility import half_turn_error
from fsi.config import case as case_mod

CASE = Path(__file__).resolve().parents[1] / "demos" / "jeffery" / "unbounded.toml"
QUIET = ["output.fields=false", "output.figures=false"]


def channel(size: float, scale: float = 1.0) -> list[str]:
    """The case's channel size x size [m], all lengths scaled by ``scale`` (shear kept)."""
    s = size * scale
    return [f"channel.length={s!r}", f"channel.height={s!r}",
            f"flow.wall_speed={0.075 * s!r}", f"particles.0.length={0.009 * scale!r}"]


def main() -> None:
    print("| case | size_near [m] | size_far [m] | refine_distance [m] | fluid dofs | "
          "s a mesh | half-turn error (mesh) |")
    print("|---|---|---|---|---|---|---|")
    rows = [(f"{s:g} m channel", channel(s)) for s in (0.18, 0.36, 0.72, 1.44, 2.88)]
    rows += [
        ("1.44 m, size_near x 2", [*channel(1.44), "mesh.size_near=0.000626"]),
        ("1.44 m, size_near / 2", [*channel(1.44), "mesh.size_near=0.0001565"]),
        ("1.44 m, growth 0.15", [*channel(1.44), "mesh.growth=0.15"]),
        ("1.44 m, growth 0.35", [*channel(1.44), "mesh.growth=0.35"]),
        ("1.44 m, lengths x 10", channel(1.44, 10.0)),
        ("1.44 m, lengths / 10", channel(1.44, 0.1)),
        ("held out: aspect ratio 2, 1.44 m", [*channel(1.44), "particles.0.aspect_ratio=2.0"]),
        ("held out: aspect ratio 2, 0.36 m", [*channel(0.36), "particles.0.aspect_ratio=2.0"]),
    ]
    for label, sets in rows:
        case = case_mod.load(CASE, [*QUIET, *sets])
        m = case.mesh
        err, dofs, sec = half_turn_error(case)
        print(f"| {label} | {m.size_near:.4g} | {m.size_far:.4g} | {m.refine_distance:.4g} | "
              f"{dofs} | {sec:.3f} | {err:+.3f} % |", flush=True)


if __name__ == "__main__":
    main()
