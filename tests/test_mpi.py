"""mpirun -n 2 gives the serial time series, to solver tolerance."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fsi.io.output import read_timeseries

from conftest import COUETTE_CHANNEL, two_particles

BIN = Path(sys.executable).parent
MPIRUN = shutil.which("mpirun", path=str(BIN)) or shutil.which("mpirun")

def run(tmp_path: Path, name: str, text: str, ranks: int, petsc_options: str = ""
        ) -> dict[str, np.ndarray]:
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    out = tmp_path / f"{name}-{ranks}{'-opts' if petsc_options else ''}"
    cmd = [str(BIN / "fsi"), "run", str(f), "-o", str(out), "--quiet"]
    if ranks > 1:
        cmd = [MPIRUN, "-n", str(ranks), *cmd]
    env = dict(os.environ, OMP_NUM_THREADS="1",
               PETSC_OPTIONS=petsc_options + " -options_left" if petsc_options else "")
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    # every option given was used (PETSc lists the unused ones at exit)
    assert "Option left" not in res.stdout + res.stderr, res.stdout + res.stderr
    return read_timeseries(out / "timeseries.csv")


@pytest.mark.skipif(MPIRUN is None, reason="no mpirun")
@pytest.mark.parametrize("kind,model", [
    # long: make test stays under 10 minutes
    pytest.param("poiseuille", "rigid", marks=pytest.mark.validate),
    pytest.param("double_couette", "svk", marks=pytest.mark.validate),
    ("poiseuille", "soft")])
def test_two_ranks_match_serial(tmp_path: Path, kind: str, model: str):
    """rigid; svk (strong coupling, load split); soft: an svk ellipse at E = 20 Pa and
    density 1300 (strong coupling, motion split, free-interface factorisation)."""
    text = two_particles(kind, "svk" if model == "soft" else model)
    if model == "soft":
        text = text.replace('density = 1.3e7\nmodel = "svk"',
                            'density = 1300.0\nmodel = "svk"\nyoungs_modulus = 20.0'
                            '\npoisson_ratio = 0.45')
        assert "youngs_modulus = 20.0" in text
    serial = run(tmp_path, f"{kind}-{model}", text, 1)
    parallel = run(tmp_path, f"{kind}-{model}", text, 2)
    assert len(serial["time"]) == len(parallel["time"]) == 2 * 9
    # direct solvers everywhere, and the geometry handed to gmsh is snapped to 1e-5 of
    # the mesh size so that round-off does not flip a mesh edge (Domain.snap):
    # measured agreement is to the CSV's digits, torque to 2e-11 of its peak, also
    # with other MUMPS orderings (icntl_7 = 0, 2, 6) in place of the second rank
    compare(serial, parallel, f"{kind} {model}")


def first_seams(tmp_path: Path, text: str) -> list:
    """The seams of the case's first mesh."""
    from mpi4py import MPI

    from fsi.config import case as case_mod
    from fsi.simulation.simulation import Simulation

    f = tmp_path / "seams.toml"
    f.write_text(text)
    sim = Simulation(case_mod.load(f, []), MPI.COMM_SELF)
    try:
        loops = sim.loops()
        cut = sim._wrap(loops) if sim.case.channel.periodic else None
        loops = sim.loops()
        x0, x1 = ((cut.x0, cut.x0 + sim.case.channel.length) if cut is not None
                  else sim.domain.window(sim.particles))
        return sim.remesher.seams(x0, x1, 0.5 * sim.case.channel.height, loops, cut)
    finally:
        sim.close()


@pytest.mark.skipif(MPIRUN is None, reason="no mpirun")
def test_strips_two_ranks_match_serial(tmp_path: Path):
    """mesh.strips = 4 (seams near x = -0.008, 0.0012 through the ellipse, and 0.012
    at the start): serially the strips are meshed one after the other, on two ranks
    rank 0 meshes the first and third and rank 1 the others; the joined mesh, and so
    the time series, is the same."""
    one_strip = two_particles("poiseuille", "rigid")
    text = one_strip.replace("[mesh]\n", "[mesh]\nstrips = 4\n")
    assert "strips = 4" in text
    assert [[c.particle for c in s.crossings] for s in first_seams(tmp_path, text)] == [
        [], [0], []]
    serial = run(tmp_path, "strips", text, 1)
    parallel = run(tmp_path, "strips", text, 2)
    assert len(serial["time"]) == len(parallel["time"]) == 2 * 9
    compare(serial, parallel, "strips")
    # another mesh than one strip's (the seams are mesh lines), the same flow to the
    # coarse mesh's discretisation error (measured 2.2e-5, 9.7e-6, 8.4e-5, 1.05e-3 of
    # the scales, the bounds 4-5 x that)
    one = run(tmp_path, "one-strip", one_strip, 1)
    for col, scale, most in (("x", 0.009, 1e-4), ("y", 0.009, 5e-5), ("angle", 1.0, 4e-4),
                             ("angular_velocity", 0.15, 5e-3)):
        diff = np.abs(one[col] - serial[col]).max() / scale
        print("strips against one strip", col, diff)
        assert 1e-12 < diff < most


@pytest.mark.skipif(MPIRUN is None, reason="no mpirun")
def test_periodic_two_ranks_match_serial(tmp_path: Path):
    """The periodic Poiseuille channel (the pairs Q across ranks, the pressure's jump),
    the svk ellipse starting across the periodic ends and moving through them."""
    text = two_particles("poiseuille", "svk").replace("follow = true", "periodic = true")
    text = text.replace("center = [0.0, 0.002]", "center = [0.0185, 0.002]")
    assert "periodic = true" in text and "0.0185" in text
    serial = run(tmp_path, "periodic", text, 1)
    parallel = run(tmp_path, "periodic", text, 2)
    assert len(serial["time"]) == len(parallel["time"]) == 2 * 9
    first = serial["particle"] == 0
    assert serial["x"][first][-1] > 0.02  # its centre crosses the first window's end
    compare(serial, parallel, "periodic")


@pytest.mark.skipif(MPIRUN is None, reason="no mpirun")
def test_periodic_strips_two_ranks_match_serial(tmp_path: Path):
    """The periodic case above in three strips (seams near x = 0.0049 through the
    rectangle and 0.0190 through the svk ellipse, clear of the cut; the ends' 1D
    meshes periodic in every strip's model): two ranks give the serial series."""
    text = two_particles("poiseuille", "svk").replace("follow = true", "periodic = true")
    text = text.replace("center = [0.0, 0.002]", "center = [0.0185, 0.002]")
    text = text.replace("[mesh]\n", "[mesh]\nstrips = 3\n")
    assert "periodic = true" in text and "strips = 3" in text
    assert [[c.particle for c in s.crossings] for s in first_seams(tmp_path, text)] == [
        [1], [0]]
    serial = run(tmp_path, "periodic-strips", text, 1)
    parallel = run(tmp_path, "periodic-strips", text, 2)
    assert len(serial["time"]) == len(parallel["time"]) == 2 * 9
    compare(serial, parallel, "periodic strips")


@pytest.mark.skipif(MPIRUN is None, reason="no mpirun")
def test_suspension_two_ranks_match_serial(tmp_path: Path):
    """Five rigid ellipses in the periodic channel: serially their resistance is the
    factorisation's Schur complement (rigid_resistance = "auto"), on two ranks one
    solve per unit mode; the time series agree to solver tolerance."""
    text = COUETTE_CHANNEL + textwrap.dedent("""\
        periodic = true
        [[particles]]
        shape = "ellipse"
        length = 0.002
        aspect_ratio = 3.0
        model = "rigid"
        [suspension]
        count = 5
        seed = 2
        [time]
        dt = 0.5
        end = 2.0
        [mesh]
        size_near = 0.0003
        [output]
        every = 0
        figures = false
        """)
    serial = run(tmp_path, "suspension", text, 1)
    parallel = run(tmp_path, "suspension", text, 2)
    assert len(serial["time"]) == len(parallel["time"]) == 5 * 5
    compare(serial, parallel, "suspension")


@pytest.mark.validate  # (14 s: make test < 10 minutes)
@pytest.mark.skipif(MPIRUN is None, reason="no mpirun")
def test_polyline_cut_two_ranks_match_serial(tmp_path: Path):
    """The brick wall of tests/test_periodic.py (its window a polyline cut, twelve
    rigid disks, the Schur complement serially, the mode solves on two ranks): the
    pairs along the slanted ends across ranks give the serial time series."""
    from test_periodic import brick_wall_case

    text = brick_wall_case(3.0)
    serial = run(tmp_path, "brick", text, 1)
    parallel = run(tmp_path, "brick", text, 2)
    assert len(serial["time"]) == len(parallel["time"]) == 12 * 4
    compare(serial, parallel, "brick wall")


def compare(serial: dict[str, np.ndarray], other: dict[str, np.ndarray], what: str) -> None:
    for col, scale, tol in (("x", 0.009, 1e-9), ("y", 0.009, 1e-9), ("angle", 1.0, 1e-9),
                            ("angular_velocity", 0.15, 1e-8), ("torque", None, 1e-7)):
        s, p = serial[col], other[col]
        ref = scale if scale is not None else np.abs(s).max()
        err = np.abs(s - p).max() / ref
        print(what, col, err)
        assert err < tol


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_other_mumps_ordering_matches(tmp_path: Path):
    """Round-off alone (here: AMD instead of the default ordering, serial) must not
    change the mesh. With the geometry snapped to 1e-12 of the channel height a
    rounded point moves by one quantum at t = 1.5 s, gmsh flips an edge and the
    angular velocity changes by 2e-8 of its scale (as between 1 and 2 ranks)."""
    text = two_particles("poiseuille", "rigid")
    ref = run(tmp_path, "rigid", text, 1)
    amd = run(tmp_path, "rigid", text, 1, "-fsi_stokes_mat_mumps_icntl_7 0")
    assert len(ref["time"]) == len(amd["time"]) == 2 * 9
    compare(ref, amd, "amd ordering")


GMSH_FAILS = textwrap.dedent("""
    import sys
    from mpi4py import MPI
    import fsi.mesh.remesh as remesh
    from fsi.config import case as case_mod
    from fsi.simulation.simulation import Simulation, SimulationStopped

    def broken(self, *args):
        raise RuntimeError("simulated gmsh failure")

    if MPI.COMM_WORLD.rank == 0:  # gmsh runs (and fails) on rank 0 only
        remesh.Remesher._model = broken
    sim = Simulation(case_mod.load(sys.argv[1], []), MPI.COMM_WORLD)
    try:
        sim.prepare()
    except SimulationStopped as err:
        print(f"rank {MPI.COMM_WORLD.rank}: stopped: {err}", flush=True)
    finally:
        sim.close()
""")


@pytest.mark.skipif(MPIRUN is None, reason="no mpirun")
def test_gmsh_failure_on_rank_0_stops_every_rank(tmp_path: Path):
    """A gmsh error on rank 0 reaches the other rank (which would otherwise wait in the
    mesh distribution forever): both stop with the message."""
    case = tmp_path / "case.toml"
    case.write_text(two_particles("poiseuille", "rigid"))
    script = tmp_path / "fail.py"
    script.write_text(GMSH_FAILS)
    res = subprocess.run([MPIRUN, "-n", "2", sys.executable, str(script), str(case)],
                         capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert res.returncode == 0, res.stdout + res.stderr
    for rank in (0, 1):
        assert (f"rank {rank}: stopped: t = 0 s: gmsh could not mesh the fluid: "
                "simulated gmsh failure") in res.stdout, res.stdout
