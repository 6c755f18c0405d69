"""Lab 1, the DC motor under PID: the plant, the closed loop against an independent model, both actuators."""

from __future__ import annotations

import control
import numpy as np
import pytest
from reglab.controllers import PID
from reglab.labs.dc_motor import DCMotorLab

import reglab


def test_plant_poles_and_gain():
    num, den = DCMotorLab().plant.transfer_function_coefficients()
    assert np.allclose(np.sort(np.roots(den).real), [-10.0, -2.0], atol=0.01)
    assert num[0] / den[-1] == pytest.approx(0.0999, abs=1e-4)


def test_linearization_matches_the_circuit_equations():
    lab = DCMotorLab()
    plant = lab.linearize("rest")
    p = lab.params
    # states [theta, omega, current]: d(omega)/dt = (K i - b w)/J, di/dt = (V - R i - K w)/L
    expected_A = [[0, 1, 0], [0, -p.b / p.J, p.K / p.J], [0, -p.K / p.L, -p.R / p.L]]
    assert np.allclose(plant.A, expected_A, atol=1e-7)
    assert np.allclose(plant.B, [[0], [0], [1 / p.L]], atol=1e-9)
    assert np.allclose(control.dcgain(control.ss(plant.A[1:, 1:], plant.B[1:], [[1, 0]], 0)), 0.0999, atol=1e-4)


@pytest.mark.parametrize("motor", ["plugin", "native"])
def test_default_gains_meet_the_ctms_spec(motor):
    result = reglab.run("dc_motor", overrides={"motor": motor})
    assert result.passed, result.table()
    assert result.metrics["peak_voltage"] <= 24.0


def test_closed_loop_matches_an_independent_sampled_data_model():
    # The same PID on python-control's exact ZOH discretization of the transfer function (no MuJoCo):
    # with no noise, no load and no saturation the speeds agree at the samples to the plugin's RK4 accuracy.
    lab = DCMotorLab(None, {"noise_width": 0.0, "load_torque": 0.0})
    result = reglab.run(lab)
    num, den = lab.plant.transfer_function_coefficients()
    ts = lab.params.control_period
    plant = control.c2d(control.tf2ss(num, den), ts, method="zoh")
    pid = lab.task.default_controller(lab.scenario("step"))
    x = np.zeros(plant.nstates)
    speeds = []
    for t in result.trajectory.time:
        w = float((plant.C @ x)[0])
        speeds.append(w)
        u = pid.update(1.0 if t >= 0.5 - 1e-12 else 0.0, w)
        x = plant.A @ x + plant.B[:, 0] * u
    assert np.abs(np.array(speeds) - result.trajectory["state.omega"]).max() < 1e-8


def test_integral_action_rejects_the_load():
    result = reglab.run("dc_motor")
    w = result.trajectory["state.omega"]
    assert result.metrics["load_dip"] > 0.1  # the load is felt
    assert abs(w[-1] - 1.0) < 0.01  # and rejected

    # A P controller (no integral) cannot: its error stays.
    class Proportional(PID):
        def __init__(self, lab):
            super().__init__(16.0, sample_time=0.01, u_min=-24, u_max=24)

    p_only = reglab.run("dc_motor", controller=Proportional)
    assert p_only.metrics["load_steady_state_error"] > 10


def test_cli_runs_the_native_motor(capsys):
    from reglab.cli.commands import main

    code = main(["run", "dc_motor", "--set", "motor=native", "--json", "--no-record"])
    import json

    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["passed"] and data["params"]["motor"] == "native"
    assert data["design"]["kp"] == 16.0


def test_bad_motor_choice():
    with pytest.raises(
        reglab.ReglabError, match="parameter motor = 'steam' is not accepted; use one of plugin, native"
    ):
        DCMotorLab(None, {"motor": "steam"})
