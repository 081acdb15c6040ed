"""What every solver needs of the run's environment: PETSc options as dicts merged with the
user's and scoped to a solver's lifetime, MUMPS direct solves with their error checks,
wall-clock timings per phase, and the guard that turns a wall-clock limit or a stop request
into a clean end."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "petsc_options": "petsc_options",
    "OptionsScope": "petsc_options",
    "linalg": "linalg",
    "SolverError": "linalg",
    "mumps_lu": "linalg",
    "timings": "timings",
    "Timings": "timings",
    "guard": "guard",
    "Guard": "guard",
    "StepAborted": "guard",
}

__all__ = [
    "petsc_options",
    "OptionsScope",
    "linalg",
    "SolverError",
    "mumps_lu",
    "timings",
    "Timings",
    "guard",
    "Guard",
    "StepAborted",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
