"""The package face: ``fsi``'s Python API and every subpackage's ``__all__`` resolve to
the objects they name, lazily (``import fsi.config`` loads neither PETSc nor dolfinx)."""

from __future__ import annotations

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
SUBPACKAGES = sorted(
    f"fsi.{p.parent.name}" for p in (ROOT / "fsi").glob("*/__init__.py")
)


def test_the_api_names_the_right_objects():
    import fsi
    from fsi.app.runner import run_case
    from fsi.app.study import run_study
    from fsi.config.case import Case, load
    from fsi.io.timeseries import read_timeseries
    from fsi.simulation.simulation import Simulation

    assert fsi.load is load
    assert fsi.Case is Case
    assert fsi.Simulation is Simulation
    assert fsi.run_case is run_case
    assert fsi.run_study is run_study
    assert fsi.read_timeseries is read_timeseries
    assert set(fsi.__all__) == {"Case", "Simulation", "__version__", "load",
                                "read_timeseries", "run_case", "run_study"}
    assert isinstance(fsi.__version__, str) and fsi.__version__
    with pytest.raises(AttributeError):
        fsi.no_such_name  # noqa: B018


@pytest.mark.parametrize("name", ["fsi", *SUBPACKAGES])
def test_every_public_name_resolves(name: str):
    package = importlib.import_module(name)
    assert package.__doc__ and package.__doc__.strip(), f"{name} has no docstring"
    assert package.__all__, f"{name} has an empty __all__"
    assert len(set(package.__all__)) == len(package.__all__), f"{name}: a name twice"
    for public in package.__all__:
        obj = getattr(package, public)
        assert obj is not None, f"{name}.{public}"
        if hasattr(obj, "__module__") and not isinstance(obj, str):
            assert obj.__module__.startswith(name), f"{name}.{public} is {obj.__module__}'s"
    assert set(package.__all__) <= set(dir(package))


def test_every_subpackage_has_a_face():
    assert {"fsi.config", "fsi.geometry", "fsi.simulation", "fsi.app"} <= set(SUBPACKAGES)
    for name in SUBPACKAGES:
        modules = {p.stem for p in (ROOT / name.replace(".", "/")).glob("[a-z]*.py")}
        listed = set(importlib.import_module(name).__all__)
        assert modules - {"__main__"} <= listed, f"{name}: modules not in __all__"


def test_importing_the_config_loads_no_petsc():
    code = ("import sys, fsi, fsi.config, fsi.geometry\n"
            "fsi.config.Case, fsi.load, fsi.geometry.rotation\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('petsc4py', 'dolfinx', 'mpi4py', 'ufl', 'basix')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", out.stdout
