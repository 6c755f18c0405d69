"""The task: what a lab asks of a controller: its scenarios, their metrics and specs, the spread it is graded under.

A lab's task (a subclass of :class:`Task`) declares

* its scenarios (:meth:`Task.make_scenarios`: initial state, reference, disturbances, spec), made from
  the lab's *plant*, *numerics* and *scenario* parameters only (and those it names in
  :attr:`Task.also_reads`), so members of a sweep that differ only in a gain share them;
* its metrics, each one a method marked with :func:`metric`, which carries the metric's unit and
  description with its computation: the metrics a run is judged on are exactly those declared;
* its default controller (:meth:`Task.default_controller`), the stage cost whose negation is the dm_env
  reward, the spread ``reglab check`` grades under (:class:`Variations`) and where a run starts.

Today's :class:`reglab.Episode` is the task's per-run state: its seed, noise and report.
"""

from __future__ import annotations

import abc
import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Generic, TypeVar

import numpy as np

from reglab.errors import ReglabError
from reglab.model.parameters import Parameters
from reglab.model.spec import Metric

if TYPE_CHECKING:
    from reglab.model.plant_model import PlantModel
    from reglab.model.scenario import Scenario
    from reglab.simulation.trajectory import Trajectory

__all__ = ["TASK_GROUPS", "Task", "Tuning", "Variations", "metric"]

P = TypeVar("P", bound=Parameters)

#: The parameter groups a task's scenarios are made from.
TASK_GROUPS = ("plant", "numerics", "scenario")


@dataclass(frozen=True)
class Variations:
    """The spread a lab's controllers are graded under.

    Attributes
    ----------
    parameters : mapping
        Plant parameter -> relative half-width of its band (0.1: within +-10 % of the nominal value).
    initial_state : mapping
        State -> absolute half-width of its band around the scenario's initial value (the state's unit).
    why : str
        Why a band is narrower than +-10 %, when one is.
    """

    parameters: Mapping[str, float] = field(default_factory=dict)
    initial_state: Mapping[str, float] = field(default_factory=dict)
    why: str = ""


@dataclass(frozen=True)
class Tuning:
    """The knob a student turns first on this task, and a range worth trying: a parameter the controller
    is told (a gain, a weight, a scenario's size).  ``reglab sweep`` suggests it, and the test suite
    sweeps every registered lab along it and checks each member against its single run.
    """

    parameter: str
    low: float
    high: float

    def grid(self, n: int = 2) -> dict[str, tuple[float, float, int]]:
        """The axis as :func:`reglab.sweep`'s ``grid`` takes it: ``n`` values from low to high."""
        return {self.parameter: (self.low, self.high, n)}


def metric(unit: str | Callable[[Any], str], description: str) -> Callable[[Callable[..., float]], Any]:
    """Mark a task's method as the computation of the metric of its name, in ``unit``, measuring ``description``.

    The method takes ``(trajectory, scenario)`` and returns a float (NaN: the run was too short to measure
    it).  ``unit`` may be a function of the task, for a unit that depends on the parameters.
    """

    def mark(method: Callable[..., float]) -> Any:
        method.__reglab_metric__ = (unit, description)  # type: ignore[attr-defined]
        return method

    return mark


class Task(abc.ABC, Generic[P]):
    """Base of a lab's task (see the module docstring).

    Attributes
    ----------
    params : Parameters
        The lab's parameters (when it makes its scenarios: those of :data:`TASK_GROUPS` and
        :attr:`also_reads`).
    plant : PlantModel
        The lab's plant model.
    """

    #: The scenario ``reglab run`` runs when none is named.
    default_scenario: ClassVar[str]
    #: The spread ``reglab check`` grades controllers under (plant parameters, initial states).
    variations: ClassVar[Variations] = Variations()
    #: The knob to turn first, and its range (:class:`Tuning`).
    tuning: ClassVar[Tuning | None] = None
    #: Parameters of the controller group that the scenarios read.
    also_reads: ClassVar[tuple[str, ...]] = ()
    #: The metrics, by name: the methods marked with :func:`metric` (collected for each subclass).
    _metric_methods: ClassVar[dict[str, tuple[Any, str]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        found: dict[str, tuple[Any, str]] = {}
        for klass in reversed(cls.__mro__):
            for name, value in vars(klass).items():
                marked = getattr(value, "__reglab_metric__", None)
                if marked is not None:
                    found[name] = marked
        cls._metric_methods = found

    def __init__(self, params: P, plant: PlantModel[P]):
        self.params, self.plant = params, plant

    # ------------------------------------------------------------------ hooks
    # Every task has both (a lab without them cannot be made: Python says which is missing).
    @abc.abstractmethod
    def make_scenarios(self) -> Mapping[str, Scenario]:
        """The task's scenarios by name (they may depend on the plant, numerics and scenario parameters)."""

    @abc.abstractmethod
    def default_controller(self, scenario: Scenario) -> Any:
        """The controller ``reglab run`` uses when none is given."""

    def stage_cost(self, state: np.ndarray, inputs: np.ndarray, reference: np.ndarray) -> float:
        """The running cost whose negation is the dm_env reward (zero unless the task says otherwise)."""
        return 0.0

    # ---------------------------------------------------------------- metrics
    def metric_definitions(self) -> tuple[Metric, ...]:
        """Every metric the task computes, with its unit and description (see :func:`metric`)."""
        out = []
        for name, (unit, description) in self._metric_methods.items():
            compute = functools.partial(getattr(type(self), name), self)
            out.append(Metric(name, unit(self) if callable(unit) else unit, description, compute))
        return tuple(out)

    def metrics(self, trajectory: Trajectory, scenario: Scenario) -> dict[str, float]:
        """Every metric of one run (NaN for one the run was too short to measure)."""
        return {m.name: float(m.compute(trajectory, scenario)) for m in self.metric_definitions()}  # type: ignore[misc]

    # ---------------------------------------------------------------- a run's start
    def scenario_state(self, start: np.ndarray, scenario: Scenario) -> np.ndarray:
        """A copy of ``start`` (one entry per state) with ``scenario.initial_state`` written in.

        A state name the lab does not have is a ReglabError listing the ones it has.
        """
        states = self.plant.states
        state = np.array(start, dtype=float)
        for key, value in scenario.initial_state.items():
            if key not in states:
                names = ", ".join(states.names)
                raise ReglabError(f"unknown state {key!r} in scenario {scenario.name}; use one of {names}")
            state[states.index(key)] = value
        return state

    def initial_state(self, scenario: Scenario) -> np.ndarray:
        """The state at the start of ``scenario``: the first operating point's, then its ``initial_state``."""
        plant = self.plant
        return self.scenario_state(plant.point_state(plant.operating_point(None)), scenario)

    def initial_control(self, scenario: Scenario) -> np.ndarray:
        """The input before the first sample: the first operating point's (it fills delay buffers)."""
        return self.plant.point_input(self.plant.operating_point(None))
