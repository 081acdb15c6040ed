"""Analytic physics without a mesh: the undisturbed background flows (Couette, double Couette,
Poiseuille) that set the channel's boundary data, and Jeffery's theory of an ellipse turning
in shear, the reference for demos, figures and tests."""

from fsi.lazy import exports

# public name -> the module of this package that defines it (a module names itself)
_HOME = {
    "flows": "flows",
    "DoubleCouette": "flows",
    "Poiseuille": "flows",
    "theory": "theory",
    "jeffery_rate": "theory",
    "jeffery_half_period": "theory",
    "jeffery_angle": "theory",
}

__all__, __getattr__, __dir__ = exports(__name__, _HOME)
