"""The simulated plants under the closed loop: B members read and stepped together, behind one interface.

:class:`reglab.simulation.loop.ClosedLoop` talks to the physics only through :class:`Plants`: reset a
member, read every member's state and sensors into a sample, write their inputs and disturbances, step
them.  Three implementations, one per kind of simulator and size:

* :class:`MujocoSingle`: one member on one ``MjData`` with raw ``mujoco`` calls (a single run: the
  loop's cost per sample is a few Python calls around ``mj_step``);
* :class:`MujocoBatch`: many members on ``mujoco.batch.Batch`` (C threads, the GIL released; each
  member keeps its own ``MjData``, solver warmstart and plugin config, and may have its own model);
* :class:`LtiPlants`: python-control LTI plants, stepped exactly (zero-order hold).

A MuJoCo step is ``mj_step`` ``nstep`` times, then the stages the measured outputs need
(:func:`output_stage`), the same for one member or many, so a member of a batch is bit for bit its
single run.  Another backend (a GPU batch) implements :class:`Plants` too; the loop does not change.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Protocol

import control
import mujoco
import mujoco.batch
import numpy as np

from reglab.errors import ReglabError

__all__ = [
    "LtiPlants",
    "MujocoBatch",
    "MujocoSingle",
    "OutputMap",
    "PlantError",
    "Plants",
    "flat_view",
    "mujoco_plants",
    "output_stage",
    "read_from_state",
]

_STATE = mujoco.mjtState.mjSTATE_QPOS | mujoco.mjtState.mjSTATE_QVEL | mujoco.mjtState.mjSTATE_ACT
_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION
_BAD_STATE_WARNINGS = {
    mujoco.mjtWarning.mjWARN_BADQPOS: "qpos",
    mujoco.mjtWarning.mjWARN_BADQVEL: "qvel",
    mujoco.mjtWarning.mjWARN_BADQACC: "qacc",
}


class PlantError(Exception):
    """The physics gave up during a step (MuJoCo's bad qpos/qvel/qacc warnings); the message says which."""


@dataclass(frozen=True)
class OutputMap:
    """Where each measured output comes from: entries of the sensors or of the state ``[qpos, qvel, act]``.

    ``wrap_rows`` are outputs folded into ``[-pi, pi)`` after the noise is added.  ``sensors`` (state
    indices) and ``states`` slices stand for the common cases of consecutive entries in order.
    """

    size: int
    sensor_index: np.ndarray
    sensor_rows: np.ndarray
    state_index: np.ndarray
    state_rows: np.ndarray
    wrap_rows: np.ndarray

    @functools.cached_property
    def sensor_slice(self) -> slice | None:
        """The sensors read, when every output is one of consecutive sensor entries in order."""
        return _consecutive(self.sensor_index, self.sensor_rows, self.state_rows)

    @functools.cached_property
    def state_slice(self) -> slice | None:
        """The states read, when every output is one of consecutive state entries in order."""
        return _consecutive(self.state_index, self.state_rows, self.sensor_rows)

    def key(self) -> tuple[object, ...]:
        """Equal for maps that read the same entries the same way (members of one batch need one)."""
        return (*(tuple(int(v) for v in getattr(self, f)) for f in _FIELDS), self.size)

    def gather(self, sensors: np.ndarray, states: np.ndarray, noise: np.ndarray) -> np.ndarray:
        """Rows of outputs, ``gather(sensors, states) + noise``, wrapped (each argument (rows, ...))."""
        block = np.empty((noise.shape[0], self.size))
        block[:, self.sensor_rows] = sensors[:, self.sensor_index]
        block[:, self.state_rows] = states[:, self.state_index]
        out = block + noise
        self.wrap(out)
        return out

    def wrap(self, out: np.ndarray) -> None:
        """The wrapped outputs of rows ``out`` folded into ``[-pi, pi)``, in place."""
        wrap = self.wrap_rows
        if wrap.size:
            out[:, wrap] = (out[:, wrap] + math.pi) % (2.0 * math.pi) - math.pi


_FIELDS = ("sensor_index", "sensor_rows", "state_index", "state_rows", "wrap_rows")


def _consecutive(index: np.ndarray, rows: np.ndarray, others: np.ndarray) -> slice | None:
    if not index.size or others.size or not np.array_equal(rows, np.arange(index.size)):
        return None
    if not np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return None
    return slice(int(index[0]), int(index[-1]) + 1)


def read_from_state(model: mujoco.MjModel, outputs: OutputMap) -> OutputMap:
    """``outputs`` with every sensor that copies a state entry read from the state instead.

    A ``jointpos`` or ``jointvel`` sensor of a hinge or slide joint, without cutoff, delay or interval,
    is ``qpos[adr]`` or ``qvel[adr]`` exactly (MuJoCo copies it), so reading the state gives the same
    bits and spares the plant computing its sensors after every step.
    """
    state_of: dict[int, int] = {}
    simple = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    position, velocity = int(mujoco.mjtSensor.mjSENS_JOINTPOS), int(mujoco.mjtSensor.mjSENS_JOINTVEL)
    for s in range(model.nsensor):
        kind = int(model.sensor_type[s])
        if kind not in (position, velocity):
            continue
        joint = int(model.sensor_objid[s])
        if int(model.jnt_type[joint]) not in simple or model.sensor_cutoff[s] > 0:
            continue
        if model.sensor_delay[s] > 0 or model.sensor_interval[s][0] > 0 or model.sensor_historyadr[s] >= 0:
            continue
        if kind == position:
            state_of[int(model.sensor_adr[s])] = int(model.jnt_qposadr[joint])
        else:
            state_of[int(model.sensor_adr[s])] = model.nq + int(model.jnt_dofadr[joint])
    moved = [k for k, entry in enumerate(outputs.sensor_index.tolist()) if entry in state_of]
    if not moved:
        return outputs
    keep = [k for k in range(outputs.sensor_index.size) if k not in moved]
    rows = np.concatenate([outputs.state_rows, outputs.sensor_rows[moved]])
    index = np.concatenate([outputs.state_index, [state_of[int(outputs.sensor_index[k])] for k in moved]])
    order = np.argsort(rows, kind="stable")
    return replace(
        outputs,
        sensor_index=outputs.sensor_index[keep],
        sensor_rows=outputs.sensor_rows[keep],
        state_index=index[order].astype(int),
        state_rows=rows[order].astype(int),
    )


def output_stage(model: mujoco.MjModel, outputs: OutputMap) -> mujoco.mjtStage:
    """How far a step must compute at the new state for the outputs read there.

    ``mjSTAGE_NONE`` when no output reads a sensor (the state is all there is to read);
    ``mjSTAGE_VEL`` (``mj_step1``: positions, velocities and their sensors) unless a sensor read needs
    accelerations or forces (``mjSTAGE_ACC``: ``mj_forward``).  The step after recomputes everything from
    the state, so the stage changes what the data show between steps, never the trajectory.
    """
    if outputs.sensor_index.size == 0:
        return mujoco.mjtStage.mjSTAGE_NONE
    needs = 0
    for s in range(model.nsensor):
        adr, dim = int(model.sensor_adr[s]), int(model.sensor_dim[s])
        if any(adr <= int(k) < adr + dim for k in outputs.sensor_index):
            needs = max(needs, int(model.sensor_needstage[s]))
    if needs >= int(mujoco.mjtStage.mjSTAGE_ACC):
        return mujoco.mjtStage.mjSTAGE_ACC
    return mujoco.mjtStage.mjSTAGE_VEL


class Plants(Protocol):
    """B simulated plants: what :class:`reglab.simulation.loop.ClosedLoop` reads and steps."""

    size: int
    #: (B, n_sensors): what the outputs read besides the state, current after :meth:`start` and :meth:`step`;
    #: one array for the plants' life, written in place (the loop keeps views of it).
    sensors: np.ndarray

    def reset(self, member: int, state: np.ndarray, control: np.ndarray) -> None:
        """Member ``member`` starts at ``state`` with ``control`` applied before the first sample."""

    def start(self) -> None:
        """After every member's reset: compute what the first sample reads."""

    def bind(self, X: np.ndarray, U: np.ndarray, times: Sequence[float], nstep: int) -> tuple[Reader, Advancer]:
        """The two calls of a run, bound to a loop's trajectory blocks ``X`` (B, samples, states) and ``U``
        (B, samples, inputs, the lab's inputs in its order): ``read(i, rows)`` puts the states of the members
        ``rows`` (a slice of all, or their indices) into ``X[rows, i]`` (the loop reads the first sample so);
        ``advance(i, rows)`` holds ``U[rows, i]`` for ``nstep`` physics steps, to ``times[i + 1]``, puts the
        states it reached into ``X[rows, i + 1]`` and returns the members that failed."""

    def disturbance_channel(self, member: int, name: str) -> int:
        """The channel a disturbance named ``name`` acts on (a joint's dof, or an LTI plant's input)."""

    def set_disturbances(self, rows: np.ndarray, channels: np.ndarray, values: np.ndarray) -> None:
        """Hold ``values[k]`` on channel ``channels[k]`` of member ``rows[k]`` from now on."""


Rows = np.ndarray | slice
Reader = Callable[[int, Rows], None]
Advancer = Callable[[int, Rows], dict[int, PlantError]]


# ------------------------------------------------------------------------------------------------ MuJoCo
class _Warnings:
    """MuJoCo's bad-state warning counters of one member, to say why a step went bad."""

    def __init__(self, counts: tuple[int, ...]):
        self.counts = counts

    def explain(self, counts: tuple[int, ...], info: dict[mujoco.mjtWarning, int]) -> PlantError:
        grown = [w for w, a, b in zip(_BAD_STATE_WARNINGS, self.counts, counts, strict=True) if b > a]
        self.counts = counts
        if grown:
            bad = _BAD_STATE_WARNINGS[grown[0]]
            return PlantError(f"MuJoCo reported a bad {bad} (NaN, Inf or huge) in dof {info[grown[0]]}")
        return PlantError("MuJoCo reset the simulation during the step")


def _start_data(model: mujoco.MjModel, data: mujoco.MjData, state: np.ndarray, control: np.ndarray, ctrl_index) -> None:
    """``data`` reset to ``state = [qpos, qvel, act]`` under ``control``, which also fills the delay buffers.

    Without the fill, a delayed actuator would apply zeros (the empty buffer) until its first delay
    has passed, not the control the plant was resting under.
    """
    mujoco.mj_resetData(model, data)
    nq, nv = model.nq, model.nv
    data.qpos[:], data.qvel[:], data.act[:] = state[:nq], state[nq : nq + nv], state[nq + nv :]
    control = np.asarray(control, dtype=float)
    if ctrl_index is None:
        data.ctrl[:] = control
    else:
        data.ctrl[ctrl_index] = control
    for actuator in range(model.nu):
        if model.actuator_historyadr[actuator] >= 0:
            adr, num = model.actuator_ctrladr[actuator], model.actuator_ctrlnum[actuator]
            samples = model.actuator_history[actuator, 0]
            mujoco.mj_initCtrlHistory(model, data, actuator, None, np.tile(data.ctrl[adr : adr + num], samples))


def disturbance_dof(model: mujoco.MjModel, name: str) -> int:
    """The dof of joint ``name``, which a disturbance pushes; a ReglabError naming the joints otherwise."""
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
        names = [model.joint(i).name for i in range(model.njnt)]
        raise ReglabError(f"unknown joint {name!r} for a disturbance; the model has {', '.join(names)}")
    return int(model.jnt_dofadr[jid])


_NONE: dict[int, PlantError] = {}  # no member failed (never written)


class MujocoSingle:
    """One member on one ``MjData`` (given: a dm_control Physics' own, for the dm_env environment).

    ``current`` computes, after each step, everything the model's sensors need (as ``mj_step`` then
    ``mj_step1`` or ``mj_forward``), not only what the outputs read: for code that reads the data
    between steps (the dm_env environment's ``physics``).
    """

    size = 1

    def __init__(
        self,
        model: mujoco.MjModel,
        outputs: OutputMap,
        *,
        ctrl_index: np.ndarray | None = None,
        data: mujoco.MjData | None = None,
        current: bool = False,
    ):
        if mujoco.mj_stateSize(model, _STATE) != model.nq + model.nv + model.na:
            raise RuntimeError("mjSTATE_QPOS | QVEL | ACT does not have nq + nv + na entries")
        self.model = model
        self.data = mujoco.MjData(model) if data is None else data
        self.ctrl_index = ctrl_index
        self.sensors = self.data.sensordata[None, :]
        self._ctrl = self.data.ctrl
        self._force = self.data.qfrc_applied
        stage = _model_stage(model) if current else output_stage(model, outputs)
        self._stage = int(stage)
        self._half_step = 0.5 * float(model.opt.timestep)
        self._warnings = _Warnings(self._counts())

    def _counts(self) -> tuple[int, ...]:
        return tuple(int(self.data.warning[w].number) for w in _BAD_STATE_WARNINGS)

    def reset(self, member: int, state: np.ndarray, control: np.ndarray) -> None:
        _start_data(self.model, self.data, state, control, self.ctrl_index)
        mujoco.mj_forward(self.model, self.data)
        self._warnings = _Warnings(self._counts())

    def start(self) -> None:
        pass  # reset computed everything

    def disturbance_channel(self, member: int, name: str) -> int:
        return disturbance_dof(self.model, name)

    def set_disturbances(self, rows: np.ndarray, channels: np.ndarray, values: np.ndarray) -> None:
        self._force[channels] = values

    def bind(self, X: np.ndarray, U: np.ndarray, times: Sequence[float], nstep: int) -> tuple[Reader, Advancer]:
        # Everything a sample needs is a local of these two closures, and the few numbers of one member move
        # through flat memoryviews: a numpy call on a row of four costs five times a memoryview's copy.
        m, d, ctrl, index, stage = self.model, self.data, self._ctrl, self.ctrl_index, self._stage
        step = mujoco.mj_step
        inputs, states = U[0], flat_view(X)
        deadlines = [t - self._half_step for t in times]
        later = mujoco.mj_step1 if stage == mujoco.mjtStage.mjSTAGE_VEL else mujoco.mj_forward
        nx, nu = X.shape[2], U.shape[2]
        # [qpos, qvel, act] copied from live views of the data (what mj_getState copies, for less per call).
        arrays = ((0, d.qpos), (m.nq, d.qvel), (m.nq + m.nv, d.act))
        parts = [(a, a + v.size, memoryview(v)) for a, v in arrays if v.size]
        (a0, b0, part0), more = parts[0], parts[1:]
        controls, ctrl_view, one_input = flat_view(U), memoryview(ctrl), index is None and nu == 1

        def read(i: int, rows: Rows) -> None:
            row = i * nx
            states[row + a0 : row + b0] = part0
            for a, b, v in more:
                states[row + a : row + b] = v

        def advance(i: int, rows: Rows) -> dict[int, PlantError]:
            if one_input:
                ctrl_view[0] = controls[i]
            elif index is None:
                ctrl_view[:] = controls[i * nu : i * nu + nu]
            else:
                ctrl[index] = inputs[i]
            step(m, d, nstep)
            if d.time < deadlines[i + 1]:
                # MuJoCo resets the data (time back to 0) when a step goes bad; the counters say why.
                info = {w: int(d.warning[w].lastinfo) for w in _BAD_STATE_WARNINGS}
                return {0: self._warnings.explain(self._counts(), info)}
            if stage:
                later(m, d)
            row = i * nx + nx
            states[row + a0 : row + b0] = part0
            for a, b, v in more:
                states[row + a : row + b] = v
            return _NONE

        return read, advance


def flat_view(block: np.ndarray) -> memoryview:
    """A writable 1-D memoryview of every entry of a C-contiguous float array, in its order."""
    if not block.flags.c_contiguous or block.dtype != np.float64:
        raise RuntimeError("flat_view needs a C-contiguous float64 array")
    return block.reshape(-1).data


def _model_stage(model: mujoco.MjModel) -> mujoco.mjtStage:
    needs = model.sensor_needstage
    if needs.size and int(needs.max()) >= int(mujoco.mjtStage.mjSTAGE_ACC):
        return mujoco.mjtStage.mjSTAGE_ACC
    return mujoco.mjtStage.mjSTAGE_VEL


class MujocoBatch:
    """Members on ``mujoco.batch.Batch``: persistent (an ``MjData`` per member, solver warmstart and plugin
    state kept between calls), each member on its own model (of equal sizes), ``nthread`` threads."""

    def __init__(
        self,
        models: Sequence[mujoco.MjModel],
        outputs: OutputMap,
        *,
        ctrl_index: np.ndarray | None = None,
        nthread: int = 0,
    ):
        self.models = list(models)
        self.size = len(self.models)
        m = self.models[0]
        self._batch = mujoco.batch.Batch(m, self.size, nthread=nthread, persistent=True)
        self._batch.set_models(self.models)
        self.ctrl_index = ctrl_index
        # mjSTATE_INTEGRATION rows begin with time, then qpos, qvel, act: the state is one slice of them.
        self._rows = self._batch.state
        self.states = self._rows[:, 1 : 1 + m.nq + m.nv + m.na]
        self.time = self._batch.bind("time")
        self._ctrl = self._batch.bind("ctrl")
        self._force = self._batch.bind("qfrc_applied")
        self.sensors = self._batch.bind("sensordata")
        self._warning = self._batch.warning  # (members, mjNWARNING, 2): each warning's (lastinfo, number)
        self._stage = int(output_stage(m, outputs))
        self._half_step = 0.5 * float(m.opt.timestep)
        # Each member is reset on an MjData of its own model (members of one model share one).
        self._scratch: list[tuple[mujoco.MjModel, mujoco.MjData]] = []
        self._warnings: list[_Warnings] = [_Warnings(()) for _ in range(self.size)]
        self._ids = np.arange(self.size, dtype=np.int32)

    def _counts(self, member: int) -> tuple[int, ...]:
        return tuple(int(self._warning[member, int(w), 1]) for w in _BAD_STATE_WARNINGS)

    def reset(self, member: int, state: np.ndarray, control: np.ndarray) -> None:
        model = self.models[member]
        data = next((d for m, d in self._scratch if m is model), None)
        if data is None:
            data = mujoco.MjData(model)
            self._scratch.append((model, data))
        _start_data(model, data, state, control, self.ctrl_index)
        mujoco.mj_getState(model, data, self._rows[member], _INTEGRATION)

    def start(self) -> None:
        self._batch.forward(ids=self._ids, stage=mujoco.mjtStage.mjSTAGE_ACC)
        self._warnings = [_Warnings(self._counts(j)) for j in range(self.size)]

    def disturbance_channel(self, member: int, name: str) -> int:
        return disturbance_dof(self.models[member], name)

    def set_disturbances(self, rows: np.ndarray, channels: np.ndarray, values: np.ndarray) -> None:
        self._force[rows, channels] = values

    def bind(self, X: np.ndarray, U: np.ndarray, times: Sequence[float], nstep: int) -> tuple[Reader, Advancer]:
        Xs, Us = X.swapaxes(0, 1), U.swapaxes(0, 1)
        states, ctrl, index = self.states, self._ctrl, self.ctrl_index

        def read(i: int, rows: Rows) -> None:
            Xs[i][rows] = states[rows]

        def advance(i: int, rows: Rows) -> dict[int, PlantError]:
            if index is None:
                ctrl[rows] = Us[i][rows]
            elif isinstance(rows, slice):
                ctrl[rows, index] = Us[i][rows]
            else:
                ctrl[np.ix_(rows, index)] = Us[i][rows]
            failed = self._step(rows, nstep, times[i + 1])
            Xs[i + 1][rows] = states[rows]
            return failed

        return read, advance

    def _step(self, rows: Rows, nstep: int, t_end: float) -> dict[int, PlantError]:
        ids = self._ids[rows]
        failed: dict[int, PlantError] = {}
        try:
            self._batch.step(ids=ids, nstep=nstep, stage=self._stage)
        except mujoco.batch.SimulationError as exc:
            # The members that raised kept their state; the others ran to completion.
            failed = {int(j): PlantError(f"MuJoCo raised: {self._batch.error(int(j))}") for j in exc.ids}
        late = ids[self.time[ids] < t_end - self._half_step]
        for j in late.tolist():
            if j not in failed:
                info = {w: int(self._warning[j, int(w), 0]) for w in _BAD_STATE_WARNINGS}
                failed[j] = self._warnings[j].explain(self._counts(j), info)
        return failed


def mujoco_plants(
    models: Sequence[mujoco.MjModel],
    outputs: OutputMap,
    *,
    ctrl_index: np.ndarray | None = None,
    nthread: int = 0,
) -> MujocoSingle | MujocoBatch:
    """The members' plants: one ``MjData`` for one member, a batch for more (the place to add a GPU batch)."""
    if len(models) == 1:
        return MujocoSingle(models[0], outputs, ctrl_index=ctrl_index)
    return MujocoBatch(models, outputs, ctrl_index=ctrl_index, nthread=nthread)


# ---------------------------------------------------------------------------------------------------- LTI
class LtiPlants:
    """Continuous LTI plants, one per member, stepped exactly: over a hold of ``nstep`` physics steps the
    state moves by ``x <- Phi x + Gamma u`` (``control.c2d``, zero-order hold over ``nstep dt``).

    A :class:`reglab.Disturbance` names an *input* of the plant and adds its value to that input (a load
    disturbance).  The plant applies its input clipped to ``input_limits`` (an actuator's saturation).

    Parameters
    ----------
    systems : sequence of control.StateSpace
        Continuous and strictly proper (``D = 0``): the output is read before the controller picks the
        input of the same sample, so a direct term would make the loop algebraic.
    timestep : float
        The physics step in s; a hold is a whole number of them.
    input_names : sequence of str
        Names a disturbance may use.
    input_limits : (low, high)
        The inputs' range.
    """

    def __init__(
        self,
        systems: Sequence[control.StateSpace],
        timestep: float,
        input_names: Sequence[str],
        input_limits: tuple[np.ndarray, np.ndarray],
    ):
        for system in systems:
            if not isinstance(system, control.StateSpace) or system.isdtime():
                raise ReglabError("an LTI plant must be a continuous control.StateSpace")
            if np.any(np.asarray(system.D) != 0):
                raise ReglabError(
                    "an LTI plant must be strictly proper (D = 0): its output is read before the controller "
                    "chooses the input of the same sample"
                )
        self.systems = list(systems)
        self.size = len(self.systems)
        self.C = [np.asarray(s.C, dtype=float) for s in self.systems]
        n, nu, ny = self.systems[0].nstates, self.systems[0].ninputs, self.systems[0].noutputs
        self.timestep = float(timestep)
        self.input_names = list(input_names)
        self.low, self.high = (np.asarray(v, dtype=float) for v in input_limits)
        self._matrices: list[dict[int, tuple[np.ndarray, np.ndarray]]] = [{} for _ in self.systems]
        self.x = [np.zeros(n) for _ in self.systems]
        self.disturbance = np.zeros((self.size, nu))
        self.sensors = np.zeros((self.size, ny))

    def _step_matrices(self, member: int, nstep: int) -> tuple[np.ndarray, np.ndarray]:
        kept = self._matrices[member]
        if nstep not in kept:
            sampled = control.c2d(self.systems[member], nstep * self.timestep, method="zoh")
            kept[nstep] = np.asarray(sampled.A, dtype=float), np.asarray(sampled.B, dtype=float)
        return kept[nstep]

    def reset(self, member: int, state: np.ndarray, control: np.ndarray) -> None:
        """Start at ``state`` (the input before the first sample does not matter to an LTI plant)."""
        state = np.asarray(state, dtype=float).ravel()
        n = self.systems[member].nstates
        if state.shape != (n,):
            raise ReglabError(f"the LTI plant has {n} states; got an initial state of {state.size}")
        self.x[member] = state.copy()
        self.disturbance[member] = 0.0
        self.sensors[member] = self.C[member] @ self.x[member]

    def start(self) -> None:
        pass

    def disturbance_channel(self, member: int, name: str) -> int:
        if name not in self.input_names:
            raise ReglabError(
                f"unknown input {name!r} for a disturbance; this LTI plant's inputs are {', '.join(self.input_names)}"
            )
        return self.input_names.index(name)

    def set_disturbances(self, rows: np.ndarray, channels: np.ndarray, values: np.ndarray) -> None:
        self.disturbance[rows, channels] = values

    def bind(self, X: np.ndarray, U: np.ndarray, times: Sequence[float], nstep: int) -> tuple[Reader, Advancer]:
        members = list(range(self.size))

        def read(i: int, rows: Rows) -> None:
            for j in members if isinstance(rows, slice) else rows.tolist():
                X[j, i] = self.x[j]

        def advance(i: int, rows: Rows) -> dict[int, PlantError]:
            failed: dict[int, PlantError] = {}
            for j in members if isinstance(rows, slice) else rows.tolist():
                phi, gamma = self._step_matrices(j, nstep)
                applied = np.clip(U[j, i], self.low, self.high)
                x = phi @ self.x[j] + gamma @ (applied + self.disturbance[j])
                self.x[j] = X[j, i + 1] = x
                if not math.isfinite(x @ x):
                    failed[j] = PlantError("the LTI plant's state is no longer finite (NaN or Inf)")
                self.sensors[j] = self.C[j] @ x
            return failed

        return read, advance
