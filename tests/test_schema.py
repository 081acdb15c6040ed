"""The case schema: one declaration drives validation, case.toml and the doc."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import pytest

from fsi.config import case as case_mod
from fsi.config import schema
from fsi.config.case import Case, ParticleSpec, Solver

DOC = Path(__file__).parents[1] / "docs" / "case-format.md"


def test_doc_is_generated_from_the_schema():
    """docs/case-format.md is what `python -m fsi.config` prints."""
    assert DOC.read_text() == schema.markdown(Case), (
        f"{DOC} is out of date: run `{schema.REGENERATE}` (from the repository root) "
        "and commit it")


def test_every_key_is_declared_and_every_section_documented():
    text = schema.markdown(Case)
    for name, cls, many in schema.sections(Case):
        assert (f"`[[{name}]]`" if many else f"`[{name}]`") in text
        declared = {k for k, *_ in schema.keys(cls)}
        assert declared == {f.name for f in dataclasses.fields(cls)}, cls  # no bare field
        for key, _, _, spec in schema.keys(cls):
            assert spec.help, (name, key)
            assert f"| `{key}` |" in text, (name, key)
    with pytest.raises(ValueError, match="must appear once"):
        schema.markdown(Case, "{{fields:flow}}")
    with pytest.raises(ValueError, match="unknown sections"):
        every = "".join("{{fields:" + n + "}}" for n, _, _ in schema.sections(Case))
        schema.markdown(Case, every + "{{fields:nope}}")


def test_defaults_satisfy_their_own_declaration():
    for name, cls, _ in schema.sections(Case):
        obj = schema.build("defaults", cls, {}, name)
        for key, kind, default, spec in schema.keys(cls):
            again = schema.coerce("defaults", key, default, kind, default, spec)
            assert again == default
            schema.check("defaults", key, default, spec)
        assert obj == cls()


def test_range_messages_come_from_the_declaration():
    spec = {f.name: f.metadata["spec"] for f in dataclasses.fields(ParticleSpec)}
    assert spec["poisson_ratio"].lt == 0.5 and spec["poisson_ratio"].le is None
    with pytest.raises(case_mod.CaseError, match=r"must be < 0.5 \(the incompressible"):
        schema.check("f", "particles[0].poisson_ratio", 0.5, spec["poisson_ratio"])
    with pytest.raises(case_mod.CaseError, match=r"time.dt = 3.0: must be <= time.end = 2"):
        schema.build("f", case_mod.Time, {"dt": 3.0, "end": 2.0}, "time")


def _case() -> Case:
    c = case_mod.from_dict({
        "flow": {"kind": "poiseuille", "max_speed": 0.002},
        "particles": [
            {"shape": "rectangle", "length": 0.006, "aspect_ratio": 6.0, "center": [0.001, 0.002],
             "angle": 12.5, "model": "svk", "youngs_modulus": 3.7e3, "curvature": 2.0},
            {"shape": "square", "length": 0.002, "center": [-0.012, -0.004]},
        ],
        "mesh": {"size_near": 2.5e-4, "size_far": 2e-3},
        "solver": {"stokes": {"mat_mumps_icntl_14": 50, "ksp_view": True},
                   "stokes_free": {"mat_mumps_cntl_1": 0.01},
                   "svk": {"snes_max_it": 40, "snes_linesearch_type": "bt"}},
    }, "made")
    return c


def test_case_toml_of_a_run_loads_back_equal(tmp_path: Path):
    """The case.toml a run writes (versions as a comment block) is a case again."""
    from fsi.io.output import case_toml, read_header

    c = _case()
    f = tmp_path / "case.toml"
    versions = {"fsi": "0.1.0", "petsc": "3.24.0", "mpi_ranks": "1"}
    f.write_text(case_toml(c, versions))
    again = case_mod.load(f)
    assert again.to_dict() == c.to_dict()
    assert dataclasses.replace(again, source=c.source) == c
    assert again.solver == Solver(
        stokes={"mat_mumps_icntl_14": 50, "ksp_view": True},
        stokes_free={"mat_mumps_cntl_1": 0.01},
        svk={"snes_max_it": 40, "snes_linesearch_type": "bt"})
    assert read_header(f) == {"versions": versions}
    text = f.read_text()
    assert "[solver.svk]" in text and "[versions]" not in tomllib.loads(text)
    # each key carries its unit and help
    assert "viscosity = 17.0  # [Pa s] dynamic viscosity mu" in text
    # and the plain to_toml of a dict round-trips too
    d = tomllib.loads(case_mod.to_toml(c.to_dict()))
    assert case_mod.from_dict(d, "made") == c


def test_empty_solver_tables_round_trip():
    c = case_mod.from_dict({"particles": [{}]}, "x")
    text = case_mod.to_toml(c.to_dict())
    assert "[solver.stokes]" in text
    assert case_mod.from_dict(tomllib.loads(text), "x") == c


def test_doc_numbers():
    assert schema._num(3e-4) == "3e-4"
    assert schema._num(37e9) == "3.7e10"
    assert schema._num(17.0) == "17.0"
    assert schema._num(0.0) == "0.0"
    assert math.isclose(float(schema._num(1.2345e-7)), 1.2345e-7)
