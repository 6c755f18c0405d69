"""Each MJCF file, compiled on its own, is the model its comments describe and its lab's defaults build.

The lab rewrites its model from the parameters; at the default parameters that must change nothing a
reader of the MJCF would rely on: masses, inertias, gravity, time step, actuators and their ranges,
damping, the operating points (keyframes).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import reglab
from reglab.model.assets import mjcf_path
from reglab.model.plugins import load_plugins

MUJOCO_LABS = [name for name in reglab.lab_names() if hasattr(reglab.lab_class(name).plant_type, "mjcf")]
FIELDS = (
    "body_mass",
    "body_inertia",
    "body_ipos",
    "body_pos",
    "jnt_type",
    "dof_damping",
    "actuator_trntype",
    "actuator_dyntype",
    "actuator_gaintype",
    "actuator_gainprm",
    "actuator_biasprm",
    "actuator_dynprm",
    "actuator_ctrlrange",
    "actuator_ctrllimited",
    "sensor_type",
    "sensor_objid",
    "eq_type",
    "eq_data",
    "key_qpos",
    "key_qvel",
    "key_act",
    "key_ctrl",
)


def alone(name: str) -> mujoco.MjModel:
    load_plugins()  # the four tanks' MJCF names reglab.fourtank
    return mujoco.MjModel.from_xml_path(str(mjcf_path(reglab.lab_class(name).plant_type.mjcf)))


@pytest.mark.parametrize("name", MUJOCO_LABS)
def test_the_mjcf_alone_is_the_labs_default_model(name):
    # The DC motor's MJCF declares MuJoCo's native DC motor; the lab's default swaps in the C plugin.
    lab = reglab.load_lab(name, overrides={"motor": "native"} if name == "dc_motor" else None)
    model, own = alone(name), lab.model
    assert np.array_equal(own.opt.gravity, model.opt.gravity) and own.opt.timestep == model.opt.timestep
    assert own.opt.integrator == model.opt.integrator
    for field in FIELDS:
        a, b = getattr(model, field), getattr(own, field)
        assert a.shape == b.shape and np.allclose(a, b, rtol=1e-9, atol=1e-12), field
    assert [model.key(k).name for k in range(model.nkey)] == list(lab.operating_points)


def test_a_checkout_reads_its_own_mjcf_files_so_an_edit_takes_effect_at_once():
    from pathlib import Path

    from reglab.model.assets import mjcf_dir

    checkout = Path(__file__).resolve().parents[1] / "assets" / "mjcf"
    assert mjcf_dir() == checkout
    assert reglab.load_lab("tanks").plant.mjcf_path() == checkout / "tanks.xml"


def test_the_operating_points_are_the_keyframes():
    pendulum = reglab.load_lab("pendulum")
    assert pendulum.operating_point("hanging").qpos.tolist() == [math.pi]
    tanks = reglab.load_lab("tanks", "johansson-minimum-phase")  # recomputed from the set's pump voltages
    point = tanks.operating_point("x0")
    assert np.array_equal(point.act, tanks.plant.x0) and np.array_equal(point.ctrl, [3.0, 3.0])
    arm = reglab.load_lab("fivebar", "desk")
    assert np.array_equal(arm.operating_point("target").qpos, arm.plant.qpos_at_tip(0.08, 0.20))
    # A target outside the workspace has no operating point (its scenario refuses it with the reason).
    with pytest.raises(reglab.ReglabError, match="outside the arm's workspace"):
        reglab.load_lab("fivebar", overrides={"target_x": 5.0})


def test_the_dc_motor_mjcf_alone_is_a_voltage_driven_motor_with_the_ctms_values():
    model = alone("dc_motor")
    # A native <dcmotor>: the current is an act state, the gain is K / R, the control a voltage in +-24 V.
    assert model.na == 1 and model.actuator_ctrlrange[0].tolist() == [-24.0, 24.0]
    data = mujoco.MjData(model)
    data.ctrl[0] = 10.0
    mujoco.mj_step(model, data, 5000)  # 5 s at 1 ms: settled (poles at -2 and -10 rad/s)
    # Steady speed K V / (b R + K^2) = 0.01 * 10 / (0.1 + 1e-4).
    assert data.qvel[0] == pytest.approx(0.01 * 10 / (0.1 * 1 + 0.01**2), rel=2e-3)
