"""Every kind of bad input ends in a message: exit status 2, the key (or path) named,
no traceback, nothing written. Table driven; each row is one mistake a user makes."""

from __future__ import annotations

from pathlib import Path

import pytest

from fsi.app.cli import main

from conftest import COUETTE_CHANNEL

BASE = COUETTE_CHANNEL + """[[particles]]
shape = "ellipse"
length = 0.009
aspect_ratio = 3.0
center = [0.0, 0.0]
[time]
dt = 0.5
end = 1.0
[mesh]
size_near = 0.0004
size_far = 0.002
[output]
every = 0
figures = false
"""

# (id, --set overrides, fragment the message must contain)
OVERRIDES = [
    ("kind", ["flow.kind=foo"], "flow.kind"),
    ("viscosity-zero", ["flow.viscosity=0"], "flow.viscosity"),
    ("viscosity-negative", ["flow.viscosity=-1"], "flow.viscosity"),
    ("viscosity-nan", ["flow.viscosity=nan"], "flow.viscosity"),
    ("viscosity-inf", ["flow.viscosity=inf"], "flow.viscosity"),
    ("viscosity-string", ['flow.viscosity="17"'], "flow.viscosity"),
    ("wall-speed-negative", ["flow.wall_speed=-1"], "flow.wall_speed"),
    ("max-speed-bool", ["flow.max_speed=true"], "flow.max_speed"),
    ("length-zero", ["channel.length=0"], "channel.length"),
    ("height-negative", ["channel.height=-0.02"], "channel.height"),
    ("follow-int", ["channel.follow=1"], "channel.follow"),
    ("strips-zero", ["mesh.strips=0"], "mesh.strips"),
    ("shape", ['particles.0.shape="star"'], "particles[0].shape"),
    ("particle-length-zero", ["particles.0.length=0"], "particles[0].length"),
    ("aspect-below-1", ["particles.0.aspect_ratio=0.5"], "particles[0].aspect_ratio"),
    ("aspect-huge", ["particles.0.aspect_ratio=1e9"], "particles[0].aspect_ratio"),
    ("center-nan", ["particles.0.center=[nan, 0.0]"], "particles[0].center"),
    ("center-inf", ["particles.0.center=[0.0, inf]"], "particles[0].center"),
    ("center-one", ["particles.0.center=[0.0]"], "particles[0].center"),
    ("center-string", ['particles.0.center="origin"'], "particles[0].center"),
    ("center-outside", ["particles.0.center=[1.0, 0.0]"], "particles[0].center"),
    ("center-at-wall", ["particles.0.center=[0.0, 0.0095]"], "particles[0].center"),
    ("angle-inf", ["particles.0.angle=inf"], "particles[0].angle"),
    ("angle-huge", ["particles.0.angle=1e300"], "particles[0].angle"),
    ("density-zero", ["particles.0.density=0"], "particles[0].density"),
    ("model", ['particles.0.model="elastic"'], "particles[0].model"),
    ("youngs-negative", ["particles.0.youngs_modulus=-5"], "particles[0].youngs_modulus"),
    ("poisson-half", ["particles.0.poisson_ratio=0.5"], "particles[0].poisson_ratio"),
    ("poisson-minus-one", ["particles.0.poisson_ratio=-1"], "particles[0].poisson_ratio"),
    ("damping-above-1", ["particles.0.damping_ratio=2"], "particles[0].damping_ratio"),
    ("plane", ['particles.0.plane="3d"'], "particles[0].plane"),
    ("curvature-rigid", ["particles.0.curvature=10"], "particles[0].curvature"),
    ("curvature-closed", ['particles.0.model="svk"', "particles.0.curvature=1e4"],
     "particles[0].curvature"),
    ("law", ['particles.0.law="hooke"'], "particles[0].law"),
    ("particle-unknown-key", ["particles.0.colour=1"], "particles[0].colour"),
    ("no-such-particle", ["particles.5.angle=3"], "particles[5]"),
    ("dt-zero", ["time.dt=0"], "time.dt"),
    ("dt-above-end", ["time.dt=20"], "time.dt"),
    ("end-negative", ["time.end=-1"], "time.end"),
    ("end-nan", ["time.end=nan"], "time.end"),
    ("stop-after-turn-negative", ["time.stop_after_turn=-5"], "time.stop_after_turn"),
    ("max-wall-negative", ["time.max_wall_per_step=-1"], "time.max_wall_per_step"),
    ("time-unknown-key", ["time.steps=10"], "time.steps"),
    ("adaptive-string", ['time.adaptive="yes"'], "time.adaptive"),
    ("time-tolerance-zero", ["time.tolerance=0"], "time.tolerance"),
    ("time-tolerance-one", ["time.tolerance=1"], "time.tolerance"),
    ("dt-min-negative", ["time.dt_min=-1"], "time.dt_min"),
    ("dt-min-above-max", ["time.dt_min=0.5", "time.dt_max=0.1"], "time.dt_min"),
    ("scheme", ['coupling.scheme="implicit"'], "coupling.scheme"),
    ("split", ['coupling.split="both"'], "coupling.split"),
    ("tolerance-zero", ["coupling.tolerance=0"], "coupling.tolerance"),
    ("tolerance-two", ["coupling.tolerance=2"], "coupling.tolerance"),
    ("max-iterations-zero", ["coupling.max_iterations=0"], "coupling.max_iterations"),
    ("max-iterations-float", ["coupling.max_iterations=1.5"], "coupling.max_iterations"),
    ("reuse-negative", ["coupling.reuse=-2"], "coupling.reuse"),
    ("size-near-negative", ["mesh.size_near=-0.001"], "mesh.size_near"),  # 0: automatic
    ("size-near-tiny", ["mesh.size_near=1e-6"], "mesh.size_near"),
    ("size-far-below-near", ["mesh.size_far=1e-5"], "mesh.size_far"),
    ("refine-negative", ["mesh.refine_distance=-1"], "mesh.refine_distance"),
    ("solid-size-negative", ["mesh.solid_size=-1"], "mesh.solid_size"),
    ("curved-string", ['mesh.curved="yes"'], "mesh.curved"),
    ("max-elements-zero", ["mesh.max_elements=0"], "mesh.max_elements"),
    ("short-axis-vs-mesh", ["particles.0.aspect_ratio=20"], "particles[0].length"),
    ("every-negative", ["output.every=-1"], "output.every"),
    ("fields-int", ["output.fields=0"], "output.fields"),
    ("checkpoint-every-negative", ["output.checkpoint_every=-2"], "output.checkpoint_every"),
    ("solver-not-table", ["solver.stokes=5"], "solver.stokes"),
    ("solver-bad-name", ["solver.svk.bad-name=1"], "solver.svk"),
    ("solver-list-value", ["solver.svk.snes_max_it=[1, 2]"], "solver.svk"),
    ("unknown-section", ["foo.bar=1"], "foo"),
    ("set-malformed", ["flow.viscosity"], "flow.viscosity"),
    ("set-no-section", ["viscosity=3"], "viscosity"),
]

TEXTS = [
    ("toml-syntax", BASE + "\n[flow\n", "not valid TOML"),
    ("no-particles", BASE.replace("[[particles]]", "[unused]"), "unused"),
    ("empty-particles", BASE.split("[[particles]]")[0] + "particles = []\n"
     + "[time]" + BASE.split("[time]")[1], "particles"),
    ("overlap", BASE + '[[particles]]\nshape = "ellipse"\nlength = 0.009\ncenter = [0.001, 0.0]\n',
     "particles[1].center"),
    ("duplicate-key", BASE.replace("viscosity = 17.0", "viscosity = 17.0\nviscosity = 3.0"),
     "not valid TOML"),
]


def check(capsys: pytest.CaptureFixture[str], args: list[str], fragment: str,
          out: Path) -> None:
    rc = main(args)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert fragment in err, err
    assert "Traceback" not in err
    assert not out.exists(), "something was written"


@pytest.mark.parametrize("overrides,fragment", [o[1:] for o in OVERRIDES],
                         ids=[o[0] for o in OVERRIDES])
def test_bad_value(tmp_path: Path, capsys, overrides: list[str], fragment: str):
    f = tmp_path / "case.toml"
    f.write_text(BASE)
    args = ["run", str(f), "-o", str(tmp_path / "out"), "--quiet"]
    for o in overrides:
        args += ["--set", o]
    check(capsys, args, fragment, tmp_path / "out")


@pytest.mark.parametrize("text,fragment", [t[1:] for t in TEXTS], ids=[t[0] for t in TEXTS])
def test_bad_case_file(tmp_path: Path, capsys, text: str, fragment: str):
    f = tmp_path / "case.toml"
    f.write_text(text)
    check(capsys, ["run", str(f), "-o", str(tmp_path / "out")], fragment, tmp_path / "out")


def test_binary_case_file(tmp_path: Path, capsys):
    f = tmp_path / "case.toml"
    f.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe")
    check(capsys, ["run", str(f), "-o", str(tmp_path / "out")], "not a text file",
          tmp_path / "out")


def test_latin1_case_file(tmp_path: Path, capsys):
    f = tmp_path / "case.toml"
    f.write_bytes(BASE.replace("[flow]", "# viscosit\xe9\n[flow]").encode("latin-1"))
    check(capsys, ["run", str(f), "-o", str(tmp_path / "out")], str(f), tmp_path / "out")


@pytest.mark.parametrize("what", ["missing", "directory"])
def test_case_file_not_a_file(tmp_path: Path, capsys, what: str):
    f = tmp_path / "case.toml"
    if what == "directory":
        f.mkdir()
    check(capsys, ["run", str(f), "-o", str(tmp_path / "out")], "no such case file",
          tmp_path / "out")


def _case(tmp_path: Path) -> Path:
    f = tmp_path / "case.toml"
    f.write_text(BASE)
    return f


def test_output_is_a_file(tmp_path: Path, capsys):
    out = tmp_path / "out"
    out.write_text("results")
    assert main(["run", str(_case(tmp_path)), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(out) in err and "not a directory" in err
    assert out.read_text() == "results"


@pytest.mark.parametrize("where", ["under-a-file", "proc", "sys", "too-long"])
def test_output_cannot_be_made(tmp_path: Path, capsys, where: str):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    out = {"under-a-file": blocker / "out", "proc": Path("/proc/fsi-results"),
           "sys": Path("/sys/fsi-results"), "too-long": tmp_path / ("d" * 300)}[where]
    assert main(["run", str(_case(tmp_path)), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(out) in err and "Traceback" not in err
    assert not _exists(out)


def _exists(p: Path) -> bool:
    try:
        return p.exists()
    except OSError:  # a name too long cannot exist
        return False


def test_output_not_empty_without_force(tmp_path: Path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["run", str(_case(tmp_path)), "-o", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "keep.txt").read_text() == "mine"


def test_resume_without_checkpoint(tmp_path: Path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    assert main(["run", str(_case(tmp_path)), "-o", str(out), "--resume"]) == 2
    assert "no checkpoint" in capsys.readouterr().err


@pytest.mark.parametrize("content", ["", "time,particle\n"])
def test_plot_without_rows(tmp_path: Path, capsys, content: str):
    (tmp_path / "timeseries.csv").write_text(content)
    assert main(["plot", str(tmp_path)]) == 2
    assert "no rows" in capsys.readouterr().err


def test_plot_not_a_results_directory(tmp_path: Path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    assert "not a results directory" in capsys.readouterr().err


def test_there_are_at_least_sixty_kinds():
    assert len(OVERRIDES) + len(TEXTS) + 16 >= 60
