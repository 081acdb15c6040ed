"""The case file: its schema (every key declared once, with type, default, unit and help), TOML
loading, validation and defaults, the automatic mesh sizes, and the placement of a
``[suspension]``'s particles. Numpy and the standard
library only: importing it loads neither PETSc nor dolfinx, so a case can be read and
checked anywhere. ``python -m fsi.config`` writes docs/case-format.md."""

from fsi.lazy import exports

# public name -> the module of this package that defines it (a module names itself)
_HOME = {
    "three": "three",
    "case": "case",
    "Case": "case",
    "load": "case",
    "to_toml": "case",
    "apply_override": "case",
    "schema": "schema",
    "CaseError": "schema",
    "option": "schema",
    "section": "schema",
    "mesh_sizes": "mesh_sizes",
    "suspension": "suspension",
}

__all__, __getattr__, __dir__ = exports(__name__, _HOME)
