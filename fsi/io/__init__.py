"""Results on disk: the results directory written while a run goes, reading its time series
back (numpy only), figures, animations, the progress line, and a study's summary table."""

from __future__ import annotations

import importlib
from typing import Any

# public name -> the module of this package that defines it (a module names itself);
# imported on first use (PEP 562), so importing the package imports none of its modules
_HOME = {
    "output": "output",
    "timeseries": "timeseries",
    "read_timeseries": "timeseries",
    "half_turn_time": "timeseries",
    "plots": "plots",
    "animate": "animate",
    "animate_dir": "animate",
    "progress": "progress",
    "Progress": "progress",
    "study_results": "study_results",
    "is_study": "study_results",
    "read_summary": "study_results",
}

__all__ = [
    "output",
    "timeseries",
    "read_timeseries",
    "half_turn_time",
    "plots",
    "animate",
    "animate_dir",
    "progress",
    "Progress",
    "study_results",
    "is_study",
    "read_summary",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{home}")
    return module if home == name else getattr(module, name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
