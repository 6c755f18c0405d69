"""Labs whose plant is a python-control LTI model instead of a MuJoCo model.

Some of the thesis's labs are pure transfer-function exercises (Lab 2, feedforward from the
reference, is one): there is no mechanism to simulate, only

    dx/dt = A x + B u,    y = C x

An :class:`LtiPlantModel` is a lab's plant model whose ``model`` is None and whose plant is such a
``control.StateSpace``.  Everything else is the same as for a MuJoCo lab: the same runner
(:func:`reglab.run`) steps it, the same recorder writes it (time series only: there is no 3D scene),
the same command line runs it (``reglab run``, ``reglab linearize``, ``--json``), and
:func:`reglab.simulation.env.make_environment` gives it as a dm_env environment.

The plant is stepped *exactly* (:class:`reglab.simulation.plants.LtiPlants`): the controller's input is
held between samples (zero-order hold), and over a hold of ``k`` physics steps the state moves by
``x <- Phi x + Gamma u``, the plant's zero-order-hold discretization over ``k dt`` (``control.c2d``): the
exact solution of the ODE for a constant input.  There is no integration error to tune away; the physics
step ``timestep`` (class attribute, 10 us) only sets the grid a controller's sample time must fall on.
"""

from __future__ import annotations

import dataclasses
import math
from abc import abstractmethod
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import control
import mujoco
import numpy as np

from reglab.analysis import OperatingPoint
from reglab.errors import ReglabError
from reglab.model.parameters import Parameters
from reglab.model.plant_model import PlantModel
from reglab.model.ports import InputPort, OutputPort, StatePort
from reglab.simulation.plants import OutputMap
from reglab.validation import sample_time

__all__ = ["LtiOperatingPoint", "LtiPlantModel"]

P = TypeVar("P", bound=Parameters)


@dataclass(frozen=True)
class LtiOperatingPoint(OperatingPoint):
    """An operating point of an LTI plant: a state and an input (no MuJoCo qpos/qvel/act)."""

    state: tuple[float, ...] = ()
    input: tuple[float, ...] = ()

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        raise ReglabError(f"operating point {self.name!r} belongs to an LTI plant, not to a MuJoCo model")

    def to_dict(self, model: mujoco.MjModel | None = None) -> dict[str, Any]:
        return {"name": self.name, "state": list(self.state), "input": list(self.input)}


class LtiPlantModel(PlantModel[P]):
    """A plant that is a continuous ``control.StateSpace`` (``model`` is None).

    A subclass implements :meth:`make_system` (the plant, with named states, inputs and outputs) and
    declares its ports (or takes the system's labels without units; a state port is the system's state of
    its name).  An ``input_limit`` parameter, when present, bounds every input to ``+-input_limit``; a
    ``noise_width`` parameter, when present, is the uniform measurement noise on every output.
    """

    #: Physics step in s: a controller's sample time must be a whole multiple of it.  The plant is stepped
    #: exactly over a whole hold, so this sets no accuracy, only the grid of admissible sample times.
    timestep: ClassVar[float] = 1e-5
    #: ``|state|`` beyond this counts as a diverged run.
    state_limit: ClassVar[float] = 1e9

    system: control.StateSpace

    @abstractmethod
    def make_system(self) -> control.StateSpace:
        """The plant: continuous, strictly proper, with state, input and output labels."""

    def build_model(self) -> None:
        system = self.make_system()
        if not isinstance(system, control.StateSpace) or system.isdtime():
            raise RuntimeError(f"lab {self.lab_name}: make_system must return a continuous control.StateSpace")
        if np.any(np.asarray(system.D) != 0):
            raise RuntimeError(
                f"lab {self.lab_name}: make_system must return a strictly proper plant (D = 0): its output is read "
                "before the controller chooses the input of the same sample"
            )
        self.system = system
        return None

    def make_states(self) -> Sequence[StatePort]:
        limit = self.state_limit
        return [StatePort(n, "", low=-limit, high=limit) for n in self.system.state_labels]

    def make_inputs(self) -> Sequence[InputPort]:
        return [InputPort(n, "") for n in self.system.input_labels]

    def make_outputs(self) -> Sequence[OutputPort]:
        # ``sensor`` names the plant's output row (there is no MuJoCo sensor: the plant reads C x).
        width = float(getattr(self.params, "noise_width", 0.0))
        return [OutputPort(n, "", sensor=n, noise_width=width) for n in self.system.output_labels]

    def _complete_inputs(self, ports: Iterable[InputPort]) -> list[InputPort]:
        limit = float(getattr(self.params, "input_limit", math.inf))
        return [dataclasses.replace(p, low=-limit, high=limit) for p in ports]

    def make_operating_points(self) -> Mapping[str, OperatingPoint]:
        return {
            "origin": LtiOperatingPoint(
                name="origin",
                description="the origin (a linear plant is the same model at every operating point)",
                state=(0.0,) * self.system.nstates,
                input=(0.0,) * self.system.ninputs,
            )
        }

    def _point(self, point: OperatingPoint) -> tuple[np.ndarray, np.ndarray]:
        state = np.array(getattr(point, "state", ()) or np.zeros(self.system.nstates), dtype=float)
        control_ = np.array(getattr(point, "input", ()) or np.zeros(self.system.ninputs), dtype=float)
        return state, control_

    def plant_timestep(self) -> float:
        return float(self.timestep)

    def output_map(self) -> OutputMap:
        """Every output is its row of ``C x`` (the plants' sensors), in order."""
        rows = np.arange(len(self.outputs), dtype=int)
        empty = np.zeros(0, dtype=int)
        return OutputMap(len(self.outputs), rows, rows, empty, empty, empty)

    def check(self) -> None:
        super().check()
        if self.states.names != list(self.system.state_labels) or len(self.inputs) != self.system.ninputs:
            raise RuntimeError(
                f"lab {self.lab_name}: its state ports must be its system's states, by name and in order "
                f"({', '.join(self.system.state_labels)}), and its inputs its system's inputs"
            )
        if len(self.outputs) != self.system.noutputs:
            raise RuntimeError(
                f"lab {self.lab_name}: {len(self.outputs)} outputs for a system with {self.system.noutputs}"
            )

    def _linearize(self, point: OperatingPoint, dt: float | None) -> control.StateSpace:
        """The plant itself (it is linear: its linearization at every operating point is the same model).

        With ``dt`` (s), its exact zero-order-hold discretization.
        """
        if dt is None:
            return self.system
        return control.c2d(self.system, sample_time(dt, high=1e4), method="zoh")
