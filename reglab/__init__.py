"""reglab: a physics lab for automatic control, after the demonstration labs of Hagernäs (2009).

Run a lab's scenario with its own controller, or with yours::

    import reglab

    result = reglab.run("pendulum", "balance", seed=0, out="runs/pendulum.rrd")
    print(result.table())

    class MyController:
        def __init__(self, lab):
            self.L = [40.0, 35.0]
        def step(self, t, y, r):
            ...

    result = reglab.run("pendulum", controller=MyController)

The namespace: :mod:`reglab.labs` (the labs), :mod:`reglab.controllers` (reusable controllers and the
controller protocol), :mod:`reglab.analysis` (linearization, Riccati, LQ and Kalman design, step metrics);
the machinery that runs, records and checks a lab lives in this package itself.
"""

import os
import sys
from importlib.metadata import PackageNotFoundError, version

if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    # Headless Linux has no window for MuJoCo's default (GLFW) renderer; EGL renders offscreen (the lab
    # pages' pictures).  Only a default: MUJOCO_GL set by the user wins, and mujoco reads it on import.
    os.environ.setdefault("MUJOCO_GL", "egl")

import importlib
from typing import TYPE_CHECKING, Any

from reglab.errors import ControllerError, DivergenceError, ReglabError, RiccatiError

# The rest is imported when first used: `import reglab` (and the command line's start) stays quick, and
# a Ctrl-C while MuJoCo loads reaches the command line's handler instead of a traceback.
_LAZY = {
    "make_environment": "reglab.simulation.env",
    "Lab": "reglab.model.lab",
    **dict.fromkeys(("ModelSpec", "MujocoPlantModel", "PlantModel"), "reglab.model.plant_model"),
    "LtiPlantModel": "reglab.model.lti_plant",
    **dict.fromkeys(("Task", "Tuning", "Variations", "metric"), "reglab.model.task"),
    "Presentation": "reglab.model.presentation",
    "Physics": "reglab.model.physics",
    **dict.fromkeys(("check", "CheckResult"), "reglab.teaching.check"),
    "compare": "reglab.teaching.compare",
    "grade": "reglab.teaching.grade",
    **dict.fromkeys(("Parameters", "choice", "quantity"), "reglab.model.parameters"),
    **dict.fromkeys(("InputPort", "OutputPort", "Port", "Ports", "ReferencePort", "StatePort"), "reglab.model.ports"),
    **dict.fromkeys(("lab_class", "lab_names", "load_lab"), "reglab.model.registry"),
    **dict.fromkeys(("RunResult", "run", "simulate"), "reglab.simulation.run"),
    **dict.fromkeys(("SweepResult", "sweep"), "reglab.sweeps.study"),
    **dict.fromkeys(("Disturbance", "Episode", "Reference", "Scenario"), "reglab.model.scenario"),
    **dict.fromkeys(
        (
            "AfterEachStep",
            "Bound",
            "FinalStretch",
            "Line",
            "Metric",
            "OvershootLimit",
            "Requirement",
            "SettlingBand",
            "Spec",
            "SpecRow",
        ),
        "reglab.model.spec",
    ),
    "Trajectory": "reglab.simulation.trajectory",
}
_SUBPACKAGES = ("analysis", "controllers", "labs")

if TYPE_CHECKING:
    from reglab.model.lab import Lab
    from reglab.model.lti_plant import LtiPlantModel
    from reglab.model.parameters import Parameters, choice, quantity
    from reglab.model.physics import Physics
    from reglab.model.plant_model import ModelSpec, MujocoPlantModel, PlantModel
    from reglab.model.ports import InputPort, OutputPort, Port, Ports, ReferencePort, StatePort
    from reglab.model.presentation import Presentation
    from reglab.model.registry import lab_class, lab_names, load_lab
    from reglab.model.scenario import Disturbance, Episode, Reference, Scenario
    from reglab.model.spec import (
        AfterEachStep,
        Bound,
        FinalStretch,
        Line,
        Metric,
        OvershootLimit,
        Requirement,
        SettlingBand,
        Spec,
        SpecRow,
    )
    from reglab.model.task import Task, Tuning, Variations, metric
    from reglab.simulation.env import make_environment
    from reglab.simulation.run import RunResult, run, simulate
    from reglab.simulation.trajectory import Trajectory
    from reglab.sweeps.study import SweepResult, sweep
    from reglab.teaching.check import CheckResult, check
    from reglab.teaching.compare import compare
    from reglab.teaching.grade import grade


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f"reglab.{name}")
    else:
        raise AttributeError(f"module 'reglab' has no attribute {name!r}")
    globals()[name] = value  # once imported, an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY, *_SUBPACKAGES})


try:
    __version__ = version("reglab")
except PackageNotFoundError:  # a checkout run without installing
    __version__ = "unknown"

__all__ = [
    "AfterEachStep",
    "Bound",
    "CheckResult",
    "ControllerError",
    "Disturbance",
    "DivergenceError",
    "Episode",
    "FinalStretch",
    "InputPort",
    "Lab",
    "Line",
    "LtiPlantModel",
    "Metric",
    "ModelSpec",
    "MujocoPlantModel",
    "OutputPort",
    "OvershootLimit",
    "Parameters",
    "Physics",
    "PlantModel",
    "Port",
    "Ports",
    "Presentation",
    "Reference",
    "ReferencePort",
    "ReglabError",
    "Requirement",
    "RiccatiError",
    "RunResult",
    "Scenario",
    "SettlingBand",
    "Spec",
    "SpecRow",
    "StatePort",
    "SweepResult",
    "Task",
    "Trajectory",
    "Tuning",
    "Variations",
    "check",
    "choice",
    "compare",
    "grade",
    "lab_class",
    "lab_names",
    "load_lab",
    "make_environment",
    "metric",
    "quantity",
    "run",
    "simulate",
    "sweep",
]
