"""Quasi-static Stokes flow on the current mesh (paper §3.1): P2-P1 Taylor-Hood, its matrix
assembled at dolfinx's own speed, one MUMPS factorisation per mesh and many right-hand
sides, and the loads it puts on each particle boundary; a periodic channel's constraint
on the assembled system; the rigid bodies' velocities as unknowns of it, their
resistance its Schur complement."""

from fsi.lazy import exports

# public name -> the module of this package that defines it (a module names itself)
_HOME = {
    "assembly": "assembly",
    "assemble_aij": "assembly",
    "stokes3d": "stokes3d",
    "Stokes3D": "stokes3d",
    "stokes": "stokes",
    "StokesSolver": "stokes",
    "interface": "interface",
    "loop_flux": "interface",
    "loop_length": "interface",
    "periodic": "periodic",
    "PeriodicPairs": "periodic",
    "rigid_unknowns": "rigid_unknowns",
    "RigidUnknowns": "rigid_unknowns",
}

__all__, __getattr__, __dir__ = exports(__name__, _HOME)
