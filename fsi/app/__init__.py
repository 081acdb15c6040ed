"""The application (the top layer): run a case into a results directory, run a parameter study
of many cases (locally or with Dask), and the ``fsi`` command line."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "runner": "runner",
    "run_case": "runner",
    "RunSummary": "runner",
    "study": "study",
    "run_study": "study",
    "load_study": "study",
    "StudyError": "study",
    "cli": "cli",
    "main": "cli",
}

__all__ = [
    "runner",
    "run_case",
    "RunSummary",
    "study",
    "run_study",
    "load_study",
    "StudyError",
    "cli",
    "main",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
