"""Particles as the coupler sees them: the protocols (rigid body, deformable), the rigid
particle and its implicit integrator, the deformable particle built on fsi.solid, the
catalogue of models a case file can name, and short-range contact."""

from fsi.lazy import exports

# public name -> the module of this package that defines it (a module names itself)
_HOME = {
    "rigid3d": "rigid3d",
    "RigidBody3D": "rigid3d",
    "RigidIntegrator3D": "rigid3d",
    "protocols": "protocols",
    "rigid": "rigid",
    "deformable": "deformable",
    "models": "models",
    "contact": "contact",
}

__all__, __getattr__, __dir__ = exports(__name__, _HOME)
