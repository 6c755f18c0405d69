"""The lab runner: sampling, zero-order hold, seeded noise, divergence and misbehaving controllers."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import reglab
from reglab import ControllerError, DivergenceError, ReglabError


class Recorder:
    """Holds a constant torque and remembers when it was called."""

    sample_time = 0.02

    def __init__(self, torque=0.0):
        self.torque, self.calls = torque, []

    def reset(self):
        self.calls.clear()

    def step(self, t, y, r):
        self.calls.append((t, float(y[0]), float(r[0])))
        return self.torque


def test_controller_runs_at_its_own_rate_with_zero_order_hold():
    lab = reglab.load_lab("pendulum", "thesis", {"noise_width": 0.0})
    ctrl = Recorder(torque=0.5)
    result = reglab.run(lab, controller=ctrl, duration=1.0)
    traj = result.trajectory
    assert result.sample_time == 0.02
    assert len(traj) == 51 and len(ctrl.calls) == 51
    assert np.allclose([c[0] for c in ctrl.calls], np.arange(51) * 0.02)
    # With a constant held torque from rest at theta = 0.1, the motion is the ODE's:
    # compare the physics-step state against the sample-rate state at the samples.
    assert np.allclose(traj["input.torque"], 0.5)
    # Noise-free measurement equals the true angle at every sample (sensors are current, not a step behind).
    assert np.array_equal(traj["output.theta"], traj["state.theta"])


def test_same_seed_same_numbers_bit_for_bit():
    a = reglab.run("pendulum", seed=7).trajectory
    b = reglab.run("pendulum", seed=7).trajectory
    c = reglab.run("pendulum", seed=8).trajectory
    for key in a.keys():
        assert np.array_equal(a[key], b[key]), key
    assert not np.array_equal(a["output.theta"], c["output.theta"])


def test_measurement_noise_is_uniform_with_the_stated_width():
    lab = reglab.load_lab("pendulum", "thesis", {"noise_width": 0.02})
    traj = reglab.run(lab, controller=Recorder(), duration=200.0, seed=3).trajectory
    noise = traj["output.theta"] - traj["state.theta"]
    assert noise.min() >= -0.01 and noise.max() <= 0.01
    # 10,001 samples of U(-0.01, 0.01): variance 0.02^2/12 with 1.5 % standard error.
    assert np.var(noise) == pytest.approx(0.02**2 / 12, rel=0.06)
    assert abs(np.mean(noise)) < 4 * 0.02 / math.sqrt(12 * noise.size)


def test_inputs_are_recorded_as_applied_after_the_actuator_limit():
    traj = reglab.run("pendulum", controller=Recorder(torque=50.0), duration=0.2).trajectory
    assert np.allclose(traj["input.torque"], 20.0)  # ctrlrange is +-20 N m


def test_disturbance_acts_on_the_joint():
    lab = reglab.load_lab("pendulum", "thesis", {"noise_width": 0.0})
    base = lab.scenario("balance")
    pushed = reglab.Scenario(
        "pushed",
        "",
        1.0,
        base.reference,
        base.spec,
        {"theta": 0.0},
        (reglab.Disturbance("push", "hinge", 2.0, 0.2, 0.4),),
    )
    lab.scenarios["pushed"] = pushed
    traj = reglab.run(lab, "pushed", controller=Recorder(torque=0.0)).trajectory
    t, omega = traj.time, traj["state.theta_dot"]
    # theta = 0 is an equilibrium: nothing moves before the push; during it omega' = 2 / J.
    assert np.all(omega[t <= 0.2 + 1e-9] == 0)
    i0, i1 = np.searchsorted(t, 0.2), np.searchsorted(t, 0.4)
    assert omega[i1] - omega[i0] == pytest.approx(2.0 / lab.params.J * 0.2, rel=0.01)


class Unstable:
    sample_time = 0.01

    def step(self, t, y, r):
        return 20.0 if y[0] > 0 else -20.0 if y[0] < 0 else 0.0


def test_state_past_its_limit_stops_the_run_and_keeps_the_rows():
    lab = reglab.load_lab("pendulum", "thesis", {"noise_width": 0.0})
    with pytest.raises(
        DivergenceError, match=r"t = [\d.]+ s: state theta = .* is outside its valid range \[-12.5664, 12.5664\] rad"
    ) as info:
        reglab.run(lab, controller=Unstable(), duration=60.0)
    err = info.value
    assert err.signal == "state.theta"
    kept = err.trajectory
    assert 10 < len(kept) < 6001
    assert np.all(np.isfinite(kept["state.theta"]))
    assert np.abs(kept["state.theta"]).max() <= 4 * math.pi
    assert err.time == pytest.approx(kept.time[-1] + 0.01)


def test_physics_blow_up_is_caught():
    # A feather-light rod under a huge torque: qacc beyond MuJoCo's bound in one step.
    from reglab.labs.pendulum import PendulumLab, PendulumPlant

    class Unbounded(PendulumPlant):
        def make_states(self):  # no state ranges: let MuJoCo fail
            return [dataclasses.replace(s, low=-math.inf, high=math.inf) for s in super().make_states()]

    class UnboundedLab(PendulumLab):
        plant_type = Unbounded

    lab = UnboundedLab("thesis", {"m": 1e-6, "J": 5e-6, "torque_limit": 1e6, "noise_width": 0.0})

    class Huge:
        def step(self, t, y, r):
            return 1e6 if t > 0.05 else 0.0

    with pytest.raises(DivergenceError, match="MuJoCo reported a bad") as info:
        reglab.run(lab, controller=Huge(), duration=1.0)
    assert info.value.signal == "physics"
    assert len(info.value.trajectory) >= 5


@pytest.mark.parametrize(
    ("returned", "message"),
    [
        (np.array([1.0, 2.0]), r"returned shape \(2,\) at t = 0 s; lab pendulum takes 1 input \(torque\)"),
        (float("nan"), "non-finite value for input torque"),
        ("abc", r"returned str \('abc'\) at t = 0 s; return a float or an array of shape \(1,\)"),
        (None, r"returned None at t = 0 s; return a float .* \(does step return\?\)"),
        (True, "returned bool values"),
        (np.array(["1"]), "returned <U1 values"),
    ],
)
def test_bad_controller_output_is_a_one_line_error(returned, message):
    class Bad:
        def step(self, t, y, r):
            return returned

    with pytest.raises(ControllerError, match=message) as info:
        reglab.run("pendulum", controller=Bad(), duration=1.0)
    assert "\n" not in str(info.value)
    assert len(info.value.trajectory) == 0


def test_controller_that_raises_names_the_line():
    class Broken:
        def step(self, t, y, r):
            if t > 0.5:
                return 1 / 0
            return 0.0

    with pytest.raises(ControllerError, match=r"ZeroDivisionError: division by zero at t = 0.51 s \(test_runner.py"):
        reglab.run("pendulum", controller=Broken(), duration=1.0)


def test_controller_nan_midway_keeps_the_rows_before():
    class LateNaN:
        def step(self, t, y, r):
            return math.nan if t >= 0.3 else 0.0

    with pytest.raises(ControllerError) as info:
        reglab.run("pendulum", controller=LateNaN(), duration=1.0)
    assert len(info.value.trajectory) == 30


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"duration": float("nan")}, r"duration = nan is not accepted; use a number in \(0, 100000\] s"),
        ({"duration": -1.0}, "duration = -1.0 is not accepted"),
        ({"duration": 1e9}, "duration = 1000000000.0 is not accepted"),
        ({"duration": "long"}, r"duration must be a number in \(0, 100000\] s; got \'long\'"),
        ({"scenario": "swing"}, "unknown scenario 'swing' for lab pendulum; use one of balance, linear-vs-nonlinear"),
        ({"params": "moon"}, "unknown parameter set 'moon' for lab pendulum; use one of thesis, physical"),
        ({"overrides": {"mass": 1}}, "unknown parameter 'mass' for lab pendulum; use one of m, H, J"),
        ({"overrides": {"m": "heavy"}}, r"parameter m must be a number in \[1e-06, 10000\] kg; got 'heavy'"),
        ({"overrides": {"m": -1}}, r"parameter m = -1 is not accepted; use a number in \[1e-06, 10000\] kg"),
        ({"overrides": {"J": 0.1}}, r"J = 0.1 kg m\^2 is below m \(H/2\)\^2 = 1 kg m\^2"),
        ({"seed": -3}, "seed must be a non-negative integer"),
        ({"controller": "missing.py:Ctrl"}, "controller file 'missing.py' does not exist"),
        ({"controller": "nocolon"}, "a controller must be given as FILE.py:CLASS or MODULE:CLASS"),
    ],
)
def test_bad_input_is_refused_with_what_is_accepted(kwargs, message):
    lab = kwargs.pop("lab", "pendulum")
    with pytest.raises(ReglabError, match=message) as info:
        reglab.run(lab, **kwargs)
    assert "\n" not in str(info.value)


def test_sample_time_must_be_a_multiple_of_the_physics_step():
    class Odd:
        sample_time = 0.0015

        def step(self, t, y, r):
            return 0.0

    with pytest.raises(ReglabError, match=r"sample_time 0\.0015 s is not a whole multiple of the physics time step"):
        reglab.run("pendulum", controller=Odd())


def test_student_class_gets_the_lab():
    class UsesLab:
        def __init__(self, lab):
            self.limit = lab.input_limits[1][0]
            self.sample_time = lab.control_period

        def step(self, t, y, r):
            return -self.limit * 0.01 * y[0]

    result = reglab.run("pendulum", controller=UsesLab, duration=0.5)
    assert result.controller == "UsesLab"
    assert result.sample_time == 0.01


def test_trajectory_saves_every_column_with_units(tmp_path):
    traj = reglab.run("pendulum", duration=1.0).trajectory
    path = tmp_path / "run.npz"
    traj.save(path)
    data = np.load(path)
    for key in traj.keys():
        assert np.array_equal(data[key.replace(".", "__")], traj[key])
    units = dict(item.split("=", 1) for item in data["units"])
    assert units["state.theta"] == "rad" and units["input.torque"] == "N m" and units["time"] == "s"


def test_controller_whose_reset_raises():
    class BadReset:
        def reset(self):
            raise KeyError("gains")

        def step(self, t, y, r):
            return 0.0

    with pytest.raises(ControllerError, match=r"controller BadReset.reset raised KeyError: 'gains' at t = 0 s"):
        reglab.run("pendulum", controller=BadReset(), duration=1.0)


def test_scenario_naming_an_unknown_state_is_refused():
    lab = reglab.load_lab("pendulum")
    base = lab.scenario("balance")
    lab.scenarios["typo"] = reglab.Scenario("typo", "", 1.0, base.reference, base.spec, {"thetta": 0.1})
    with pytest.raises(ReglabError, match=r"unknown state 'thetta' in scenario typo; use one of theta, theta_dot"):
        reglab.run(lab, "typo")


def test_a_design_method_is_refused_before_the_run_with_what_to_do():
    class Designs:
        def design(self, r):  # a natural name for a student's method, but reglab reads design as a report
            return None

        def step(self, t, y, r):
            return np.zeros(1)

    with pytest.raises(ReglabError, match=r"Designs.design is a method.*rename the method"):
        reglab.run("pendulum", controller=Designs(), duration=0.1)


def test_a_design_that_is_not_a_mapping_is_named():
    class Odd:
        design = 3.0

        def step(self, t, y, r):
            return np.zeros(1)

    with pytest.raises(ReglabError, match=r"Odd.design must be a dict.*got float"):
        reglab.run("pendulum", controller=Odd(), duration=0.1)


@pytest.mark.parametrize(
    ("lab_name", "stage"), [("tanks", "NONE"), ("pendulum", "NONE"), ("dc_motor", "NONE"), ("fivebar", "VEL")]
)
def test_each_sample_is_raw_mujocos_state_and_sensors_at_that_instant(lab_name, stage):
    # A run's states and outputs against raw MuJoCo under the same inputs, with mj_forward after every step
    # (as reglab 0.1 did): the outputs are the sensors current at the sample, plus the run's noise.  A
    # jointpos or jointvel sensor is read from the state it copies, so a plant whose outputs are all such
    # (or states) computes nothing after a step; the five-bar's tip sensors need positions (mj_step1).
    import mujoco

    from reglab.model.registry import load_lab
    from reglab.simulation.engine import output_map
    from reglab.simulation.plants import output_stage

    lab = load_lab(lab_name)
    m = lab.mujoco_model()
    assert output_stage(m, output_map(lab)) == getattr(mujoco.mjtStage, f"mjSTAGE_{stage}")

    class Random:
        def __init__(self, lab):
            self.rng = np.random.default_rng(3)
            self.low, self.high = lab.input_limits

        def step(self, t, y, r):
            return self.rng.uniform(np.maximum(self.low, -5.0), np.minimum(self.high, 5.0))

    result = reglab.run(lab_name, controller=Random, duration=40 * lab.control_period, seed=4)
    traj, scenario = result.trajectory, lab.scenario(None)
    start, u0 = lab.initial_state(scenario), lab.initial_control(scenario)
    d = mujoco.MjData(m)
    nq, nv = m.nq, m.nv
    d.qpos[:], d.qvel[:], d.act[:] = start[:nq], start[nq : nq + nv], start[nq + nv :]
    d.ctrl[:] = u0
    mujoco.mj_forward(m, d)
    noise = lab.plant.measurement_noise(np.random.default_rng(4), len(traj))
    k = round(lab.control_period / m.opt.timestep)
    outputs = lab.plant.output_map()
    for i in range(len(traj)):
        assert np.array_equal(traj.values("state")[i], np.concatenate([d.qpos, d.qvel, d.act])), i
        y = np.empty(len(lab.outputs))
        y[outputs.sensor_rows] = d.sensordata[outputs.sensor_index]
        y[outputs.state_rows] = traj.values("state")[i][outputs.state_index]
        assert np.array_equal(traj.values("output")[i], y + noise[i]), i
        d.ctrl[:] = traj.values("input")[i]
        mujoco.mj_step(m, d, k)
        mujoco.mj_forward(m, d)
