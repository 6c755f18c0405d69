"""What a lab is: a plant with named ports, typed parameters, operating points, scenarios and metrics.

A lab (one module in ``labs/`` beside one MJCF file in ``assets/mjcf/``) is a subclass of :class:`Lab`.
It declares

* its parameters (:attr:`Lab.parameter_type`, a :class:`reglab.Parameters` dataclass) and the named
  *parameter sets* that change some of them;
* its ports (:mod:`reglab.model.ports`): states (MuJoCo's ``[qpos, qvel, act]``), inputs (actuators, by
  name), measured outputs (sensors plus seeded noise) and references;
* its operating points, the MJCF's ``<keyframe>``s (for linearization and as start states);
* its scenarios (:class:`reglab.Scenario`) and the metrics their specs are judged on
  (:attr:`Lab.defined_metrics`), and its default controller.

Everything a lab declares is checked when the lab is made: a spec naming a metric the lab does not
compute, a panel or a line naming a column no run has, a scenario starting a state the lab lacks --
each raises there, with the names the lab does have.  Running a lab is :func:`reglab.run`; the
stepping loop lives in :mod:`reglab.simulation.loop`, once, for every lab.
"""

from __future__ import annotations

import copy
import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Generic, TypeVar, cast

import control
import mujoco
import numpy as np

from reglab.analysis import OperatingPoint, linearize, linearize_discrete, sensor_indices
from reglab.errors import ReglabError
from reglab.model.parameters import NoParameters, Parameters
from reglab.model.ports import InputPort, OutputPort, Port, Ports, ReferencePort, StatePort
from reglab.model.scenario import Scenario
from reglab.model.spec import Line, Metric
from reglab.simulation.plants import OutputMap

if TYPE_CHECKING:
    from reglab.model.physics import Physics
    from reglab.model.scenario import Episode
    from reglab.simulation.trajectory import Trajectory

__all__ = ["DerivedSignals", "Lab", "Variations", "compiler_message"]

P = TypeVar("P", bound=Parameters)

#: Computes rows ``start:stop`` of a run's derived signals (shape ``(stop - start, n_derived)``); made per run.
DerivedSignals = Callable[["Trajectory", int, int], np.ndarray]

#: The trajectory groups whose columns a lab knows before anything runs (``signal`` is the controller's).
LAB_GROUPS = ("state", "estimate", "reference", "input", "output", "derived")


def compiler_message(exc: Exception) -> str:
    """MuJoCo's parser or compiler error as one line.

    A plugin's own warning (its first line naming the plugin, e.g.
    ``reglab.fourtank: config key 'A1' = -1 is out of range...``) says more than the engine's
    "plugin->init failed", so it is preferred; MuJoCo also repeats it truncated, which is dropped.
    """
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    for line in lines:
        if line.startswith("reglab."):
            return line
    return " ".join(lines) or type(exc).__name__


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


class Lab(ABC, Generic[P]):
    """Base class of every lab.

    A subclass sets the class attributes below and implements :meth:`make_scenarios`,
    :meth:`default_controller` and :meth:`metrics`; usually also :meth:`edit_model` (the parameters
    written into the MJCF) and the ``make_*`` methods of its ports.  Construct it with a parameter set
    name and optional overrides::

        lab = PendulumLab("physical", {"m": 2.0})

    Attributes
    ----------
    params : Parameters
        The resolved parameters (the set, then the overrides), typed: ``lab.params.m``.
    model : mujoco.MjModel or None
        The compiled model for these parameters (None for an LTI lab).
    states, inputs, outputs, references, derived : Ports
        The lab's ports, addressed by position or name (``lab.outputs.index("theta")``).
    scenarios : dict[str, Scenario]
    operating_points : dict[str, OperatingPoint]
    """

    name: ClassVar[str]
    title: ClassVar[str]
    mjcf: ClassVar[str | None] = None
    #: The parameters' declaration.
    parameter_type: ClassVar[type[Parameters]] = NoParameters
    #: Named parameter sets: each names only what differs from the declaration's defaults.
    parameter_sets: ClassVar[Mapping[str, Mapping[str, float | str]]] = {"default": {}}
    default_parameter_set: ClassVar[str] = "default"
    default_scenario: ClassVar[str]
    #: Every metric :meth:`metrics` computes (see :meth:`metric_definitions`).
    defined_metrics: ClassVar[tuple[Metric, ...]] = ()
    #: What each operating point (keyframe) is.
    operating_point_descriptions: ClassVar[Mapping[str, str]] = {}
    #: The spread ``reglab check`` grades controllers under (plant parameters, initial states).
    variations: ClassVar[Variations] = Variations()
    #: The dm_control Physics subclass naming this lab's quantities (``reglab.model.physics.Physics`` when None).
    physics_class: ClassVar[type[Physics] | None] = None
    #: How the lab page's picture looks at the model: azimuth and elevation in degrees, and a factor on
    #: MuJoCo's default camera distance.
    picture_view: ClassVar[tuple[float, float, float]] = (90.0, -15.0, 1.0)
    #: Largest duration a scenario may be run for, in s (longer is refused as absurd).
    max_duration: ClassVar[float] = 1e5
    #: Largest number of control samples one run may take (memory guard).
    max_samples: ClassVar[int] = 20_000_000

    params: P
    model: mujoco.MjModel | None
    states: Ports[StatePort]
    inputs: Ports[InputPort]
    outputs: Ports[OutputPort]
    references: Ports[ReferencePort]
    derived: Ports[Port]
    operating_points: dict[str, OperatingPoint]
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

    def __init__(self, parameter_set: str | None = None, overrides: Mapping[str, Any] | None = None):
        # An empty name is a mistake to report, not a request for the default.
        self.parameter_set = self.default_parameter_set if parameter_set is None else parameter_set
        if self.parameter_set not in self.parameter_sets:
            raise ReglabError(
                f"unknown parameter set {self.parameter_set!r} for lab {self.name}; "
                f"use one of {', '.join(self.parameter_sets)}"
            )
        self.params = cast(
            P,
            self.parameter_type.resolve(self.parameter_sets[self.parameter_set], overrides or {}, owner=self.name),
        )
        from reglab.simulation.memo import made_once

        # In a sweep, members that differ only in parameters the definition does not read (a gain the
        # controller's design reads later) share one definition, made and checked once.
        self.__dict__.update(made_once(self, ("definition", self.parameter_set), self._define))
        # Each lab its own mappings (a script may add a scenario to one lab); their values are frozen.
        self.scenarios, self.operating_points = dict(self.scenarios), dict(self.operating_points)

    #: What :meth:`_define` makes: members of a sweep with equal definitions share these.
    _DEFINITION = ("model", "states", "inputs", "outputs", "references", "derived", "operating_points", "scenarios")

    def _define(self) -> dict[str, Any]:
        self.model = self.build_model()
        self.states = Ports("state", self.make_states())
        self.inputs = Ports("input", self._complete_inputs(self.make_inputs()))
        self.outputs = Ports("output", self.make_outputs())
        self.references = Ports("reference", self.make_references())
        self.derived = Ports("derived signal", self.derived_signals())
        self.operating_points = dict(self.make_operating_points())
        self.scenarios = dict(self.make_scenarios())
        self._check_definition()
        return {name: self.__dict__[name] for name in self._DEFINITION}

    # --------------------------------------------------------------- the model
    @property
    def plugins(self) -> bool:
        """Whether the model names reglab's C plugins (they are loaded before compiling)."""
        return False

    def build_model(self) -> mujoco.MjModel | None:
        """Compile the lab's MJCF with the parameters applied by :meth:`edit_model`."""
        mjcf = self.mjcf
        if mjcf is None:
            raise RuntimeError(f"lab {self.name} names no MJCF file")
        if self.plugins:
            from reglab.model.plugins import load_plugins

            load_plugins()
        from reglab.simulation.memo import made_once

        # In a sweep, a model is compiled once per distinct value of the parameters edit_model reads.
        return made_once(self, ("model", mjcf), lambda: self._compile(mjcf))

    def _compile(self, mjcf: str) -> mujoco.MjModel:
        from reglab.model.assets import mjcf_path

        path = mjcf_path(mjcf)

        def refuse(exc: Exception) -> ReglabError:
            return ReglabError(f"the MJCF of lab {self.name} ({path.name}) does not compile: {compiler_message(exc)}")

        try:
            spec = mujoco.MjSpec.from_file(str(path))
        except ValueError as exc:  # MuJoCo's parser message
            raise refuse(exc) from None
        self.edit_model(spec)
        try:
            return spec.compile()
        except ValueError as exc:  # MuJoCo's compiler message
            raise refuse(exc) from None

    def edit_model(self, spec: mujoco.MjSpec) -> None:
        """Write ``self.params`` into the model specification before it is compiled."""

    def mujoco_model(self) -> mujoco.MjModel:
        """The compiled model; a ReglabError for a lab without one."""
        if self.model is None:
            raise ReglabError(f"lab {self.name} has no MuJoCo model")
        return self.model

    def physics(self) -> Physics:
        """A dm_control ``Physics`` of this lab's model, for named access (``physics.named.data.qpos``)."""
        from reglab.model.physics import make_physics

        return make_physics(self.mujoco_model(), self.physics_class)

    # ------------------------------------------------------------------ ports
    def make_states(self) -> Sequence[StatePort]:
        """One port per entry of ``[qpos, qvel, act]``; by default named after the joints."""
        m = self.mujoco_model()
        names = [m.joint(m.dof_jntid[i]).name for i in range(m.nv)]
        return (
            [StatePort(n, "") for n in names]
            + [StatePort(f"{n}_dot", "") for n in names]
            + [StatePort(f"act{i}", "") for i in range(m.na)]
        )

    def make_inputs(self) -> Sequence[InputPort]:
        """One port per actuator (its range is filled in from the model's ``ctrlrange``)."""
        m = self.mujoco_model()
        return [InputPort(m.actuator(i).name, "") for i in range(m.nu)]

    def make_outputs(self) -> Sequence[OutputPort]:
        return []

    def make_references(self) -> Sequence[ReferencePort]:
        return []

    def derived_signals(self) -> Sequence[Port]:
        """Quantities computed from the true state after each block of samples (energies, violations...).

        They become the trajectory's ``derived`` columns and are recorded like every other signal;
        :meth:`derived_computation` computes them.
        """
        return ()

    def actuator_names(self) -> list[str]:
        """The MuJoCo actuator behind each input (an input port's ``actuator``, or its own name)."""
        return [p.actuator or p.name for p in self.inputs]

    def _complete_inputs(self, ports: Iterable[InputPort]) -> list[InputPort]:
        """The input ports with the actuators' ranges (``ctrlrange``; unlimited where the model says so)."""
        ports = list(ports)
        m = self.model
        if m is None:
            return ports
        out = []
        for port in ports:
            actuator = port.actuator or port.name
            aid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator)
            if aid < 0:
                known = ", ".join(m.actuator(i).name for i in range(m.nu))
                raise RuntimeError(
                    f"lab {self.name}: input {port.name} names no actuator {actuator!r}; there are {known}"
                )
            if m.actuator_ctrllimited[aid]:
                low, high = (float(v) for v in m.actuator_ctrlrange[aid])
                port = dataclasses.replace(port, low=low, high=high)
            out.append(port)
        return out

    @property
    def input_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper input bounds (the actuators' ranges; +-inf where unlimited)."""
        return np.array([p.low for p in self.inputs]), np.array([p.high for p in self.inputs])

    @property
    def input_offsets(self) -> np.ndarray | None:
        """What the runner adds to a controller's inputs (deviation inputs' operating values); None if all absolute."""
        if all(p.reference == "absolute" for p in self.inputs):
            return None
        return np.array([p.operating_value if p.reference == "deviation" else 0.0 for p in self.inputs])

    @property
    def control_period(self) -> float:
        """The default controller's sample time in s (parameter ``control_period`` when the lab has one)."""
        period = getattr(self.params, "control_period", None)
        return float(period) if period is not None else float(self.mujoco_model().opt.timestep)

    def columns(self) -> dict[str, str]:
        """Every trajectory column a run of this lab has whatever its controller, with its unit.

        The controller may add ``signal.*`` columns of its own (see :mod:`reglab.controllers.base`).
        """
        out = {"time": "s"}
        for group, ports in (
            ("state", self.states),
            ("estimate", self.states),
            ("reference", self.references),
            ("input", self.inputs),
            ("output", self.outputs),
            ("derived", self.derived),
        ):
            for port in ports:
                out[f"{group}.{port.name}"] = port.unit
        return out

    # --------------------------------------------------------------- the plant
    def input_order(self) -> np.ndarray | None:
        """Each input's actuator index in ``ctrl`` (None when the inputs are the actuators in order)."""
        m = self.mujoco_model()
        index = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in self.actuator_names()])
        return None if np.array_equal(index, np.arange(m.nu)) else index

    def plant_timestep(self) -> float:
        """The physics time step in s."""
        return float(self.mujoco_model().opt.timestep)

    def output_map(self) -> OutputMap:
        """How the measured outputs are read from ``sensordata`` and the state."""
        sensor_rows = [j for j, o in enumerate(self.outputs) if o.sensor]
        state_rows = [j for j, o in enumerate(self.outputs) if o.state]
        index, _ = sensor_indices(self.mujoco_model(), [self.outputs[j].sensor for j in sensor_rows])
        if index.size != len(sensor_rows):
            raise RuntimeError(f"lab {self.name}: each sensor output must name one entry (use 'name[j]')")
        state_index = [self.states.index(self.outputs[j].state) for j in state_rows]
        wrap_rows = [j for j, o in enumerate(self.outputs) if o.wrap]

        def ints(v: Sequence[int] | np.ndarray) -> np.ndarray:
            return np.asarray(v, dtype=int)

        return OutputMap(
            len(self.outputs), ints(index), ints(sensor_rows), ints(state_index), ints(state_rows), ints(wrap_rows)
        )

    def measurement_noise(self, rng: np.random.Generator, n_samples: int) -> np.ndarray:
        """Noise to add to the outputs at each sample: uniform in [-w/2, w/2] per output."""
        widths = np.array([o.noise_width for o in self.outputs], dtype=float)
        return (rng.random((n_samples, widths.size)) - 0.5) * widths

    def derived_computation(self, episode: Episode) -> DerivedSignals | None:
        """A function ``(trajectory, start, stop) -> rows`` for one run's derived signals (None: there are none).

        It is made once per run and called once per block of rows, in order, after the block's states,
        inputs, references and controller signals are final; it may keep state between blocks.
        """
        return None

    # -------------------------------------------------------- operating points
    def make_operating_points(self) -> Mapping[str, OperatingPoint]:
        """The model's keyframes (each described in :attr:`operating_point_descriptions`)."""
        m = self.mujoco_model()
        if m.nkey == 0:
            return {"default": OperatingPoint(name="default", description="the model's defaults at rest")}
        points = {}
        for k in range(m.nkey):
            name = m.key(k).name
            points[name] = OperatingPoint.from_keyframe(m, name, self.operating_point_descriptions.get(name, ""))
        return points

    def operating_point(self, name: str | None) -> OperatingPoint:
        """The operating point ``name`` (the first one when None)."""
        if name is None:
            name = next(iter(self.operating_points))
        if name not in self.operating_points:
            raise ReglabError(
                f"unknown operating point {name!r} for lab {self.name}; use one of {', '.join(self.operating_points)}"
            )
        return self.operating_points[name]

    def point_state(self, point: OperatingPoint) -> np.ndarray:
        """``[qpos, qvel, act]`` of an operating point, the model's defaults filled in."""
        return self._point(point)[0].copy()

    def point_input(self, point: OperatingPoint) -> np.ndarray:
        """``ctrl`` of an operating point (in the lab's input order)."""
        return self._point(point)[1].copy()

    def _point(self, point: OperatingPoint) -> tuple[np.ndarray, np.ndarray]:
        # An mjData costs more than the rest of a run's set-up on a small model; a sweep's members share
        # their lab, so the state and input of each point are worked out once per lab.
        cache = self.__dict__.setdefault("_point_cache", {})
        found = cache.get(id(point))
        if found is None or found[0] is not point:
            m = self.mujoco_model()
            index = self.input_order()
            # In a sweep, members with other gains have labs of their own but one compiled model (see
            # build_model): the point is then worked out once per model.  The entry holds the model, so
            # its id is not reused while the entry lives.
            from reglab.simulation.memo import active, value_key

            store = active()
            shared = None
            if store is not None:
                fields = (point.qpos, point.qvel, point.act, point.ctrl)
                order = None if index is None else tuple(int(i) for i in index)
                shared = ("operating point", id(m), value_key(fields), order)
                kept = store.get(shared)
                if kept is not None and kept[0] is m:
                    found = cache[id(point)] = (point, kept[1], kept[2])
                    return found[1], found[2]
            data = mujoco.MjData(m)
            point.apply(m, data)
            ctrl = data.ctrl.copy() if index is None else data.ctrl[index].copy()
            found = cache[id(point)] = (point, np.concatenate([data.qpos, data.qvel, data.act]), ctrl)
            if store is not None and shared is not None:
                store[shared] = (m, found[1], found[2])
        return found[1], found[2]

    # -------------------------------------------------------------- scenarios
    @abstractmethod
    def make_scenarios(self) -> Mapping[str, Scenario]:
        """The lab's scenarios by name (made per instance: they may depend on the parameters)."""

    def scenario(self, name: str | None) -> Scenario:
        """The scenario ``name`` (the lab's default when None)."""
        if name is None:
            name = self.default_scenario
        if name not in self.scenarios:
            raise ReglabError(f"unknown scenario {name!r} for lab {self.name}; use one of {', '.join(self.scenarios)}")
        return self.scenarios[name]

    def scenario_state(self, start: np.ndarray, scenario: Scenario) -> np.ndarray:
        """A copy of ``start`` (one entry per state) with ``scenario.initial_state`` written in.

        A state name the lab does not have is a ReglabError listing the ones it has.
        """
        state = np.array(start, dtype=float)
        for key, value in scenario.initial_state.items():
            if key not in self.states:
                names = ", ".join(self.states.names)
                raise ReglabError(f"unknown state {key!r} in scenario {scenario.name}; use one of {names}")
            state[self.states.index(key)] = value
        return state

    def initial_state(self, scenario: Scenario) -> np.ndarray:
        """The state at the start of ``scenario``: the first operating point's, then its ``initial_state``."""
        return self.scenario_state(self.point_state(self.operating_point(None)), scenario)

    def initial_control(self, scenario: Scenario) -> np.ndarray:
        """The input before the first sample: the first operating point's (it fills delay buffers)."""
        return self.point_input(self.operating_point(None))

    # ---------------------------------------------------------- linearization
    def linearize(self, at: str | None = None, dt: float | None = None) -> control.StateSpace:
        """The plant linearized at operating point ``at``: continuous, or discrete with sample time ``dt`` (s).

        States are the lab's states (MuJoCo's tangent coordinates when the model has quaternions),
        inputs its inputs, outputs its measured outputs (noise-free, and unwrapped).
        """
        from reglab.simulation.memo import active

        store = active()
        if store is None:
            return self._linearize(at, dt)
        # In a sweep, members sharing a definition (see __init__) share its linearizations; the entry
        # holds what the linearization is made from, so their ids are not reused while it lives.
        made_from = (self.model, self.states, self.inputs, self.outputs, self.operating_point(at))
        key = ("lab linearization", type(self), tuple(map(id, made_from)), repr(dt))
        kept = store.get(key)
        if kept is None or any(a is not b for a, b in zip(kept[0], made_from, strict=True)):
            kept = store[key] = (made_from, self._linearize(at, dt))
        return copy.deepcopy(kept[1])

    def _linearize(self, at: str | None, dt: float | None) -> control.StateSpace:
        m = self.mujoco_model()
        point = self.operating_point(at)
        sensor_outputs = [o for o in self.outputs if o.sensor]
        if self.input_order() is not None:
            raise ReglabError(f"lab {self.name}: linearize needs the inputs in the model's actuator order")
        kwargs: dict[str, Any] = dict(
            sensors=[o.sensor for o in sensor_outputs],
            state_names=self.states.names if m.nq == m.nv else None,
            input_names=self.inputs.names,
            output_names=[o.name for o in sensor_outputs],
        )
        if dt is None:
            plant = linearize(m, point, **kwargs)
        else:
            plant = linearize_discrete(m, point, dt=dt, **kwargs)
        if len(sensor_outputs) == len(self.outputs):
            return plant
        # Outputs that read a state directly: exact unit rows of C (in tangent coordinates).
        C = np.zeros((len(self.outputs), plant.nstates))
        D = np.zeros((len(self.outputs), plant.ninputs))
        rows = iter(range(len(sensor_outputs)))
        for j, o in enumerate(self.outputs):
            if o.sensor:
                k = next(rows)
                C[j], D[j] = plant.C[k], plant.D[k]
            else:
                index = self.states.index(o.state)
                if index < m.nq and m.nq != m.nv:
                    raise ReglabError(f"output {o.name} reads a position of a model with quaternions; use a sensor")
                C[j, index if index < m.nq else index - m.nq + m.nv] = 1.0
        return control.ss(
            plant.A,
            plant.B,
            C,
            D,
            plant.dt,
            states=list(plant.state_labels),
            inputs=list(plant.input_labels),
            outputs=self.outputs.names,
        )

    # ---------------------------------------------------------------- control
    @abstractmethod
    def default_controller(self, scenario: Scenario) -> Any:
        """The controller ``reglab run`` uses when none is given."""

    def metric_definitions(self) -> tuple[Metric, ...]:
        """Every metric :meth:`metrics` computes: :attr:`defined_metrics` (a lab whose units depend on its
        parameters overrides this)."""
        return self.defined_metrics

    @abstractmethod
    def metrics(self, trajectory: Trajectory, scenario: Scenario) -> dict[str, float]:
        """The metrics of :meth:`metric_definitions` computed from a trajectory (NaN: not measurable)."""

    def stage_cost(self, state: np.ndarray, inputs: np.ndarray, reference: np.ndarray) -> float:
        """The running cost whose negation is the dm_env reward (zero unless the lab says otherwise)."""
        return 0.0

    # ------------------------------------------------------------- recordings
    def lines(self, scenario: Scenario) -> Sequence[Line]:
        """Lines the recording draws besides the spec's guides (an actuator's limit, a switching level)."""
        return ()

    def panels(self) -> list[tuple[str, list[str]]]:
        """Time-series panels for the recording's blueprint: ``(title, [column, ...])``.

        By default one panel per state with its estimate and the output and reference of the same
        name, one panel per input; the recorder adds one for the controller's signals.
        """
        panels = []
        for s in self.states:
            cols = [f"state.{s.name}", f"estimate.{s.name}"]
            cols += [f"output.{o.name}" for o in self.outputs if o.name == s.name]
            cols += [f"reference.{r.name}" for r in self.references if r.name in (s.name, f"{s.name}_ref")]
            panels.append((f"{s.name} [{s.unit}]" if s.unit else s.name, cols))
        for u in self.inputs:
            panels.append((f"{u.name} [{u.unit}]" if u.unit else u.name, [f"input.{u.name}"]))
        return panels

    def record_block(self, rec: Any, trajectory: Trajectory, start: int, stop: int) -> None:
        """Log lab-specific entities for rows ``start:stop`` to the rerun stream ``rec`` (column-wise)."""

    def record_final(self, rec: Any, trajectory: Trajectory, scenario: Scenario) -> None:
        """Log lab-specific entities once at the end of a recorded run (targets, paths, frequency responses)."""

    def extra_views(self) -> list[Any]:
        """Additional rerun blueprint views for what :meth:`record_final` logs (rerun.blueprint views)."""
        return []

    # ------------------------------------------------------------- definition
    def _check_definition(self) -> None:
        """Refuse a lab whose declarations do not fit together (a lab author's mistake: RuntimeError)."""
        where = f"lab {self.name}"
        if self.default_scenario not in self.scenarios:
            raise RuntimeError(f"{where}: default scenario {self.default_scenario!r} is not defined")
        m = self.model
        if m is not None:
            if len(self.states) != m.nq + m.nv + m.na:
                raise RuntimeError(f"{where}: {len(self.states)} states for nq + nv + na = {m.nq + m.nv + m.na}")
            if len(self.inputs) != m.nu:
                raise RuntimeError(f"{where}: {len(self.inputs)} inputs for nu = {m.nu}")
            self.output_map()  # every output's sensor or state exists
        for name, point in self.operating_points.items():
            if not point.description:
                raise RuntimeError(f"{where}: operating point {name!r} has no description")
        known = self.columns()
        for scenario in self.scenarios.values():
            self._check_scenario(scenario, known)
        self._check_variations(where)

    def _check_variations(self, where: str) -> None:
        declared = self.parameter_type.declaration()
        for name, band in self.variations.parameters.items():
            if name not in declared or declared[name].group != "plant":
                raise RuntimeError(f"{where}: variations name {name!r}, which is not a plant parameter")
            if not 0 < band < 1:
                raise RuntimeError(f"{where}: the variation band of {name} must be in (0, 1); got {band}")
            if band < 0.1 and not self.variations.why:
                raise RuntimeError(
                    f"{where}: the band of {name} is narrower than +-10 % and variations.why says not why"
                )
        for name in self.variations.initial_state:
            if name not in self.states:
                raise RuntimeError(f"{where}: variations name state {name!r}, which the lab does not have")

    def _check_scenario(self, scenario: Scenario, known: Mapping[str, str]) -> None:
        where = f"lab {self.name}, scenario {scenario.name}"
        definitions = {m.name for m in scenario.metric_definitions(self)}
        for requirement in scenario.spec:
            if requirement.metric not in definitions:
                raise RuntimeError(
                    f"{where}: the spec names metric {requirement.metric!r}, which is not computed; "
                    f"the metrics are {', '.join(sorted(definitions)) or 'none'}"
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
        self.scenario_state(np.zeros(len(self.states)), scenario)

    def signal_columns(self, scenario: Scenario) -> list[tuple[str, str]]:
        """``(what, column)`` of every ``signal.*`` column the scenario's spec, lines and panels name.

        Those are the lab's own controller's signals, checked when it connects (:mod:`reglab.simulation.connection`).
        """
        return [(what, c) for what, c in self._named_columns(scenario) if c.startswith("signal.")]

    def _named_columns(self, scenario: Scenario) -> list[tuple[str, str]]:
        """``(what names it, column)`` for every column the scenario's requirements, lines and panels name."""
        columns = [(f"requirement {r.metric}", r.signal) for r in scenario.spec if r.signal is not None]
        columns += [(f"line {line.name}", line.signal) for line in scenario.lines(self)]
        columns += [(f"panel {title!r}", c) for title, cols in scenario.panels(self) for c in cols]
        return columns
