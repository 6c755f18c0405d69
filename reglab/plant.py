"""The simulated plant under the runner: one protocol, and the MuJoCo plant stepped with raw ``mujoco`` calls.

The runner and the dm_env environments talk to a plant only through :class:`Plant`, so a lab without
a MuJoCo model brings its own (:class:`reglab.lti.LtiPlant`, a python-control model stepped exactly).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from reglab.errors import ReglabError

__all__ = ["MujocoPlant", "OutputMap", "Plant", "PlantError", "after_step_stage"]


class PlantError(Exception):
    """The physics gave up during a step (MuJoCo's bad qpos/qvel/qacc warnings); the message says which."""


class Plant(Protocol):
    """What the runner steps: a state, measured outputs, disturbance channels, and a held input."""

    state_size: int

    def reset(self, state: np.ndarray, control: np.ndarray) -> None:
        """Start at ``state`` with ``control`` applied before the first sample."""
        ...

    def read_state(self, out: np.ndarray) -> None:
        """The state into ``out``."""
        ...

    def read_outputs(self, out: np.ndarray, noise: np.ndarray, state: np.ndarray) -> None:
        """The measured outputs plus ``noise`` into ``out``; ``state`` is the row just read by ``read_state``."""
        ...

    def disturbance_channel(self, name: str) -> int:
        """The channel a disturbance named ``name`` (a joint, or an LTI plant's input) acts on."""
        ...

    def set_disturbance(self, channel: int, value: float) -> None:
        """Hold ``value`` on ``channel`` from now on."""
        ...

    def advance(self, u: np.ndarray, nstep: int, t_end: float) -> None:
        """Hold ``u`` for ``nstep`` physics steps, ending at ``t_end`` s; PlantError if the physics gives up."""
        ...


_STATE = mujoco.mjtState.mjSTATE_QPOS | mujoco.mjtState.mjSTATE_QVEL | mujoco.mjtState.mjSTATE_ACT


@dataclass(frozen=True)
class OutputMap:
    """Where each measured output comes from: entries of ``sensordata`` or of the state ``[qpos, qvel, act]``.

    ``wrap_rows`` are outputs folded into ``[-pi, pi)`` after the noise is added.
    """

    size: int
    sensor_index: np.ndarray
    sensor_rows: np.ndarray
    state_index: np.ndarray
    state_rows: np.ndarray
    wrap_rows: np.ndarray

    def read(self, sensordata: np.ndarray, state: np.ndarray, out: np.ndarray) -> None:
        out[self.sensor_rows] = sensordata[self.sensor_index]
        out[self.state_rows] = state[self.state_index]

    def wrap(self, out: np.ndarray) -> None:
        if self.wrap_rows.size:
            out[self.wrap_rows] = (out[self.wrap_rows] + math.pi) % (2.0 * math.pi) - math.pi


_BAD_STATE_WARNINGS = {
    mujoco.mjtWarning.mjWARN_BADQPOS: "qpos",
    mujoco.mjtWarning.mjWARN_BADQVEL: "qvel",
    mujoco.mjtWarning.mjWARN_BADQACC: "qacc",
}


def after_step_stage(model: mujoco.MjModel) -> mujoco.mjtStage:
    """How far a plant computes its data after a step: as far as its sensors need, at least velocities.

    ``mjSTAGE_VEL`` (``mj_step1``: positions, velocities, their sensors) unless a sensor needs
    accelerations or forces (``mjSTAGE_ACC``: ``mj_forward``).  The step after recomputes everything
    from the state, so the stage changes what the data show between steps, never the trajectory; at
    ``mjSTAGE_VEL`` the forces in the data (``actuator_force``, say) are the last substep's, those
    that acted, rather than the new state's under a control not yet applied.  In a sweep's batch a
    four-tank step took 8.2 us with ``mjSTAGE_VEL`` after it and 9.9 us with ``mj_forward``.
    """
    needs = model.sensor_needstage
    if needs.size and int(needs.max()) >= int(mujoco.mjtStage.mjSTAGE_ACC):
        return mujoco.mjtStage.mjSTAGE_ACC
    return mujoco.mjtStage.mjSTAGE_VEL


class MujocoPlant:
    """A lab's MuJoCo model and one ``MjData``, stepped ``nstep`` physics steps per control sample.

    After every ``advance`` the data are brought to the new state (:func:`after_step_stage`), so
    sensors, body poses and the state all refer to the same instant (after ``mj_step`` alone,
    ``sensordata`` lags one physics step).  ``ctrl_index`` puts the lab's inputs into ``ctrl`` by actuator name
    (None: in order).  ``data`` may be given (a dm_control Physics' own, for the dm_env environment).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        outputs: OutputMap,
        *,
        ctrl_index: np.ndarray | None = None,
        data: mujoco.MjData | None = None,
    ):
        self.model = model
        self.data = mujoco.MjData(model) if data is None else data
        #: Where the sensors are read (a live view; a member of a batch reads the batch's row).
        self.sensordata = self.data.sensordata
        self.nq, self.nv, self.na, self.nu = model.nq, model.nv, model.na, model.nu
        self.state_size = self.nq + self.nv + self.na
        self.outputs = outputs
        self.ctrl_index = ctrl_index
        index = outputs.sensor_index
        # Most labs' outputs are consecutive sensors, in order: one slice, no gather.
        plain = (
            index.size
            and outputs.state_rows.size == 0
            and np.array_equal(outputs.sensor_rows, np.arange(index.size))
            and np.array_equal(index, np.arange(index[0], index[0] + index.size))
        )
        self._sensor_slice = slice(int(index[0]), int(index[-1]) + 1) if plain else None
        self._wrap = outputs.wrap_rows.size > 0
        if mujoco.mj_stateSize(model, _STATE) != self.state_size:
            raise RuntimeError("mjSTATE_QPOS | QVEL | ACT does not have nq + nv + na entries")
        self.timestep = float(model.opt.timestep)
        self._full_forward = after_step_stage(model) == mujoco.mjtStage.mjSTAGE_ACC
        self._warnings = self._warning_counts()

    def reset(self, state: np.ndarray, control: np.ndarray) -> None:
        """Start at ``state = [qpos, qvel, act]``; ``control`` also fills the delay buffers of delayed actuators.

        Without the fill, a delayed actuator would apply zeros (the empty buffer) until its first
        delay has passed, not the control the plant was resting under.
        """
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        nq, nv = self.nq, self.nv
        d.qpos[:], d.qvel[:], d.act[:] = state[:nq], state[nq : nq + nv], state[nq + nv :]
        self._write_ctrl(np.asarray(control, dtype=float))
        for actuator in range(m.nu):
            if m.actuator_historyadr[actuator] >= 0:
                adr, num = m.actuator_ctrladr[actuator], m.actuator_ctrlnum[actuator]
                samples = m.actuator_history[actuator, 0]
                mujoco.mj_initCtrlHistory(m, d, actuator, None, np.tile(d.ctrl[adr : adr + num], samples))
        mujoco.mj_forward(m, d)
        self._warnings = self._warning_counts()

    def _write_ctrl(self, u: np.ndarray) -> None:
        if self.ctrl_index is None:
            self.data.ctrl[:] = u
        else:
            self.data.ctrl[self.ctrl_index] = u

    def _warning_counts(self) -> tuple[int, ...]:
        return tuple(int(self.data.warning[w].number) for w in _BAD_STATE_WARNINGS)

    def read_state(self, out: np.ndarray) -> None:
        mujoco.mj_getState(self.model, self.data, out, _STATE)

    def read_outputs(self, out: np.ndarray, noise: np.ndarray, state: np.ndarray) -> None:
        sensordata = self.sensordata
        if self._sensor_slice is not None:
            np.add(sensordata[self._sensor_slice], noise, out=out)
        else:
            self.outputs.read(sensordata, state, out)
            out += noise
        if self._wrap:
            self.outputs.wrap(out)

    def disturbance_channel(self, name: str) -> int:
        jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            names = [self.model.joint(i).name for i in range(self.model.njnt)]
            raise ReglabError(f"unknown joint {name!r} for a disturbance; the model has {', '.join(names)}")
        return int(self.model.jnt_dofadr[jid])

    def set_disturbance(self, channel: int, value: float) -> None:
        self.data.qfrc_applied[channel] = value

    def advance(self, u: np.ndarray, nstep: int, t_end: float) -> None:
        m, d = self.model, self.data
        self._write_ctrl(u)
        mujoco.mj_step(m, d, nstep)
        self.check_clock(float(d.time), t_end)
        if self._full_forward:
            mujoco.mj_forward(m, d)
        else:
            mujoco.mj_step1(m, d)  # positions, velocities and their sensors: what a batch's mjSTAGE_VEL computes

    def check_clock(self, time: float, t_end: float) -> None:
        """A PlantError when a step that should have ended at ``t_end`` ended at ``time`` much earlier.

        MuJoCo resets the data (time back to 0) when a step goes bad; the clock is the cheap way
        to notice, the warning counters say why.
        """
        if time < t_end - 0.5 * self.timestep:
            counts = self._warning_counts()
            grown = [w for w, a, b in zip(_BAD_STATE_WARNINGS, self._warnings, counts, strict=True) if b > a]
            self._warnings = counts
            if grown:
                dof = self._warning_info(grown[0])
                raise PlantError(
                    f"MuJoCo reported a bad {_BAD_STATE_WARNINGS[grown[0]]} (NaN, Inf or huge) in dof {dof}"
                )
            raise PlantError("MuJoCo reset the simulation during the step")

    def _warning_info(self, warning: mujoco.mjtWarning) -> int:
        """The last warning of this kind's info (for the bad-state warnings: the dof)."""
        return int(self.data.warning[warning].lastinfo)
