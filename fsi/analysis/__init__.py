"""Studies of a configuration without time stepping: the force-free velocities of rigid
particles held in place, from one mesh and one factorisation."""

from fsi.lazy import exports

# public name -> the module of this package that defines it (a module names itself)
_HOME = {
    "mobility": "mobility",
    "free_velocities": "mobility",
    "half_turn_error": "mobility",
    "jeffery_model": "jeffery_model",
}

__all__, __getattr__, __dir__ = exports(__name__, _HOME)
