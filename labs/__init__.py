"""reglab's labs: MuJoCo plants with named signals, scenarios and specs, run in closed loop.

Run a lab's scenario with its default controller, or with your own::

    import labs

    result = labs.run("pendulum", "balance", seed=0, out="runs/pendulum.rrd")
    print(result.table())

    class MyController:
        def __init__(self, lab):
            self.L = [40.0, 35.0]
        def step(self, t, y, r):
            ...

    result = labs.run("pendulum", controller=MyController)
"""

from analysis.errors import ReglabError
from labs.core import (
    Disturbance,
    Guide,
    Lab,
    Output,
    Parameter,
    Reference,
    Requirement,
    Scenario,
    Signal,
    Spec,
    SpecRow,
)
from labs.registry import LABS, lab_class, lab_names, load_lab
from labs.runner import ControllerError, DivergenceError, RunResult, run, simulate
from labs.trajectory import Trajectory

__all__ = [
    "LABS",
    "ControllerError",
    "Disturbance",
    "DivergenceError",
    "Guide",
    "Lab",
    "Output",
    "Parameter",
    "Reference",
    "ReglabError",
    "Requirement",
    "RunResult",
    "Scenario",
    "Signal",
    "Spec",
    "SpecRow",
    "Trajectory",
    "lab_class",
    "lab_names",
    "load_lab",
    "run",
    "simulate",
]
