"""What a lab is: three small things made from its typed parameters: a plant model, a task and a presentation.

A lab (one module beside one MJCF file) is a subclass of :class:`Lab` that names

* its parameters (:attr:`Lab.parameter_type`, a :class:`reglab.Parameters` dataclass) and the named
  *parameter sets* that change some of them;
* its **plant model** (:attr:`Lab.plant_type`, a :class:`reglab.MujocoPlantModel` or
  :class:`reglab.LtiPlantModel`): the MJCF and how the parameters are written into it, the named ports
  (states bound to the model's joints and actuators, inputs, measured outputs, references, derived
  signals), the operating points and the linearization there;
* its **task** (:attr:`Lab.task_type`, a :class:`reglab.Task`): the scenarios, their metrics (each with
  its computation) and specs, the default controller, the spread ``reglab check`` grades under;
* its **presentation** (:attr:`Lab.presentation_type`, a :class:`reglab.Presentation`): the recording's
  panels and lines, what it logs besides the trajectory, the lab page's picture.

Everything a lab declares is checked when the lab is made: a spec naming a metric the task does not
compute, a panel or a line naming a column no run has, a state listed out of the model's order, a
scenario starting a state the lab lacks, ``edit_model`` naming an element the MJCF does not have -- each
raises there, with the names the lab does have.  Running a lab is :func:`reglab.run`; the loop lives in
:mod:`reglab.simulation.loop`, once, for every lab.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Generic, TypeVar

import control
import mujoco
import numpy as np

from reglab.errors import ReglabError
from reglab.model.parameters import NoParameters, Parameters
from reglab.model.plant_model import PLANT_GROUPS, PlantModel, PlantParameters, compiler_message
from reglab.model.ports import InputPort, OutputPort, Port, Ports, ReferencePort, StatePort
from reglab.model.presentation import Presentation
from reglab.model.scenario import Scenario
from reglab.model.task import TASK_GROUPS, Task, Variations

if TYPE_CHECKING:
    from reglab.analysis import OperatingPoint
    from reglab.model.physics import Physics
    from reglab.model.spec import Metric

__all__ = ["Lab", "SharedPieces", "Variations", "compiler_message"]

P = TypeVar("P", bound=Parameters)


@dataclass(frozen=True)
class SharedPieces:
    """What a lab may take from another one made before it: its plant model and its scenarios.

    A sweep's set-up (:class:`reglab.simulation.run.SetupCache`) hands them to members whose parameters
    agree in what the pieces read (:meth:`Lab.plant_key`, :meth:`Lab.scenarios_key`).
    """

    plant: PlantModel[Any] | None = None
    scenarios: Mapping[str, Scenario] | None = None
    #: The parameter set's name and the parameters, when the set-up has resolved them already (to find the rest).
    resolved: tuple[str, Parameters] | None = None


class Lab(Generic[P]):
    """Base class of every lab (see the module docstring).  Construct it with a parameter set name and
    optional overrides::

        lab = PendulumLab("physical", {"m": 2.0})

    Attributes
    ----------
    params : Parameters
        The resolved parameters (the set, then the overrides), typed: ``lab.params.m``.
    plant : PlantModel
        The plant model: ``lab.plant.model`` (the compiled ``MjModel``), ``lab.plant.states``, ...
    task : Task
        The task: its metrics, default controller, variations.
    presentation : Presentation
    scenarios : dict[str, Scenario]
        This lab's own mapping (a script may add a scenario to it).
    """

    name: ClassVar[str]
    title: ClassVar[str]
    #: The parameters' declaration.
    parameter_type: ClassVar[type[Parameters]] = NoParameters
    #: Named parameter sets: each names only what differs from the declaration's defaults.
    parameter_sets: ClassVar[Mapping[str, Mapping[str, float | str]]] = {"default": {}}
    default_parameter_set: ClassVar[str] = "default"
    #: The three pieces.
    plant_type: ClassVar[type[PlantModel[Any]]]
    task_type: ClassVar[type[Task[Any]]]
    presentation_type: ClassVar[type[Presentation]] = Presentation
    #: The lab's page (its physics, numbers and derivations: their one home), as a path relative to the
    #: lab's module; None for a lab without one.
    page: ClassVar[str | None] = None
    #: The sections its page must have (the suite checks every registered lab's page for them).
    page_sections: ClassVar[tuple[str, ...]] = ("## The plant", "## Scenarios and spec")
    #: Largest duration a scenario may be run for, in s (longer is refused as absurd).
    max_duration: ClassVar[float] = 1e5
    #: Largest number of control samples one run may take (memory guard).
    max_samples: ClassVar[int] = 20_000_000

    params: P
    plant: PlantModel[P]
    task: Task[P]
    presentation: Presentation
    scenarios: dict[str, Scenario]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        # A misspelt parameter in a set is an error when the lab's module is imported.
        if "parameter_sets" in vars(cls) or "parameter_type" in vars(cls):
            for set_name, values in cls.parameter_sets.items():
                try:
                    cls.parameter_type.resolve(values, owner=getattr(cls, "name", cls.__name__))
                except ReglabError as exc:
                    raise TypeError(f"{cls.__name__}: parameter set {set_name!r}: {exc}") from None
            if cls.default_parameter_set not in cls.parameter_sets:
                raise TypeError(f"{cls.__name__}: default_parameter_set {cls.default_parameter_set!r} is not a set")

    def __init__(
        self,
        parameter_set: str | None = None,
        overrides: Mapping[str, Any] | None = None,
        *,
        shared: SharedPieces | None = None,
    ):
        shared = shared or SharedPieces()
        resolved = shared.resolved if shared.resolved is not None else self.resolve(parameter_set, overrides)
        self.parameter_set, self.params = resolved  # type: ignore[assignment]
        #: The overrides it was made with (with the class and the set, what makes this lab again).
        self.overrides: dict[str, Any] = dict(overrides or {})
        self.plant = shared.plant if shared.plant is not None else self.plant_type(self.params, self.name)
        self.task = self.task_type(self.params, self.plant)
        #: The scenarios as the task made them (shared between labs whose scenario parameters are equal).
        self.scenarios_made = shared.scenarios if shared.scenarios is not None else self.make_scenarios()
        # Each lab its own mapping (a script may add a scenario to one lab); the scenarios are frozen.
        self.scenarios = dict(self.scenarios_made)
        self.presentation = self.presentation_type(self)
        if shared.scenarios is None:
            self._check_definition()

    @classmethod
    def resolve(cls, parameter_set: str | None, overrides: Mapping[str, Any] | None) -> tuple[str, Parameters]:
        """The parameter set's name and the parameters it and ``overrides`` make (each value checked)."""
        # An empty name is a mistake to report, not a request for the default.
        name = cls.default_parameter_set if parameter_set is None else parameter_set
        if name not in cls.parameter_sets:
            raise ReglabError(
                f"unknown parameter set {name!r} for lab {cls.name}; use one of {', '.join(cls.parameter_sets)}"
            )
        return name, cls.parameter_type.resolve(cls.parameter_sets[name], overrides or {}, owner=cls.name)

    # ----------------------------------------------------------------- pieces
    def make_scenarios(self) -> Mapping[str, Scenario]:
        """The task's scenarios, made from the parameters they may read (plant, numerics, scenario, also_reads)."""
        view = PlantParameters(self.params, self.name, "the task's scenarios", TASK_GROUPS, self.task_type.also_reads)
        return dict(self.task_type(view, self.plant).make_scenarios())

    @classmethod
    def plant_key_of(cls, resolved: tuple[str, Parameters]) -> tuple[Any, ...]:
        """Equal for labs whose plant models are equal: the values of what a plant model reads."""
        _, params = resolved
        view = PlantParameters(params, cls.name, "the plant model", PLANT_GROUPS, cls.plant_type.also_reads)
        return ("plant model", cls, view.key())

    @classmethod
    def scenarios_key_of(cls, resolved: tuple[str, Parameters]) -> tuple[Any, ...]:
        """Equal for labs whose scenarios are equal: the values of what the scenarios read."""
        _, params = resolved
        view = PlantParameters(params, cls.name, "the task's scenarios", TASK_GROUPS, cls.task_type.also_reads)
        return ("scenarios", cls, cls.plant_key_of(resolved), view.key())

    # ---------------------------------------------------------- the plant's
    @property
    def model(self) -> mujoco.MjModel | None:
        """The compiled model (None for a python-control plant)."""
        return self.plant.model

    def mujoco_model(self) -> mujoco.MjModel:
        return self.plant.mujoco_model()

    @property
    def states(self) -> Ports[StatePort]:
        return self.plant.states

    @property
    def inputs(self) -> Ports[InputPort]:
        return self.plant.inputs

    @property
    def outputs(self) -> Ports[OutputPort]:
        return self.plant.outputs

    @property
    def references(self) -> Ports[ReferencePort]:
        return self.plant.references

    @property
    def derived(self) -> Ports[Port]:
        return self.plant.derived

    @property
    def operating_points(self) -> dict[str, OperatingPoint]:
        return self.plant.operating_points

    def operating_point(self, name: str | None) -> OperatingPoint:
        return self.plant.operating_point(name)

    def linearize(self, at: str | None = None, dt: float | None = None) -> control.StateSpace:
        """The plant linearized at operating point ``at``: continuous, or discrete with sample time ``dt`` (s).

        States are the lab's states (MuJoCo's tangent coordinates when the model has quaternions),
        inputs its inputs, outputs its measured outputs (noise-free, and unwrapped).
        """
        return self.plant.linearize(at, dt)

    @property
    def input_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self.plant.input_limits

    def physics(self) -> Physics:
        """A dm_control ``Physics`` of the lab's model, for named access (``physics.named.data.qpos``)."""
        physics = getattr(self.plant, "physics", None)
        if physics is None:
            raise ReglabError(f"lab {self.name} is a python-control LTI model: it has no MuJoCo physics")
        return physics()

    @property
    def control_period(self) -> float:
        """The default controller's sample time in s (parameter ``control_period`` when the lab has one)."""
        period = getattr(self.params, "control_period", None)
        if period is not None:
            return float(period)
        if self.plant.model is None:
            raise RuntimeError(f"lab {self.name} needs a control_period parameter")
        return float(self.plant.model.opt.timestep)

    # ----------------------------------------------------------- the task's
    @property
    def default_scenario(self) -> str:
        return self.task.default_scenario

    @property
    def variations(self) -> Variations:
        return self.task.variations

    def scenario(self, name: str | None) -> Scenario:
        """The scenario ``name`` (the lab's default when None)."""
        if name is None:
            name = self.default_scenario
        if name not in self.scenarios:
            raise ReglabError(f"unknown scenario {name!r} for lab {self.name}; use one of {', '.join(self.scenarios)}")
        return self.scenarios[name]

    def initial_state(self, scenario: Scenario) -> np.ndarray:
        """The state at the start of ``scenario``."""
        return self.task.initial_state(scenario)

    def initial_control(self, scenario: Scenario) -> np.ndarray:
        """The input before the first sample of ``scenario`` (it also fills delay buffers)."""
        return self.task.initial_control(scenario)

    def metric_definitions(self) -> tuple[Metric, ...]:
        return self.task.metric_definitions()

    # ----------------------------------------------------------- the record
    def columns(self) -> dict[str, str]:
        """Every trajectory column a run of this lab has whatever its controller, with its unit.

        The controller may add ``signal.*`` columns of its own (see :mod:`reglab.controllers.base`).
        """
        out = {"time": "s"}
        plant = self.plant
        for group, ports in (
            ("state", plant.states),
            ("estimate", plant.states),
            ("reference", plant.references),
            ("input", plant.inputs),
            ("output", plant.outputs),
            ("derived", plant.derived),
        ):
            for port in ports:
                out[f"{group}.{port.name}"] = port.unit
        return out

    def signal_columns(self, scenario: Scenario) -> list[tuple[str, str]]:
        """``(what, column)`` of every ``signal.*`` column the scenario's spec, lines and panels name.

        Those are the lab's own controller's signals, checked when it connects
        (:mod:`reglab.simulation.connection`).
        """
        return [(what, c) for what, c in self._named_columns(scenario) if c.startswith("signal.")]

    # ------------------------------------------------------------- definition
    def _check_definition(self) -> None:
        """Refuse a lab whose declarations do not fit together (a lab author's mistake: RuntimeError)."""
        where = f"lab {self.name}"
        if self.default_scenario not in self.scenarios:
            raise RuntimeError(f"{where}: default scenario {self.default_scenario!r} is not defined")
        known = self.columns()
        for scenario in self.scenarios.values():
            self._check_scenario(scenario, known)
        self._check_variations(where)
        self._check_tuning(where)

    @classmethod
    def page_path(cls) -> Path | None:
        """Where :attr:`page` is (None when the lab declares none, or the file is not installed here)."""
        if cls.page is None:
            return None
        path = (Path(inspect.getfile(cls)).parent / cls.page).resolve()
        return path if path.is_file() else None

    def _check_tuning(self, where: str) -> None:
        tuning = self.task.tuning
        if tuning is None:
            return
        declared = self.parameter_type.declaration()
        if tuning.parameter not in declared:
            raise RuntimeError(
                f"{where}: the task's tuning names {tuning.parameter!r}, which is not a parameter; "
                f"use one of {', '.join(declared)}"
            )
        if not tuning.low < tuning.high:
            raise RuntimeError(f"{where}: the task's tuning range {tuning.low:g}:{tuning.high:g} is empty")
        for value in (tuning.low, tuning.high):
            try:
                declared[tuning.parameter].parse(value)
            except ReglabError as exc:
                raise RuntimeError(f"{where}: the task's tuning: {exc}") from None

    def _check_variations(self, where: str) -> None:
        declared = self.parameter_type.declaration()
        variations = self.variations
        for name, band in variations.parameters.items():
            if name not in declared or declared[name].group != "plant":
                raise RuntimeError(f"{where}: variations name {name!r}, which is not a plant parameter")
            if not 0 < band < 1:
                raise RuntimeError(f"{where}: the variation band of {name} must be in (0, 1); got {band}")
            if band < 0.1 and not variations.why:
                raise RuntimeError(
                    f"{where}: the band of {name} is narrower than +-10 % and variations.why says not why"
                )
        for name in variations.initial_state:
            if name not in self.states:
                raise RuntimeError(f"{where}: variations name state {name!r}, which the lab does not have")

    def _check_scenario(self, scenario: Scenario, known: Mapping[str, str]) -> None:
        where = f"lab {self.name}, scenario {scenario.name}"
        definitions = scenario.metric_definitions(self)
        for m in definitions:
            if m.compute is None:
                raise RuntimeError(f"{where}: metric {m.name} has no computation")
        names = {m.name for m in definitions}
        for requirement in scenario.spec:
            if requirement.metric not in names:
                raise RuntimeError(
                    f"{where}: the spec names metric {requirement.metric!r}, which is not computed; "
                    f"the metrics are {', '.join(sorted(names)) or 'none'}"
                )
        for what, column in self._named_columns(scenario):
            if column not in known and not column.startswith("signal."):
                raise RuntimeError(
                    f"{where}: {what} names {column!r}, which no run has; the columns are {', '.join(known)}"
                )
        if len(scenario.reference.initial) != len(self.references):
            raise RuntimeError(
                f"{where}: the reference has {len(scenario.reference.initial)} values for "
                f"{len(self.references)} reference ports"
            )
        self.task.scenario_state(np.zeros(len(self.states)), scenario)

    def _named_columns(self, scenario: Scenario) -> list[tuple[str, str]]:
        """``(what names it, column)`` for every column the scenario's requirements, lines and panels name."""
        columns = [(f"requirement {r.metric}", r.signal) for r in scenario.spec if r.signal is not None]
        columns += [(f"line {line.name}", line.signal) for line in scenario.lines(self)]
        columns += [(f"panel {title!r}", c) for title, cols in scenario.panels(self) for c in cols]
        return columns
