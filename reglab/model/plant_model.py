"""The plant model: a lab's plant, made from its parameters: the model, its ports, its operating points.

A lab's plant model (a subclass of :class:`MujocoPlantModel` beside its MJCF file, or of
:class:`reglab.model.lti_plant.LtiPlantModel` for a python-control plant) says what the plant is: how its
parameters are written into the model (:meth:`MujocoPlantModel.edit_model`), its named ports (states,
inputs, measured outputs, references, derived signals), its operating points (the MJCF's keyframes) and
its linearization there.  It is made from the lab's *plant* and *numerics* parameters only, and those it
names in :attr:`PlantModel.also_reads`: reading any other is an error when it is made, so a sweep's set-up
may share one plant model between members whose plant parameters are equal
(:mod:`reglab.simulation.setup`).  Once made it does not change.
"""

from __future__ import annotations

import abc
import copy
import dataclasses
import inspect
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Generic, TypeVar

import control
import mujoco
import numpy as np

from reglab.analysis import OperatingPoint, linearize, linearize_discrete, sensor_indices
from reglab.errors import ReglabError
from reglab.model.parameters import Parameters
from reglab.model.ports import InputPort, OutputPort, Port, Ports, ReferencePort, StatePort
from reglab.simulation.plants import OutputMap

if TYPE_CHECKING:
    from reglab.model.physics import Physics
    from reglab.model.scenario import Episode

__all__ = ["ModelSpec", "MujocoPlantModel", "PlantModel", "PlantParameters", "compiler_message"]

#: Where each plant model class's MJCF was found (a sweep makes many plant models of one class).
_FOUND_MJCF: dict[tuple[type, str], Path] = {}
#: Each MJCF file parsed once (keyed on its path, size and modification time): a plant model edits a copy,
#: a tenth of a parse's cost.
_PARSED: dict[tuple[str, int, int], mujoco.MjSpec] = {}


def _parsed(path: Path) -> mujoco.MjSpec:
    """A fresh copy of the MjSpec parsed from ``path`` (parsed again when the file changes)."""
    stat = path.stat()
    key = (str(path), stat.st_size, stat.st_mtime_ns)
    spec = _PARSED.get(key)
    if spec is None:
        spec = _PARSED[key] = mujoco.MjSpec.from_file(str(path))
    return spec.copy()


P = TypeVar("P", bound=Parameters)

#: The parameter groups a plant model reads.
PLANT_GROUPS = ("plant", "numerics")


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


class PlantParameters:
    """A lab's parameters as a piece of it may read them: the groups it is made from, and the names it adds.

    Reading another parameter is a lab author's mistake (RuntimeError) said when the piece is made: a
    sweep shares the piece between members that differ only in what it does not read.
    """

    def __init__(self, params: Parameters, lab: str, what: str, groups: Sequence[str], also: Sequence[str]):
        declared = type(params).declaration()
        allowed = {n for n, info in declared.items() if info.group in groups} | set(also)
        unknown = sorted(set(also) - set(declared))
        if unknown:
            raise RuntimeError(f"lab {lab}: {what} also_reads {', '.join(unknown)}, which are not its parameters")
        object.__setattr__(self, "_params", params)
        object.__setattr__(self, "_allowed", frozenset(allowed))
        object.__setattr__(self, "_where", (lab, what, tuple(groups), declared))

    def __getattr__(self, name: str) -> Any:
        params = object.__getattribute__(self, "_params")
        lab, what, groups, declared = object.__getattribute__(self, "_where")
        if name in declared and name not in object.__getattribute__(self, "_allowed"):
            raise RuntimeError(
                f"lab {lab}: {what} reads parameter {name} (a {declared[name].group} parameter); it is made from the "
                f"{' and '.join(groups)} parameters: name {name} in its also_reads"
            )
        return getattr(params, name)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("a lab's parameters are read-only")

    def key(self) -> tuple[tuple[str, str], ...]:
        """The values this view lets through: equal keys make equal pieces."""
        params = object.__getattribute__(self, "_params")
        allowed = object.__getattribute__(self, "_allowed")
        return tuple((n, repr(getattr(params, n))) for n in type(params).declaration() if n in allowed)


class ModelSpec:
    """The model specification ``edit_model`` writes the parameters into: ``mujoco.MjSpec``, whose element
    look-ups (``body``, ``joint``, ``geom``, ``site``, ``actuator``, ``sensor``...) refuse a name the MJCF
    does not have with one line naming the ones it has (an ``MjSpec`` gives None, and the edit a raw
    AttributeError)."""

    #: Each element look-up, and the plural the spec lists them under.
    _ELEMENTS: ClassVar[dict[str, str]] = {
        "body": "bodies",
        "joint": "joints",
        "geom": "geoms",
        "site": "sites",
        "actuator": "actuators",
        "sensor": "sensors",
        "camera": "cameras",
        "light": "lights",
        "material": "materials",
        "tendon": "tendons",
        "equality": "equalities",
        "key": "keys",
    }

    def __init__(self, spec: mujoco.MjSpec, lab: str, mjcf: str):
        self._spec, self._lab, self._mjcf = spec, lab, mjcf

    @property
    def spec(self) -> mujoco.MjSpec:
        """The ``mujoco.MjSpec`` itself."""
        return self._spec

    def __getattr__(self, name: str) -> Any:
        found = getattr(self._spec, name)
        if name not in self._ELEMENTS:
            return found

        def element(element_name: str) -> Any:
            item = found(element_name)
            if item is None:
                plural = self._ELEMENTS[name]
                existing = [e.name for e in getattr(self._spec, plural, ()) if e.name]
                raise RuntimeError(
                    f"lab {self._lab}: edit_model names {name} {element_name!r}, which {self._mjcf} does not have; "
                    f"its {plural} are {', '.join(existing) or 'none'}"
                )
            return item

        return element


class PlantModel(abc.ABC, Generic[P]):
    """Base of a lab's plant model (see the module docstring); made by its lab, once per plant parameters.

    Attributes
    ----------
    params : PlantParameters
        The parameters it may read (see :attr:`also_reads`).
    model : mujoco.MjModel or None
        The compiled model (None for a python-control plant).
    states, inputs, outputs, references, derived : Ports
        The ports, addressed by position or name (``plant.outputs.index("theta")``).
    operating_points : dict[str, OperatingPoint]
    """

    #: Parameters of other groups than plant and numerics that the plant model reads (its keyframes, say).
    also_reads: ClassVar[tuple[str, ...]] = ()
    #: What each operating point (keyframe) is.
    operating_point_descriptions: ClassVar[Mapping[str, str]] = {}

    params: P
    model: mujoco.MjModel | None
    states: Ports[StatePort]
    inputs: Ports[InputPort]
    outputs: Ports[OutputPort]
    references: Ports[ReferencePort]
    derived: Ports[Port]
    operating_points: dict[str, OperatingPoint]

    def __init__(self, params: P, lab: str):
        self.lab_name = lab
        self.params = PlantParameters(params, lab, "the plant model", PLANT_GROUPS, self.also_reads)  # type: ignore[assignment]
        self._linearizations: dict[tuple[Any, ...], control.StateSpace] = {}
        self._points: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.model = self.build_model()
        self.states = Ports("state", self.make_states())
        self.inputs = Ports("input", self._complete_inputs(self.make_inputs()))
        self.outputs = Ports("output", self.make_outputs())
        self.references = Ports("reference", self.make_references())
        self.derived = Ports("derived signal", self.derived_signals())
        self.operating_points = dict(self.make_operating_points())
        self.check()

    # ------------------------------------------------------------------- hooks
    def build_model(self) -> mujoco.MjModel | None:
        """The simulator's model (a subclass's)."""
        return None

    def make_states(self) -> Sequence[StatePort]:
        return ()

    def make_inputs(self) -> Sequence[InputPort]:
        return ()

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

    def derived_computation(self, episode: Episode) -> Any:
        """A function ``(trajectory, start, stop) -> rows`` for one run's derived signals (None: there are none).

        It is made once per run and called once per block of rows, in order, after the block's states,
        inputs, references and controller signals are final; it may keep state between blocks.
        """
        return None

    def make_operating_points(self) -> Mapping[str, OperatingPoint]:
        return {}

    def _complete_inputs(self, ports: Iterable[InputPort]) -> list[InputPort]:
        return list(ports)

    def check(self) -> None:
        """Refuse a plant model whose declarations do not fit together (a lab author's mistake: RuntimeError)."""
        for name, point in self.operating_points.items():
            if not point.description:
                raise RuntimeError(f"lab {self.lab_name}: operating point {name!r} has no description")

    # ----------------------------------------------------------------- queries
    def mujoco_model(self) -> mujoco.MjModel:
        """The compiled model; a ReglabError for a plant without one."""
        if self.model is None:
            raise ReglabError(f"lab {self.lab_name} has no MuJoCo model")
        return self.model

    @property
    def input_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper input bounds (the actuators' ranges; +-inf where unlimited)."""
        return np.array([p.low for p in self.inputs]), np.array([p.high for p in self.inputs])

    @property
    def input_offsets(self) -> np.ndarray | None:
        """What the runner adds to a controller's inputs (deviation inputs' operating values); None if all absolute."""
        if all(p.variable == "absolute" for p in self.inputs):
            return None
        return np.array([p.operating_value if p.variable == "deviation" else 0.0 for p in self.inputs])

    def measurement_noise(self, rng: np.random.Generator, n_samples: int) -> np.ndarray:
        """Noise to add to the outputs at each sample: uniform in [-w/2, w/2] per output."""
        widths = np.array([o.noise_width for o in self.outputs], dtype=float)
        return (rng.random((n_samples, widths.size)) - 0.5) * widths

    def operating_point(self, name: str | None) -> OperatingPoint:
        """The operating point ``name`` (the first one when None)."""
        if name is None:
            name = next(iter(self.operating_points))
        if name not in self.operating_points:
            raise ReglabError(
                f"unknown operating point {name!r} for lab {self.lab_name}; "
                f"use one of {', '.join(self.operating_points)}"
            )
        return self.operating_points[name]

    def point_state(self, point: OperatingPoint) -> np.ndarray:
        """The state at an operating point, the model's defaults filled in."""
        return self._point(point)[0].copy()

    def point_input(self, point: OperatingPoint) -> np.ndarray:
        """``ctrl`` at an operating point (in the lab's input order)."""
        return self._point(point)[1].copy()

    @abc.abstractmethod
    def _point(self, point: OperatingPoint) -> tuple[np.ndarray, np.ndarray]:
        """The state ``[qpos, qvel, act]`` and the input (in the lab's order) at ``point``."""

    def linearize(self, at: str | None = None, dt: float | None = None) -> control.StateSpace:
        """The plant linearized at operating point ``at``: continuous, or discrete with sample time ``dt`` (s).

        Made once per plant model and point (a sweep's members sharing the plant model share it); each
        caller gets its own copy.
        """
        point = self.operating_point(at)
        key = (point.name, repr(dt))
        if key not in self._linearizations:
            self._linearizations[key] = self._linearize(point, dt)
        return copy.deepcopy(self._linearizations[key])

    @abc.abstractmethod
    def _linearize(self, point: OperatingPoint, dt: float | None) -> control.StateSpace:
        """The plant linearized at ``point`` (continuous, or discrete with sample time ``dt``), made anew."""

    def plant_timestep(self) -> float:
        """The physics time step in s."""
        return float(self.mujoco_model().opt.timestep)

    @abc.abstractmethod
    def output_map(self) -> OutputMap:
        """How the measured outputs are read from the sensors and the state."""

    def input_order(self) -> np.ndarray | None:
        """Each input's actuator index in ``ctrl`` (None when the inputs are the actuators in order)."""
        return None


class MujocoPlantModel(PlantModel[P]):
    """A plant simulated by MuJoCo: the lab's MJCF file (``mjcf``, in ``assets/mjcf`` or a path) with the
    parameters written in by :meth:`edit_model`.

    The states are MuJoCo's ``[qpos, qvel, act]``, each port bound by name to its joint or actuator
    (:class:`reglab.StatePort`); the inputs are actuators by name (their range filled in from
    ``ctrlrange``); the operating points are the model's keyframes.
    """

    #: The MJCF file: a path relative to the module defining the plant (a lab of one's own keeps its MJCF
    #: beside its module), else a name in reglab's ``assets/mjcf``; or an absolute path.
    mjcf: ClassVar[str]
    #: The dm_control Physics subclass naming this plant's quantities (``reglab.model.physics.Physics`` when None).
    physics_class: ClassVar[type[Physics] | None] = None

    @property
    def plugins(self) -> bool:
        """Whether the model names reglab's C plugins (they are loaded before compiling)."""
        return False

    def mjcf_path(self) -> Path:
        """Where :attr:`mjcf` is: beside the plant's module, else among reglab's assets."""
        from reglab.model.assets import mjcf_dir

        found = _FOUND_MJCF.get((type(self), self.mjcf))
        if found is not None and found.is_file():
            return found
        beside = Path(inspect.getfile(type(self))).parent / self.mjcf
        path = mjcf_dir() / self.mjcf
        for candidate in (beside, path):
            if candidate.is_file():
                _FOUND_MJCF[(type(self), self.mjcf)] = candidate
                return candidate
        raise ReglabError(
            f"lab {self.lab_name}: MJCF file {self.mjcf!r} is neither beside its module ({beside.parent}) nor among "
            f"reglab's assets ({path.parent}); put it beside the module"
        )

    def build_model(self) -> mujoco.MjModel:
        """Compile the MJCF with the parameters applied by :meth:`edit_model`."""
        if self.plugins:
            from reglab.model.plugins import load_plugins

            load_plugins()
        path = self.mjcf_path()

        def refuse(exc: Exception) -> ReglabError:
            return ReglabError(
                f"the MJCF of lab {self.lab_name} ({path.name}) does not compile: {compiler_message(exc)}"
            )

        try:
            spec = _parsed(path)
        except ValueError as exc:  # MuJoCo's parser message
            raise refuse(exc) from None
        self.edit_model(ModelSpec(spec, self.lab_name, path.name))
        try:
            return spec.compile()
        except ValueError as exc:  # MuJoCo's compiler message
            raise refuse(exc) from None

    def edit_model(self, mjcf: ModelSpec) -> None:
        """Write ``self.params`` into the model specification before it is compiled."""

    def physics(self) -> Physics:
        """A dm_control ``Physics`` of this model, for named access (``physics.named.data.qpos``)."""
        from reglab.model.physics import make_physics

        return make_physics(self.mujoco_model(), self.physics_class)

    # ------------------------------------------------------------------ ports
    def make_states(self) -> Sequence[StatePort]:
        """One port per entry of ``[qpos, qvel, act]``, named after the joints and actuators."""
        m = self.mujoco_model()
        joints = [m.joint(m.dof_jntid[i]).name for i in range(m.nv)]
        acts: list[StatePort] = []
        for a in range(m.nu):
            for e in range(int(m.actuator_actnum[a])):
                acts.append(StatePort(f"act{len(acts)}", "", actuator=m.actuator(a).name, entry=e))
        return (
            [StatePort(n, "", joint=n) for n in joints]
            + [StatePort(f"{n}_dot", "", joint=n, quantity="velocity") for n in joints]
            + acts
        )

    def make_inputs(self) -> Sequence[InputPort]:
        """One port per actuator (its range is filled in from the model's ``ctrlrange``)."""
        m = self.mujoco_model()
        return [InputPort(m.actuator(i).name, "") for i in range(m.nu)]

    def actuator_names(self) -> list[str]:
        """The MuJoCo actuator behind each input (an input port's ``actuator``, or its own name)."""
        return [p.actuator or p.name for p in self.inputs]

    def _complete_inputs(self, ports: Iterable[InputPort]) -> list[InputPort]:
        """The input ports with the actuators' ranges (``ctrlrange``; unlimited where the model says so)."""
        m = self.mujoco_model()
        out = []
        for port in ports:
            actuator = port.actuator or port.name
            aid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator)
            if aid < 0:
                known = ", ".join(m.actuator(i).name for i in range(m.nu))
                raise RuntimeError(
                    f"lab {self.lab_name}: input {port.name} names no actuator {actuator!r}; there are {known}"
                )
            if m.actuator_ctrllimited[aid]:
                low, high = (float(v) for v in m.actuator_ctrlrange[aid])
                port = dataclasses.replace(port, low=low, high=high)
            out.append(port)
        return out

    def input_order(self) -> np.ndarray | None:
        m = self.mujoco_model()
        index = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in self.actuator_names()])
        return None if np.array_equal(index, np.arange(m.nu)) else index

    def output_map(self) -> OutputMap:
        sensor_rows = [j for j, o in enumerate(self.outputs) if o.sensor]
        state_rows = [j for j, o in enumerate(self.outputs) if o.state]
        index, _ = sensor_indices(self.mujoco_model(), [self.outputs[j].sensor for j in sensor_rows])
        if index.size != len(sensor_rows):
            raise RuntimeError(f"lab {self.lab_name}: each sensor output must name one entry (use 'name[j]')")
        state_index = [self.states.index(self.outputs[j].state) for j in state_rows]
        wrap_rows = [j for j, o in enumerate(self.outputs) if o.wrap]

        def ints(v: Sequence[int] | np.ndarray) -> np.ndarray:
            return np.asarray(v, dtype=int)

        return OutputMap(
            len(self.outputs), ints(index), ints(sensor_rows), ints(state_index), ints(state_rows), ints(wrap_rows)
        )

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

    def _point(self, point: OperatingPoint) -> tuple[np.ndarray, np.ndarray]:
        # An mjData costs more than the rest of a run's set-up on a small model: each point's state and input
        # are worked out once per plant model (a sweep's members share it).
        found = self._points.get(point.name)
        if found is None or self.operating_points.get(point.name) is not point:
            m = self.mujoco_model()
            index = self.input_order()
            data = mujoco.MjData(m)
            point.apply(m, data)
            ctrl = data.ctrl.copy() if index is None else data.ctrl[index].copy()
            found = (np.concatenate([data.qpos, data.qvel, data.act]), ctrl)
            if self.operating_points.get(point.name) is point:
                self._points[point.name] = found
        return found

    # ---------------------------------------------------------- linearization
    def _linearize(self, point: OperatingPoint, dt: float | None) -> control.StateSpace:
        m = self.mujoco_model()
        sensor_outputs = [o for o in self.outputs if o.sensor]
        if self.input_order() is not None:
            raise ReglabError(f"lab {self.lab_name}: linearize needs the inputs in the model's actuator order")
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

    # ------------------------------------------------------------- definition
    def check(self) -> None:
        super().check()
        m = self.mujoco_model()
        where = f"lab {self.lab_name}"
        if len(self.states) != m.nq + m.nv + m.na:
            raise RuntimeError(f"{where}: {len(self.states)} states for nq + nv + na = {m.nq + m.nv + m.na}")
        if len(self.inputs) != m.nu:
            raise RuntimeError(f"{where}: {len(self.inputs)} inputs for nu = {m.nu}")
        self._check_state_bindings()
        self.output_map()  # every output's sensor or state exists

    def _check_state_bindings(self) -> None:
        """Each state port is the entry of ``[qpos, qvel, act]`` its joint or actuator names, in that order."""
        m = self.mujoco_model()
        where = f"lab {self.lab_name}"
        expected: list[str | None] = [None] * len(self.states)
        for k, port in enumerate(self.states):
            if port.joint:
                jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, port.joint)
                if jid < 0:
                    names = ", ".join(m.joint(i).name for i in range(m.njnt))
                    raise RuntimeError(f"{where}: state {port.name} names joint {port.joint!r}; the joints are {names}")
                if int(m.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                    raise RuntimeError(
                        f"{where}: state {port.name} names joint {port.joint}, which is not a hinge or slide"
                    )
                index = int(m.jnt_qposadr[jid]) if port.quantity == "position" else m.nq + int(m.jnt_dofadr[jid])
            elif port.actuator:
                aid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, port.actuator)
                if aid < 0 or not 0 <= port.entry < int(m.actuator_actnum[aid]):
                    raise RuntimeError(
                        f"{where}: state {port.name} names {port.element}, which the model's actuators do not have"
                    )
                index = m.nq + m.nv + int(m.actuator_actadr[aid]) + port.entry
            else:
                raise RuntimeError(
                    f"{where}: state {port.name} names no joint or actuator; bind it: "
                    f"StatePort({port.name!r}, ..., joint=NAME, quantity='position'|'velocity') or actuator=NAME"
                )
            if index < len(expected):
                expected[index] = port.name
            if index != k:
                order = ", ".join(str(n) for n in self._state_order())
                raise RuntimeError(
                    f"{where}: state {port.name} is {port.element}, entry {index} of [qpos, qvel, act], but is listed "
                    f"as entry {k}; list the states in the model's order: {order}"
                )

    def _state_order(self) -> list[str]:
        """The model's ``[qpos, qvel, act]`` entries in words."""
        m = self.mujoco_model()
        out = [""] * (m.nq + m.nv + m.na)
        for j in range(m.njnt):
            name = m.joint(j).name
            out[int(m.jnt_qposadr[j])] = f"joint {name}'s position"
            out[m.nq + int(m.jnt_dofadr[j])] = f"joint {name}'s velocity"
        for a in range(m.nu):
            for e in range(int(m.actuator_actnum[a])):
                out[m.nq + m.nv + int(m.actuator_actadr[a]) + e] = f"actuator {m.actuator(a).name}'s act[{e}]"
        return out
