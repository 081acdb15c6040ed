"""PETSc options as dicts: the solvers' defaults, the case's [solver] tables over them,
PETSC_OPTIONS over both; a run's case.toml (which records them) runs again the same."""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

import numpy as np
from petsc4py import PETSc

from fsi.app.cli import main
from fsi.io.output import read_timeseries
from fsi.simulation.simulation import Simulation, with_solver_defaults

from conftest import BOUNDED_COUETTE, load_case

SVK = ["particles.0.model=svk", "particles.0.density=1.3e7", "coupling.scheme=explicit",
       "time.dt=0.5", "time.end=1.0"]


def test_case_options_reach_the_solvers_and_petsc_options_win(tmp_path: Path, monkeypatch):
    case = load_case(tmp_path, BOUNDED_COUETTE, [
        *SVK, "solver.stokes.mat_mumps_icntl_14=55", "solver.svk.snes_max_it=17",
        "solver.svk.lu_mat_mumps_icntl_14=45"])
    # what PETSC_OPTIONS="-fsi_stokes_mat_mumps_icntl_14 60" does at start-up: it wins
    monkeypatch.setenv("PETSC_OPTIONS", "-fsi_stokes_mat_mumps_icntl_14 60")
    db = PETSc.Options()
    db["fsi_stokes_mat_mumps_icntl_14"] = 60
    db["fsi_svk_0_snes_max_it"] = 99  # left behind by a solver never closed: overwritten
    try:
        sim = Simulation(with_solver_defaults(case), MPI.COMM_WORLD)
        try:
            sim.prepare()
            assert sim.fluid.ksp.getPC().getFactorMatrix().getMumpsIcntl(14) == 60
            solid = sim.particles[0].solver  # type: ignore[attr-defined]
            assert solid.snes.getTolerances()[3] == 17
            assert solid.snes.getLineSearch().getType() == "basic"  # a default
            sim.advance(sim.prepare())
            lu = solid.newton.lus[0].getPC().getFactorMatrix()
            assert lu.getMumpsIcntl(14) == 45
        finally:
            sim.close()
        # the run's own options are gone with it; the user's one stays (exact names:
        # PETSc's hasName would also find a "fsi_svk_..." option for "fsi_svk_0_...")
        left = db.getAll()
        assert "fsi_svk_0_snes_max_it" not in left
        assert "fsi_svk_0_lu_mat_mumps_icntl_14" not in left
        assert left["fsi_stokes_mat_mumps_icntl_14"] == "60"
    finally:
        db.delValue("fsi_stokes_mat_mumps_icntl_14")


def test_default_options_are_what_the_solvers_use(tmp_path: Path):
    """Without a [solver] table the solvers run on their defaults (MUMPS LU, basic
    Newton, 30 iterations): nothing is left to PETSc's own defaults by accident."""
    sim = Simulation(load_case(tmp_path, BOUNDED_COUETTE, SVK), MPI.COMM_WORLD)
    try:
        sim.prepare()
        assert sim.fluid.ksp.getPC().getFactorSolverType() == "mumps"
        solid = sim.particles[0].solver  # type: ignore[attr-defined]
        assert solid.snes.getType() == "newtonls"
        assert solid.snes.getTolerances()[3] == 30
    finally:
        sim.close()


def test_results_case_toml_runs_again_the_same(tmp_path: Path, capsys):
    """The reproducibility promise: `fsi run RESULTS/case.toml` reproduces the run."""
    f = tmp_path / "case.toml"
    f.write_text(BOUNDED_COUETTE)
    first, second = tmp_path / "a", tmp_path / "b"
    opts = ["--quiet", *[a for s in SVK for a in ("--set", s)], "--set",
            "output.figures=false"]
    assert main(["run", str(f), "-o", str(first), *opts]) == 0
    assert main(["run", str(first / "case.toml"), "-o", str(second), "--quiet"]) == 0
    a, b = (read_timeseries(d / "timeseries.csv") for d in (first, second))
    assert len(a["time"]) == 3
    for col in a:
        assert np.array_equal(a[col], b[col], equal_nan=True), col
