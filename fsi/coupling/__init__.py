"""How deformable particles and the fluid exchange interface data in a step: the explicit
scheme and its stable time step, the strong load and motion splits, and the IQN-ILS
acceleration of their fixed point."""

from fsi.lazy import exports

# public name -> the module of this package that defines it (a module names itself)
_HOME = {
    "contracts": "contracts",
    "CouplingScheme": "contracts",
    "StepInput": "contracts",
    "CouplingResult": "contracts",
    "CouplingDiverged": "contracts",
    "explicit": "explicit",
    "Explicit": "explicit",
    "strong": "strong",
    "StrongScheme": "strong",
    "load_split": "load_split",
    "LoadSplit": "load_split",
    "motion_split": "motion_split",
    "MotionSplit": "motion_split",
    "transfer": "transfer",
    "rigid_modes": "rigid_modes",
    "stability": "stability",
    "iqn": "iqn",
    "IQNILS": "iqn",
}

__all__, __getattr__, __dir__ = exports(__name__, _HOME)
