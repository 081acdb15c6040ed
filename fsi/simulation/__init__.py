"""The time loop of one case (paper Fig. 3.2): remesh, fluid, transfer, particles, output, one
step after another; the checkpoints a run continues from exactly; and a sheared
suspension's rheology."""

from fsi.lazy import exports

# public name -> the module of this package that defines it (a module names itself)
_HOME = {
    "simulation3d": "simulation3d",
    "Simulation3D": "simulation3d",
    "step3d": "step3d",
    "RigidStep3D": "step3d",
    "simulation": "simulation",
    "Simulation": "simulation",
    "StepRecord": "simulation",
    "stepper": "stepper",
    "TimeStepper": "stepper",
    "domain": "domain",
    "loads": "loads",
    "diagnostics": "diagnostics",
    "SimulationStopped": "diagnostics",
    "scales": "scales",
    "choice": "choice",
    "stable_step": "stable_step",
    "state": "state",
    "snapshot": "snapshot",
    "SimulationState": "snapshot",
    "checkpoint": "checkpoint",
    "record": "record",
    "rheology": "rheology",
    "RheologyRecord": "rheology",
}

__all__, __getattr__, __dir__ = exports(__name__, _HOME)
