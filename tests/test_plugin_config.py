"""Each simulation of a batch runs on its own model's plugin config (mujoco.batch, mujoco.rollout).

reglab's plugins used to read their config into a block per mjData when the mjData was made, so an mjData
stepped with another model of the same structure (``Batch.set_models``, ``rollout`` with one model per
member, one non-persistent Batch mjData serving many members) ran every member with the first model's
config: with the tanks' gamma1 varied, levels off by 0.078 m.  The reference here is a plain loop: one
mjData per member, made from that member's model, stepped by ``mj_step``.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from mujoco import rollout
from mujoco.batch import Batch
from reglab.labs.dc_motor import DCMotorLab
from reglab.labs.furuta import FurutaLab
from reglab.labs.tanks import TanksLab

NSTEP = 400

# Per lab: the members' models (one plant parameter each that only the plugin's config carries) and a control.
CASES = {
    "tanks gamma1": (lambda g: TanksLab("thesis", {"gamma1": g}).model, (0.3, 0.5, 0.7, 0.9), [1.0, 0.5]),
    "dc_motor R": (lambda r: DCMotorLab(None, {"R": r}).model, (0.5, 1.0, 2.0, 4.0), [6.0]),
    "furuta motor R": (
        lambda r: FurutaLab("qube-servo-2", {"motor_resistance": r}).model,
        (6.0, 8.4, 10.0, 12.0),
        [3.0],
    ),
}


def models_and_control(case: str) -> tuple[list[mujoco.MjModel], np.ndarray]:
    make, values, control = CASES[case]
    models = [make(v) for v in values]
    # The plugin config is all that differs: the same structure, so one Batch can run them all.
    assert len({m.nq + 100 * m.na + 10_000 * m.nu for m in models}) == 1
    return models, np.array(control)


def loop(models: list[mujoco.MjModel], control: np.ndarray, nstep: int) -> np.ndarray:
    """Each member alone: its own mjData from its own model.  Returns the full physics state (B, nstate)."""
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    out = []
    for m in models:
        d = mujoco.MjData(m)
        d.ctrl[:] = control
        for _ in range(nstep):
            mujoco.mj_step(m, d)
        state = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, state, spec)
        out.append(state)
    return np.array(out)


def batch_state(batch: Batch, models: list[mujoco.MjModel]) -> np.ndarray:
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    out = []
    for i, m in enumerate(models):
        d = batch.get_data(i)
        state = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, state, spec)
        out.append(state)
    return np.array(out)


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("persistent", [True, False])
def test_batch_with_set_models_runs_each_member_on_its_own_config(case, persistent):
    models, control = models_and_control(case)
    want = loop(models, control, NSTEP)
    # The members really differ (or the test could not fail): the plugin's parameter moves the state.
    assert np.abs(want[0] - want[-1]).max() > 1e-3
    batch = Batch(models[0], len(models), nthread=2, persistent=persistent)
    batch.set_models(models)
    batch.reset()
    batch.ctrl[:] = control
    batch.step(nstep=NSTEP)
    np.testing.assert_array_equal(batch_state(batch, models), want)


@pytest.mark.parametrize("case", list(CASES))
def test_rollout_with_a_model_per_member_runs_each_member_on_its_own_config(case):
    models, control = models_and_control(case)
    want = loop(models, control, NSTEP)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    initial = []
    for m in models:
        d = mujoco.MjData(m)
        state = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, state, spec)
        initial.append(state)
    # Two mjData for four members: each mjData serves members of different models.
    datas = [mujoco.MjData(models[0]) for _ in range(2)]
    controls = np.broadcast_to(control, (len(models), NSTEP, control.size))
    states, _ = rollout.rollout(models, datas, np.array(initial), controls)
    np.testing.assert_array_equal(states[:, -1, :], want)


def test_one_mjdata_stepped_with_each_model_in_turn_uses_each_ones_config():
    models, control = models_and_control("tanks gamma1")
    d = mujoco.MjData(models[0])
    for m, want in zip(models, loop(models, control, 50), strict=True):
        # One mjData stepped with each model in turn, from the start: as a non-persistent batch does.
        mujoco.mj_resetData(m, d)
        d.ctrl[:] = control
        for _ in range(50):
            mujoco.mj_step(m, d)
        state = np.empty(want.size)
        mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        np.testing.assert_array_equal(state, want)
