"""The application (the top layer): run a case into a results directory, run a parameter study
of many cases (locally or with Dask), and the ``fsi`` command line."""

from fsi.lazy import exports

# public name -> the module of this package that defines it (a module names itself)
_HOME = {
    "run3d": "run3d",
    "summary": "summary",
    "run_case_3d": "run3d",
    "runner": "runner",
    "run_case": "runner",
    "RunSummary": "summary",
    "study": "study",
    "run_study": "study",
    "load_study": "study",
    "StudyError": "study",
    "cli": "cli",
    "main": "cli",
}

__all__, __getattr__, __dir__ = exports(__name__, _HOME)
