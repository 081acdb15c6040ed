"""Case files: every kind of bad input gives one clear message, exit 2, nothing written."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from fsi.app.cli import main
from fsi.config import case as case_mod

from conftest import COUETTE_CHANNEL

# the case every mistake below is made in: two particles in conftest's channel
GOOD = COUETTE_CHANNEL + textwrap.dedent("""
    [[particles]]
    shape = "ellipse"
    length = 0.003
    aspect_ratio = 3.0
    center = [0.0, 0.0]
    angle = 0.0
    density = 1300.0

    [[particles]]
    shape = "square"
    length = 0.002
    center = [0.008, 0.003]

    [time]
    dt = 0.1
    end = 1.0
""")


def edit(text: str, old: str, new: str, count: int = 1) -> str:
    assert old in text, old
    return text.replace(old, new, count)


BAD = [
    # (id, case text, expected fragments of the message)
    ("unknown key", edit(GOOD, "viscosity = 17.0", "viscosity = 17.0\nviscosty = 3"),
     ["flow.viscosty", "unknown key", "allowed: kind, viscosity"]),
    ("unknown section", GOOD + "\n[solvers]\ntype = 1\n", ["solvers", "unknown section"]),
    ("unknown solver table", GOOD + "\n[solver]\ntype = 1\n",
     ["solver.type", "unknown key",
      "allowed: stokes, stokes3d, iterative_from, stokes_free, rigid_resistance, svk"]),
    ("solver option name", GOOD + '\n[solver.stokes]\n"-ksp_type" = "preonly"\n',
     ["solver.stokes.-ksp_type", "letters, digits and _"]),
    ("solver option prefixed", GOOD + "\n[solver.svk]\nfsi_svk_0_snes_max_it = 4\n",
     ["solver.svk.fsi_svk_0_snes_max_it", "without its prefix"]),
    ("solver option value", GOOD + "\n[solver.svk]\nsnes_max_it = [40]\n",
     ["solver.svk.snes_max_it", "[40]", "string, integer, float or boolean"]),
    ("solver option nan", GOOD + "\n[solver.svk]\nsnes_rtol = nan\n",
     ["solver.svk.snes_rtol", "finite"]),
    ("solver not a table", GOOD + "\n[solver]\nsvk = 3\n",
     ["solver.svk", "table of PETSc options"]),
    ("wrong type", edit(GOOD, "viscosity = 17.0", 'viscosity = "thick"'),
     ["flow.viscosity", "'thick'", "must be a number"]),
    ("wrong type bool", GOOD.replace("height = 0.02", "height = 0.02\nfollow = 1"),
     ["channel.follow", "true or false"]),
    ("negative", edit(GOOD, "viscosity = 17.0", "viscosity = -1.0"),
     ["flow.viscosity", "-1.0", "must be > 0"]),
    ("aspect ratio < 1", edit(GOOD, "aspect_ratio = 3.0", "aspect_ratio = 0.5"),
     ["particles[0].aspect_ratio", "0.5", ">= 1"]),
    ("poisson too big", edit(GOOD, "density = 1300.0", "density = 1300.0\npoisson_ratio = 0.6"),
     ["particles[0].poisson_ratio", "must be < 0.5"]),
    ("poisson incompressible",
     edit(GOOD, "density = 1300.0", "density = 1300.0\npoisson_ratio = 0.5"),
     ["particles[0].poisson_ratio", "0.5", "must be < 0.5", "incompressible"]),
    ("bad choice", edit(GOOD, 'kind = "double_couette"', 'kind = "couette"'),
     ["flow.kind", "'couette'", "'double_couette', 'poiseuille'"]),
    ("bad shape", edit(GOOD, 'shape = "ellipse"', 'shape = "blob"'),
     ["particles[0].shape", "'blob'", "ellipse"]),
    ("bad model", edit(GOOD, "density = 1300.0", 'density = 1300.0\nmodel = "soft"'),
     ["particles[0].model", "'rigid', 'svk'"]),
    ("center not a pair", edit(GOOD, "center = [0.0, 0.0]", "center = [0.0]"),
     ["particles[0].center", "two or three numbers"]),
    ("overlap", edit(GOOD, "center = [0.008, 0.003]", "center = [0.001, 0.0]"),
     ["particles[1].center", "overlaps particles[0]"]),
    ("touches wall", edit(GOOD, "center = [0.008, 0.003]", "center = [0.008, 0.0095]"),
     ["particles[1].center", "wall"]),
    ("outside channel", edit(GOOD, "center = [0.008, 0.003]", "center = [0.05, 0.0]"),
     ["particles[1].center", "outside the channel"]),
    ("no particles", GOOD.split("[[particles]]")[0] + "[time]\ndt = 0.1\nend = 1.0\n",
     ["particles", "at least one"]),
    ("dt > end", edit(GOOD, "dt = 0.1", "dt = 2.0"), ["time.dt", "time.end"]),
    ("square aspect", edit(GOOD, "length = 0.002", "length = 0.002\naspect_ratio = 2.0"),
     ["particles[1].aspect_ratio", "square"]),
    ("not toml", GOOD + "\n[flow\n", ["not valid TOML"]),
    ("nan", edit(GOOD, "viscosity = 17.0", "viscosity = nan"), ["finite"]),
    ("inf", edit(GOOD, "viscosity = 17.0", "viscosity = inf"), ["flow.viscosity", "finite"]),
    ("nan in center", edit(GOOD, "center = [0.0, 0.0]", "center = [nan, 0.0]"),
     ["particles[0].center", "nan", "finite"]),
    ("inf in center", edit(GOOD, "center = [0.0, 0.0]", "center = [0.0, -inf]"),
     ["particles[0].center", "inf", "finite"]),
    ("size_far < size_near", GOOD + "\n[mesh]\nsize_near = 0.001\nsize_far = 0.0005\n",
     ["mesh.size_far", "0.0005", "must be >= mesh.size_near"]),
]


@pytest.mark.parametrize("name,text,fragments", BAD, ids=[b[0] for b in BAD])
def test_bad_input(tmp_path: Path, capsys, name, text, fragments):
    f = tmp_path / "case.toml"
    f.write_text(text)
    out = tmp_path / "results"
    assert main(["run", str(f), "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert str(f) in err
    for frag in fragments:
        assert frag in err, (frag, err)
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize("override,fragments", [
    ("flow.viscosity=-3", ["flow.viscosity", "must be > 0"]),
    ("particles.0.angle=abc", ["particles[0].angle", "'abc'", "number"]),
    ("particles.7.angle=1", ["particles[7]", "there are 2 particles"]),
    ("flow.nokey=1", ["flow.nokey", "unknown key"]),
    ("solver.svk.-snes_max_it=4", ["solver.svk.-snes_max_it", "PETSc option name"]),
    ("viscosity", ["expected section.key=value"]),
])
def test_bad_override(tmp_path: Path, capsys, override, fragments):
    f = tmp_path / "case.toml"
    f.write_text(GOOD)
    out = tmp_path / "results"
    assert main(["run", str(f), "-o", str(out), "--set", override, "--quiet"]) == 2
    err = capsys.readouterr().err
    for frag in fragments:
        assert frag in err, (frag, err)
    assert not out.exists()


def test_missing_file_and_nonempty_output(tmp_path: Path, capsys):
    assert main(["run", str(tmp_path / "nope.toml"), "-o", str(tmp_path / "r")]) == 2
    assert "no such case file" in capsys.readouterr().err
    f = tmp_path / "case.toml"
    f.write_text(GOOD)
    out = tmp_path / "r"
    out.mkdir()
    (out / "timeseries.csv").write_text("precious")
    assert main(["run", str(f), "-o", str(out)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (out / "timeseries.csv").read_text() == "precious"


def test_good_case_defaults_and_overrides(tmp_path: Path):
    f = tmp_path / "case.toml"
    f.write_text(GOOD)
    c = case_mod.load(f, ["particles.0.angle=30", "particles.density=2600", "time.dt=0.05",
                          "solver.svk.snes_max_it=40", "solver.stokes.mat_mumps_icntl_7=2"])
    assert c.particles[0].angle == 30.0
    assert [p.density for p in c.particles] == [2600.0, 2600.0]
    assert c.time.dt == 0.05
    assert c.particles[1].aspect_ratio == 1.0
    assert c.shear_rate == pytest.approx(0.15)
    assert c.solver.svk == {"snes_max_it": 40}
    assert c.solver.stokes == {"mat_mumps_icntl_7": 2}
    assert c.solver.stokes_free == {}
    # the written case round-trips
    again = case_mod.from_dict(
        __import__("tomllib").loads(case_mod.to_toml(c.to_dict())), "again")
    assert again.to_dict() == c.to_dict()
