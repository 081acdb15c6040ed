"""PETSc options as dicts, the dolfinx way: a solver's defaults merged with the user's.

Each solver has a ``default_petsc_options()`` (names without the prefix). The case's
``[solver]`` tables override them, and options in the ``PETSC_OPTIONS`` environment
variable win over both (fsi does not pass its command line to PETSc). The merged
options live in the database under the solver's prefix while the solver does (MUMPS
reads its ICNTLs at every factorisation) and are removed at :meth:`OptionsScope.close`,
so one run's choices never leak into the next one in the same process.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

from petsc4py import PETSc

OptionValue = str | int | float | bool


def merged(defaults: Mapping[str, OptionValue],
           user: Mapping[str, OptionValue] | None = None) -> dict[str, OptionValue]:
    """``defaults`` overridden by ``user`` (the case's [solver] table)."""
    return {**defaults, **(user or {})}


def _text(value: OptionValue) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def given_by_user() -> set[str]:
    """Option names (without the dash) in the PETSC_OPTIONS environment variable."""
    out = set()
    for tok in os.environ.get("PETSC_OPTIONS", "").split():
        if tok.startswith("-") and len(tok) > 1 and not tok[1].isdigit() and tok[1] != ".":
            out.add(tok[1:])
    return out


class OptionsScope:
    """The options of one solver under ``prefix`` in PETSc's database, for its lifetime.
    Ours overwrite whatever the database holds under that name (a solver that was never
    closed leaves its options behind), except the user's in the PETSC_OPTIONS
    environment variable (options given otherwise, e.g. in a .petscrc, are overwritten:
    use the case's [solver] tables)."""

    def __init__(self, prefix: str, options: Mapping[str, OptionValue]) -> None:
        self.prefix = prefix
        self._db = PETSc.Options()
        self._mine: list[str] = []
        user = given_by_user()
        for key, value in options.items():
            name = prefix + key
            if name in user:
                continue  # given in PETSC_OPTIONS: that wins
            self._db.setValue(name, _text(value))
            self._mine.append(name)

    def close(self) -> None:
        for name in self._mine:
            if self._db.hasName(name):
                self._db.delValue(name)
        self._mine = []
