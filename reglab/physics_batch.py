"""The physics of many members, stepped together: the one seam between the engine and a simulator.

:mod:`reglab.engine` reads and writes members only through :class:`PhysicsBatch`: live (members, ...)
arrays of the state ``[qpos, qvel, act]``, the clock, the controls, the applied joint forces, the
sensors and MuJoCo's warning counters, and three calls (load a member's start, compute the sensors,
step).  :class:`MujocoBatch` implements it on ``mujoco.batch.Batch`` (CPU threads).  Another backend (a
GPU batch such as MuJoCo Warp) implements the same class and is chosen in :func:`make_physics_batch`;
the engine's callers (``reglab sweep``, ``reglab check``) do not change.  A backend must make a step
what a single run's plant does (``mj_step`` ``nstep`` times, then the stages the sensors need:
``mj_step1`` or ``mj_forward``), or its members will no longer be their single runs, which
``tests/test_engine.py`` checks.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import mujoco
import mujoco.batch
import numpy as np

from reglab.plant import after_step_stage

_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION
_ACC = mujoco.mjtStage.mjSTAGE_ACC


class PhysicsBatch(Protocol):
    """What the engine needs of a batch of simulations, one per member (see the module docstring)."""

    size: int
    states: np.ndarray  #: (members, nq + nv + na), live: ``[qpos, qvel, act]``
    time: np.ndarray  #: (members,), s
    ctrl: np.ndarray  #: (members, nu), written by the engine, applied at the next step
    applied_forces: np.ndarray  #: (members, nv), ``qfrc_applied``
    sensordata: np.ndarray  #: (members, nsensordata), current after :meth:`forward` and :meth:`step`
    warnings: np.ndarray  #: (members, mjNWARNING, 2): each warning's ``(lastinfo, number)``

    def load(self, member: int, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Member ``member`` starts from ``data`` (a reset ``MjData`` of its own ``model``)."""

    def forward(self, members: np.ndarray) -> None:
        """Compute everything (``mj_forward``) at the current state of ``members``."""

    def step(self, members: np.ndarray, nstep: int) -> dict[int, str]:
        """Advance ``members`` by ``nstep`` physics steps, then compute their data as a single run's plant
        does (:func:`reglab.plant.after_step_stage`).

        Returns ``{member: message}`` for members the simulator raised in (they keep their state).
        """


class MujocoBatch:
    """:class:`PhysicsBatch` on ``mujoco.batch.Batch``: persistent (an ``MjData`` per member, solver
    warmstart and plugin state kept between calls), each member on its own model, ``nthread`` threads."""

    def __init__(self, models: Sequence[mujoco.MjModel], nthread: int = 0):
        self._batch = mujoco.batch.Batch(models[0], len(models), nthread=nthread, persistent=True)
        self._batch.set_models(list(models))
        self.size = len(models)
        m = models[0]
        # mjSTATE_INTEGRATION rows begin with time, then qpos, qvel, act: the state is one slice of them.
        self._rows = self._batch.state
        self.states = self._rows[:, 1 : 1 + m.nq + m.nv + m.na]
        self.time = self._batch.bind("time")
        self.ctrl = self._batch.bind("ctrl")
        self.applied_forces = self._batch.bind("qfrc_applied")
        self.sensordata = self._batch.bind("sensordata")
        self.warnings = self._batch.warning
        self._stage = after_step_stage(m)

    def load(self, member: int, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        mujoco.mj_getState(model, data, self._rows[member], _INTEGRATION)

    def forward(self, members: np.ndarray) -> None:
        self._batch.forward(ids=np.asarray(members, dtype=np.int32), stage=_ACC)

    def step(self, members: np.ndarray, nstep: int) -> dict[int, str]:
        try:
            self._batch.step(ids=np.asarray(members, dtype=np.int32), nstep=nstep, stage=self._stage)
        except mujoco.batch.SimulationError as exc:
            return {int(j): self._batch.error(int(j)) for j in exc.ids}
        return {}


def make_physics_batch(models: Sequence[mujoco.MjModel], nthread: int = 0) -> PhysicsBatch:
    """The batch the engine steps its members on (today :class:`MujocoBatch`; the place to add others)."""
    return MujocoBatch(models, nthread)
