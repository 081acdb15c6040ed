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

from importlib.metadata import version
from typing import TYPE_CHECKING

from fsi.lazy import exports

if TYPE_CHECKING:
    from fsi.app.runner import run_case
    from fsi.app.study import run_study
    from fsi.config.case import Case, load
    from fsi.io.timeseries import read_timeseries
    from fsi.simulation.simulation import Simulation

__version__ = version("fsi")

# public name -> the module below fsi that defines it
_HOME = {
    "Case": "config.case",
    "load": "config.case",
    "Simulation": "simulation.simulation",
    "run_case": "app.runner",
    "run_study": "app.study",
    "read_timeseries": "io.timeseries",
}

__all__ = ["Case", "Simulation", "__version__", "load", "read_timeseries", "run_case",
           "run_study"]
_, __getattr__, __dir__ = exports(__name__, _HOME)
