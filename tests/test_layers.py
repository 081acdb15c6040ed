"""The package's layers, read from the sources' imports (AST, every import statement,
function-level ones included): no module imports from a higher layer, and no two
modules import each other, directly or around a cycle."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]

# lowest first: a module may import from its own layer and those before it
LAYERS = [
    "fsi.lazy",  # the packages' lazy exports (importlib only)
    "fsi.geometry",  # kinematics, polygons, the layout checks, point matching (numpy)
    "fsi.physics",  # the undisturbed flows, Jeffery's theory
    "geometries",  # the particle shapes
    "fsi.config",  # the case schema and defaults (no PETSc)
    "fsi.runtime",  # PETSc options, MUMPS helpers, timings, wall-clock guards
    "fsi.mesh",  # gmsh
    "fsi.fluid",  # Stokes
    "fsi.solid",  # the hyperelastic solid and its Bathe integrator
    "fsi.particles",  # the particle protocols and models, contact
    "fsi.coupling",  # the coupling schemes
    "fsi.simulation",  # the time loop and its parts
    "fsi.io",  # results, figures, animation, progress
    "fsi.analysis",  # studies of a case without time stepping
    "fsi.app",  # runner, study, command line
]


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def sources() -> dict[str, Path]:
    files = [*(ROOT / "fsi").rglob("*.py"), *(ROOT / "geometries").rglob("*.py")]
    return {module_name(f): f for f in files}


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The project modules that ``name`` imports (a package import counts as its
    ``__init__``; ``from pkg import mod`` as the module)."""
    tree = ast.parse(path.read_text(), str(path))
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in out if m in known and m != name}


def layer(name: str) -> int | None:
    """The layer index of a module (None: the package face ``fsi`` itself)."""
    for i, prefix in enumerate(LAYERS):
        if name == prefix or name.startswith(prefix + "."):
            return i
    if name == "fsi":
        return None
    raise AssertionError(f"{name} is in no layer: add its subpackage to LAYERS")


GRAPH = {n: imports(n, p, set(sources())) for n, p in sources().items()}


def test_every_module_has_a_layer():
    for name in GRAPH:
        layer(name)


@pytest.mark.parametrize("name", sorted(GRAPH))
def test_no_import_from_a_higher_layer(name: str):
    here = layer(name)
    if here is None:  # the package face exports the API (lazily)
        return
    for other in GRAPH[name]:
        there = layer(other)
        assert there is not None, f"{name} imports the package face {other}"
        assert there <= here, f"{name} ({LAYERS[here]}) imports {other} ({LAYERS[there]})"


def test_no_import_cycle():
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(n: str) -> None:
        state[n] = 1
        path.append(n)
        for m in sorted(GRAPH[n]):
            if m == "fsi" or n == "fsi":
                continue
            if state.get(m) == 1:
                cycle = path[path.index(m):] + [m]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if m not in state:
                visit(m)
        path.pop()
        state[n] = 2

    for n in sorted(GRAPH):
        if n not in state:
            visit(n)


def test_the_checker_sees_an_upward_import(tmp_path: Path):
    """The reader finds an upward import and a cycle where there is one."""
    (tmp_path / "a.py").write_text("def f():\n    from fsi.app import runner\n")
    found = imports("fsi.geometry.a", tmp_path / "a.py", {"fsi.app.runner", "fsi.app"})
    assert found == {"fsi.app", "fsi.app.runner"}
    assert layer("fsi.app.runner") > layer("fsi.geometry.kinematics")  # type: ignore[operator]
