"""fsi: rigid and flexible particles carried by two-dimensional Stokes flow.

The Python API, for notebooks and scripts (the ``fsi`` command line does the same from a
shell):

```python
import fsi

case = fsi.load("demos/jeffery/coarse.toml")  # a validated Case
summary = fsi.run_case(case, "results/jeffery")  # writes a results directory
series = fsi.read_timeseries("results/jeffery/timeseries.csv")  # columns by name
```

``fsi.Simulation(case)`` is the time loop itself (``run``, ``close``), for a run driven from
Python; ``fsi.run_study`` runs a parameter study. The names are imported on first use
(PEP 562), so ``import fsi`` and ``import fsi.config`` load neither PETSc nor dolfinx.
"""

from __future__ import annotations

import importlib
from importlib.metadata import version
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fsi.app.runner import run_case
    from fsi.app.study import run_study
    from fsi.config.case import Case, load
    from fsi.io.timeseries import read_timeseries
    from fsi.simulation.simulation import Simulation

__version__ = version("fsi")

# public name -> the module that defines it
_HOME = {
    "Case": "fsi.config.case",
    "load": "fsi.config.case",
    "Simulation": "fsi.simulation.simulation",
    "run_case": "fsi.app.runner",
    "run_study": "fsi.app.study",
    "read_timeseries": "fsi.io.timeseries",
}

__all__ = [
    "Case",
    "Simulation",
    "__version__",
    "load",
    "read_timeseries",
    "run_case",
    "run_study",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(home), name)


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
