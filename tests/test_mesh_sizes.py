"""The automatic fluid mesh sizes (fsi/config/mesh_sizes.py): the rules, their scaling with the
geometry, and the Jeffery half turn they give (docs/performance.md, "Mesh defaults")."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from conftest import DEMOS

UNBOUNDED = DEMOS / "jeffery" / "unbounded.toml"
QUIET = ["output.fields=false", "output.figures=false", "output.progress=false"]


def channel(size: float, scale: float = 1.0) -> list[str]:
    """unbounded.toml's channel made size x size [m], every length scaled by ``scale``
    (the shear rate kept)."""
    s = size * scale
    return [f"channel.length={s!r}", f"channel.height={s!r}",
            f"flow.wall_speed={0.075 * s!r}", f"particles.0.length={0.009 * scale!r}"]


def test_rules_and_given_keys_kept():
    from fsi.config.mesh_sizes import automatic

    # ellipse 9 mm x 3 mm (perimeter 20.05 mm) in a 0.36 m channel
    P, b = 0.020046, 0.003
    near, far, dist = automatic(0.0, 0.0, 0.0, 0.25, [P], [b], 0.36, 0.72)
    assert near == pytest.approx(P / 64)
    assert far == pytest.approx(0.36 / 8)
    assert dist == pytest.approx((far - near) / 0.25)
    # a slender particle: four elements through its thickness
    assert automatic(0.0, 0.0, 0.0, 0.25, [P, 0.018], [b, 0.0004], 0.02, 0.04)[0] == \
        pytest.approx(0.0001)
    # given values are kept; far never below near
    assert automatic(1e-3, 2e-3, 5e-3, 0.25, [P], [b], 0.36, 0.36) == (1e-3, 2e-3, 5e-3)
    assert automatic(0.0, 0.0, 0.0, 0.25, [P], [b], 1e-3, 1e-3)[1] == pytest.approx(P / 64)


def test_case_without_mesh_table_gets_them_and_bad_ones_are_refused(tmp_path: Path):
    from fsi.config import case as case_mod

    case = case_mod.load(UNBOUNDED)
    m = case.mesh
    assert (m.size_near, m.size_far) == pytest.approx((0.020046 / 64, 1.44 / 8), rel=1e-3)
    # the sizes written with a run's results are the resolved ones
    text = case_mod.to_toml(case.to_dict())
    assert f"size_near = {m.size_near!r}" in text
    with pytest.raises(case_mod.CaseError, match="mesh.size_far.*must be >= mesh.size_near"):
        case_mod.load(UNBOUNDED, ["mesh.size_near=0.001", "mesh.size_far=0.0005"])
    with pytest.raises(case_mod.CaseError, match="mesh.growth"):
        case_mod.load(UNBOUNDED, ["mesh.growth=0"])


def test_sizes_scale_with_the_geometry():
    """The whole case 10 x larger or smaller in length: the same mesh, in elements and in
    the half turn's error (to round-off and gmsh's arithmetic), and the paper's 0.36 m
    channel without [mesh] (about 5 s a step with the former fixed defaults) at the
    coarse demo's size within 0.5 %."""
    from fsi.analysis.mobility import half_turn_error
    from fsi.config import case as case_mod

    got = {}
    for scale in (0.1, 1.0, 10.0):
        case = case_mod.load(UNBOUNDED, [*QUIET, *channel(0.36, scale)])
        got[scale] = half_turn_error(case, n=3)[:2]
    print("error [%], dofs by scale:", got)
    (e0, d0), (e1, d1), (e2, d2) = got.values()
    assert d0 == d1 == d2
    assert e0 == pytest.approx(e1, abs=1e-6) and e2 == pytest.approx(e1, abs=1e-6)
    # docs/performance.md: +0.189 % with 8 angles, 8489 dofs (coarse.toml: 11.5k)
    assert 0.0 < e1 < 0.5
    assert d1 < 11_500


def test_wide_channel_mesh_error():
    """unbounded.toml's automatic mesh (1.44 m channel): the mesh's share of the half
    turn, 4 angles (8 angles: +0.085 %, docs/performance.md), well inside the 0.2 % that
    the time-stepped run (test_unbounded_demo_half_turn_within_0_2_percent, validate)
    must meet with the step's +0.056 %."""
    from fsi.analysis.mobility import half_turn_error
    from fsi.config import case as case_mod

    err, dofs, _ = half_turn_error(case_mod.load(UNBOUNDED, QUIET), n=4)
    print(f"mesh's half-turn error {err:+.4f} %, {dofs} dofs")
    assert 0.0 < err < 0.12
    assert dofs < 12_000


@pytest.mark.validate
def test_unbounded_demo_half_turn_within_0_2_percent(tmp_path: Path):
    """demos/jeffery/unbounded.toml (automatic mesh, dt = 0.5 s) against Jeffery: the
    half turn within 0.2 % (docs/performance.md: +0.141 %, 144 steps; 16 s)."""
    from fsi.config import case as case_mod
    from fsi.io.timeseries import half_turn_time
    from fsi.physics import theory

    from conftest import run_to_end

    case = case_mod.load(UNBOUNDED, QUIET)
    summary, ts = run_to_end(case, tmp_path / "r")
    got = half_turn_time(ts["time"], ts["angle"], ts["angular_velocity"])
    err = got / theory.jeffery_half_period(3.0, 0.15) - 1
    print(f"half turn {got:.4f} s, {100 * err:+.3f} %, {summary.steps} steps")
    assert abs(err) < 0.002
    assert summary.steps == math.ceil(72.0 / 0.5)


def test_case_built_in_python_runs_and_resumes_with_resolved_sizes(tmp_path: Path):
    """A Case made in Python with the mesh sizes at 0: the run's case.toml records the
    sizes it used (those from_dict gives the same geometry), and `--resume` from that
    directory accepts its own checkpoint."""
    from dataclasses import replace

    from mpi4py import MPI

    from fsi.app.runner import run_case
    from fsi.config import case as case_mod

    loaded = case_mod.load(UNBOUNDED, [*QUIET, "time.end=1.0", "time.dt=0.5",
                                       *channel(0.36)])
    built = replace(loaded, mesh=case_mod.Mesh())
    assert built.mesh.size_near == 0.0
    out = tmp_path / "r"
    assert run_case(built, out, MPI.COMM_WORLD, progress=False).stopped is None
    import tomllib

    written = tomllib.loads((out / "case.toml").read_text())["mesh"]  # as written
    m = loaded.mesh
    assert (written["size_near"], written["size_far"], written["refine_distance"]) == \
        (m.size_near, m.size_far, m.refine_distance)
    longer = replace(built, time=replace(built.time, end=1.5))
    summary = run_case(longer, out, MPI.COMM_WORLD, progress=False, resume=True)
    assert summary.stopped is None and summary.steps == 3  # 2 before, 1 resumed
