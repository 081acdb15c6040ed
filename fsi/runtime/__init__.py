"""What every solver needs of the run's environment: PETSc options as dicts merged with the
user's and scoped to a solver's lifetime, MUMPS direct solves with their error checks,
wall-clock timings per phase, and the guard that turns a wall-clock limit or a stop request
into a clean end."""

from fsi.lazy import exports

# public name -> the module of this package that defines it (a module names itself)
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

__all__, __getattr__, __dir__ = exports(__name__, _HOME)
