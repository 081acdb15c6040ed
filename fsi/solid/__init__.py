"""The deformable solid (paper §3.2): hyperelastic laws as strain energies W(C), and the
Total-Lagrangian solid advanced by the Bathe two-substep scheme (Eq. 3.15) with PETSc SNES.
It knows nothing of fluids: its inputs per step are loads or prescribed motion."""

from fsi.lazy import exports

# public name -> the module of this package that defines it (a module names itself)
_HOME = {
    "solid": "solid",
    "Solid": "solid",
    "materials": "materials",
    "forms": "forms",
    "bathe": "bathe",
    "newton": "newton",
    "rigid_fit": "rigid_fit",
    "interface_maps": "interface_maps",
    "modes": "modes",
    "extension": "extension",
    "loads": "loads",
    "SubstepLoads": "loads",
    "PrescribedMotion": "loads",
    "SolidStep": "loads",
}

__all__, __getattr__, __dir__ = exports(__name__, _HOME)
