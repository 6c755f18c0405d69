"""Named ports: the lab's contract with a controller, checked once when the controller connects."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from reglab.labs.fivebar import FiveBarLab
from reglab.labs.furuta import FurutaLab
from reglab.labs.pendulum import PendulumLab, PendulumPlant

import reglab
from reglab.cli.commands import main
from reglab.model.assets import mjcf_dir
from reglab.model.ports import InputPort

MJCF = Path(mjcf_dir())


class Recorder:
    """Records the y and r it is given; returns a fixed input (or what ``policy`` says)."""

    def __init__(self, u, policy=None):
        self.u, self.policy, self.seen = np.asarray(u, dtype=float), policy, []

    def step(self, t, y, r):
        self.seen.append((np.array(y), np.array(r)))
        return self.u if self.policy is None else self.policy(t, y, r)


def test_ports_are_found_by_name_and_a_wrong_name_lists_the_real_ones():
    lab = reglab.load_lab("fivebar")
    assert lab.outputs.names == ["x1", "y1", "x2", "y2", "x3", "y3"]
    assert lab.outputs.index("y3") == 5 and lab.outputs["x3"].unit == "m"
    assert lab.inputs["M1"].low == -4000 and lab.inputs["M1"].high == 4000  # the actuator's ctrlrange
    with pytest.raises(reglab.ReglabError, match=r"no output named 'z3'; the outputs are x1, y1, x2, y2, x3, y3"):
        lab.outputs.index("z3")


def test_a_controller_that_names_its_outputs_gets_exactly_those_in_its_order():
    class Tip(Recorder):
        outputs = ("y3", "x3")
        references = ("y_ref",)

    ctrl = Tip([0.0, 0.0])
    result = reglab.run("fivebar", controller=ctrl, duration=0.05)
    traj = result.trajectory
    for i, (y, r) in enumerate(ctrl.seen):
        assert y.tolist() == [traj["output.y3"][i], traj["output.x3"][i]]
        assert r.tolist() == [traj["reference.y_ref"][i]]


def test_a_controller_naming_a_port_the_lab_lacks_is_refused_once_in_one_line(capsys, tmp_path):
    class Wrong(Recorder):
        outputs = ("theta", "omega")

    with pytest.raises(reglab.ReglabError) as info:
        reglab.run("pendulum", controller=Wrong([0.0]))
    assert str(info.value) == (
        "controller Wrong reads output 'omega', which lab pendulum does not have; its outputs are theta"
    )
    path = tmp_path / "wrong.py"
    path.write_text("class C:\n    inputs = ['torq']\n    def step(self, t, y, r):\n        return 0.0\n")
    code = main(["run", "pendulum", "--controller", f"{path}:C", "--no-record"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "writes input 'torq'" in err and "its inputs are torque" in err


def test_inputs_may_be_named_in_any_order_or_in_part():
    # The same torques written as (M2, M1) by one controller and as (M1, M2) by another: the same run.
    def policy(t, y, r):
        return np.array([300.0 * math.sin(3 * t), -200.0 * math.cos(2 * t)])

    class Swapped(Recorder):
        inputs = ("M2", "M1")

    plain = reglab.run("fivebar", controller=Recorder(None, policy), duration=0.5).trajectory
    swapped = reglab.run(
        "fivebar", controller=Swapped(None, lambda t, y, r: policy(t, y, r)[::-1].copy()), duration=0.5
    ).trajectory
    assert np.array_equal(plain.values("state"), swapped.values("state"))

    class OnlyM2(Recorder):
        inputs = ("M2",)

    traj = reglab.run("fivebar", controller=OnlyM2([100.0]), duration=0.2).trajectory
    assert np.all(traj["input.M2"] == 100.0) and np.all(traj["input.M1"] == 0.0)  # M1 holds the start's input


def _lab_on(cls, xml: str, tmp_path: Path, name: str):
    """An instance of ``cls`` whose MJCF is ``xml`` (written to ``tmp_path``)."""
    path = tmp_path / f"{name}.xml"
    path.write_text(xml)
    plant = type(f"Reordered{cls.plant_type.__name__}", (cls.plant_type,), {"mjcf": str(path)})
    return type(f"Reordered{cls.__name__}", (cls,), {"plant_type": plant})()


def test_reordering_the_sensors_or_actuators_in_the_mjcf_changes_nothing_a_controller_reads(tmp_path):
    text = (MJCF / "fivebar.xml").read_text()
    sensors = (
        '    <framepos name="elbow1" objtype="site" objname="elbow1"/>\n'
        '    <framepos name="elbow2" objtype="site" objname="elbow2"/>\n'
        '    <framepos name="tip" objtype="site" objname="tip1"/>\n'
    )
    motors = (
        '    <motor name="M1" joint="v1" gear="1" ctrlrange="-4000 4000"/>\n'
        '    <motor name="M2" joint="v2" gear="1" ctrlrange="-4000 4000"/>\n'
    )
    assert sensors in text and motors in text
    lines, motor_lines = sensors.splitlines(keepends=True), motors.splitlines(keepends=True)
    reordered = text.replace(sensors, lines[2] + lines[0] + lines[1]).replace(motors, motor_lines[1] + motor_lines[0])
    lab = _lab_on(FiveBarLab, reordered, tmp_path, "fivebar")
    assert lab.model.sensor(0).name == "tip" and lab.model.actuator(0).name == "M2"
    original, moved = reglab.run("fivebar", duration=2.0), reglab.run(lab, duration=2.0)
    for group in ("state", "output", "input"):
        assert np.array_equal(original.trajectory.values(group), moved.trajectory.values(group)), group
    assert original.metrics == moved.metrics


def test_a_deviation_input_is_its_operating_value_plus_what_the_controller_returns():
    class OffsetPlant(PendulumPlant):
        def make_inputs(self):
            return (InputPort("torque", "N m", "hinge torque U", variable="deviation", operating_value=0.3),)

    class Offset(PendulumLab):
        plant_type = OffsetPlant

    lab = Offset("thesis", {"noise_width": 0.0})
    assert lab.inputs["torque"].meaning == "deviation from 0.3 N m"
    policy = lambda t, y, r: np.array([math.sin(t)])  # noqa: E731
    deviation = reglab.run(lab, controller=Recorder(None, policy), duration=1.0).trajectory
    absolute = reglab.run(
        "pendulum",
        overrides={"noise_width": 0.0},
        controller=Recorder(None, lambda t, y, r: policy(t, y, r) + 0.3),
        duration=1.0,
    ).trajectory
    assert np.array_equal(deviation.values("input"), absolute.values("input"))
    assert np.array_equal(deviation.values("state"), absolute.values("state"))
    assert deviation["input.torque"][0] == pytest.approx(0.3)


def test_furutas_measured_pendulum_angle_is_the_wrapped_angle_the_spec_judges():
    lab = FurutaLab()
    assert lab.outputs["x2"].wrap and lab.outputs["x2"].range == "[-pi, pi) rad"
    traj = reglab.run(lab, "swingup").trajectory
    measured, judged, state = traj["output.x2"], traj["derived.x2_wrapped"], traj["state.x2"]
    assert np.all((-math.pi <= measured) & (measured < math.pi))
    assert np.array_equal(measured, judged)  # noise-free: the controller sees the spec's angle
    assert state[0] == pytest.approx(math.pi) and measured[0] == pytest.approx(-math.pi)  # hanging
    turns = (state - measured) / (2 * math.pi)
    assert np.allclose(turns, np.round(turns), atol=1e-9)  # the state is the same angle, unwrapped


@pytest.mark.parametrize(
    ("lab", "spec", "default"),
    [
        ("dc_motor", "reglab.controllers:PID", True),
        ("pendulum", "reglab.controllers:ObserverStateFeedback", True),
        ("tanks", "reglab.controllers:ObserverStateFeedback", True),
        ("fivebar", "reglab.controllers:ThesisTaskSpacePID", True),
        ("furuta", "reglab.controllers:SwingUpSupervisor", True),
        ("feedforward", "reglab.controllers:ReferenceFeedforward", True),
        ("two_masses", "reglab.controllers:OpenLoop", True),
        ("fivebar", "reglab.controllers:JacobianTaskSpacePID", False),
        ("feedforward", "reglab.controllers:PID", False),
    ],
)
def test_the_librarys_controllers_run_from_the_command_line_with_the_labs_defaults(capsys, lab, spec, default):
    code = main(["run", lab, "--controller", spec, "--no-record", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code in (0, 1) and data["controller"] == spec.partition(":")[2]
    if default:  # the lab's own controller, made from the lab: the same run as with no --controller
        main(["run", lab, "--no-record", "--json"])
        assert data["metrics"] == json.loads(capsys.readouterr().out)["metrics"]


def test_the_jacobian_controller_from_the_command_line_is_the_labs_jacobian_setting(capsys):
    main(["run", "fivebar", "--controller", "reglab.controllers:JacobianTaskSpacePID", "--no-record", "--json"])
    via_class = json.loads(capsys.readouterr().out)["metrics"]
    main(["run", "fivebar", "--set", "controller=jacobian", "--no-record", "--json"])
    assert via_class == json.loads(capsys.readouterr().out)["metrics"]


def test_a_library_controller_without_defaults_for_a_lab_says_what_to_do(capsys):
    code = main(["run", "pendulum", "--controller", "reglab.controllers:PID", "--no-record"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "lab pendulum has no PID gains" in err
    code = main(["run", "pendulum", "--controller", "reglab.controllers:NoSuch", "--no-record"])
    err = capsys.readouterr().err
    assert code == 2 and "has no class 'NoSuch'" in err
    code = main(["run", "pendulum", "--controller", "no.such.module:C", "--no-record"])
    err = capsys.readouterr().err
    assert code == 2 and "controller module 'no.such.module' does not import" in err
