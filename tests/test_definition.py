"""A lab author's mistakes fail when the lab is made (or its own controller connects), not as ``nan FAIL`` later."""

from __future__ import annotations

import dataclasses

import pytest
from reglab.labs.pendulum import PendulumLab, PendulumPlant, PendulumTask

import reglab
from reglab import Line, Requirement, Spec
from reglab.model.ports import StatePort
from reglab.model.presentation import Presentation


def _with_spec(*requirements: Requirement) -> type[PendulumLab]:
    class Respecified(PendulumLab):
        def make_scenarios(self):
            scenarios = dict(super().make_scenarios())
            scenarios["balance"] = dataclasses.replace(scenarios["balance"], spec=Spec(requirements))
            return scenarios

    return Respecified


def test_a_spec_naming_a_metric_the_lab_does_not_compute_is_refused():
    with pytest.raises(RuntimeError) as info:
        _with_spec(Requirement("setling_time", 6.0))()
    message = str(info.value)
    assert "scenario balance: the spec names metric 'setling_time', which is not computed" in message
    assert "estimate_error_rms, peak_torque, settling_time, steady_state_error" in message


def test_a_requirement_drawn_beside_a_column_no_run_has_is_refused():
    with pytest.raises(RuntimeError, match=r"requirement peak_torque names 'input.torq', which no run has"):
        _with_spec(Requirement("peak_torque", 10.0, "<=", "input.torq"))()


def _presented(presentation: type[Presentation]) -> type[PendulumLab]:
    class Presented(PendulumLab):
        presentation_type = presentation

    return Presented


def test_a_panel_naming_an_unknown_column_is_refused():
    class Misdrawn(Presentation):
        def panels(self):
            return [("angle", ["state.theta", "state.thta"])]

    with pytest.raises(RuntimeError, match=r"panel 'angle' names 'state.thta', which no run has; the columns are"):
        _presented(Misdrawn)()


def test_a_line_for_an_unknown_signal_is_refused():
    class Mislined(Presentation):
        def lines(self, scenario):
            return (Line("limit", "derived.energy", 1.0),)

    with pytest.raises(RuntimeError, match=r"line limit names 'derived.energy', which no run has"):
        _presented(Mislined)()


def test_the_labs_own_controller_must_report_the_signals_its_panels_name():
    class ExpectantPresentation(Presentation):
        def panels(self):
            return [*super().panels(), ("innovation", ["signal.innovation_thta"])]

    Expectant = _presented(ExpectantPresentation)

    lab = Expectant()  # controller signals are the controller's: checked when it connects
    with pytest.raises(
        RuntimeError, match=r"names 'signal.innovation_thta', which its controller ObserverStateFeedback"
    ):
        reglab.run(lab)

    class Mine:
        def step(self, t, y, r):
            return 0.0

    reglab.run(lab, controller=Mine(), duration=0.1)  # another controller: the lab's signals are not its own


def test_a_metric_carries_its_computation_so_the_judged_metrics_are_the_declared_ones():
    # A task's metrics are its methods marked @metric: each declared metric is computed, and nothing else.
    lab = reglab.load_lab("pendulum")
    declared = [m.name for m in lab.metric_definitions()]
    assert declared == ["settling_time", "steady_state_error", "estimate_error_rms", "peak_torque"]
    assert list(reglab.run(lab, duration=5.0).metrics) == declared

    # A metric declared without a computation is refused when the lab is made, before anything runs.
    class Forgetful(PendulumTask):
        def metric_definitions(self):
            return tuple(
                dataclasses.replace(m, compute=None) if m.name == "peak_torque" else m
                for m in super().metric_definitions()
            )

    class ForgetfulLab(PendulumLab):
        task_type = Forgetful

    with pytest.raises(RuntimeError, match=r"scenario balance: metric peak_torque has no computation"):
        ForgetfulLab()


def test_a_task_without_its_default_controller_is_refused_when_the_lab_is_made():
    # make_scenarios and default_controller are the two hooks every task writes (reglab.Task's abstract methods).
    class NoController(reglab.Task):
        def make_scenarios(self):
            return {}

    class NoControllerLab(PendulumLab):
        task_type = NoController

    with pytest.raises(TypeError, match="abstract class NoController with abstract method default_controller"):
        NoControllerLab()


def test_an_operating_point_without_a_description_is_refused():
    class Mute(PendulumPlant):
        operating_point_descriptions = {"upright": "balanced"}  # noqa: RUF012

    class MuteLab(PendulumLab):
        plant_type = Mute

    with pytest.raises(RuntimeError, match=r"operating point 'hanging' has no description"):
        MuteLab()


def _with_plant(plant: type[PendulumPlant]) -> type[PendulumLab]:
    class Planted(PendulumLab):
        plant_type = plant

    return Planted


def test_states_listed_out_of_the_models_order_are_refused():
    # Velocity before position, the same count: without the binding this ran and reported nonsense.
    class Swapped(PendulumPlant):
        def make_states(self):
            theta, theta_dot = super().make_states()
            return (theta_dot, theta)

    with pytest.raises(RuntimeError) as info:
        _with_plant(Swapped)()
    message = str(info.value)
    assert (
        "state theta_dot is joint hinge's velocity, entry 1 of [qpos, qvel, act], but is listed as entry 0" in message
    )
    assert "list the states in the model's order: joint hinge's position, joint hinge's velocity" in message

    class Unbound(PendulumPlant):
        def make_states(self):
            return (StatePort("theta", "rad"), StatePort("theta_dot", "rad/s"))

    with pytest.raises(RuntimeError, match=r"state theta names no joint or actuator; bind it: StatePort\('theta'"):
        _with_plant(Unbound)()

    class Misnamed(PendulumPlant):
        def make_states(self):
            return (
                StatePort("theta", "rad", joint="hnge"),
                StatePort("theta_dot", "rad/s", joint="hinge", quantity="velocity"),
            )

    with pytest.raises(RuntimeError, match=r"state theta names joint 'hnge'; the joints are hinge"):
        _with_plant(Misnamed)()


def test_an_edit_naming_an_element_the_mjcf_lacks_is_one_line_naming_the_ones_it_has():
    class Typo(PendulumPlant):
        def edit_model(self, mjcf):
            mjcf.body("pol").mass = 2.0

    with pytest.raises(RuntimeError) as info:
        _with_plant(Typo)()
    message = str(info.value)
    assert (
        message
        == "lab pendulum: edit_model names body 'pol', which pendulum.xml does not have; its bodies are world, pole"
    )


def test_a_plant_model_reading_a_controller_parameter_is_refused():
    # A sweep shares a plant model between members whose plant parameters agree: it may not read a gain.
    class Greedy(PendulumPlant):
        def make_outputs(self):
            del self.params.q_theta  # not even a deletion
            return super().make_outputs()

    class Peeking(PendulumPlant):
        def make_outputs(self):
            assert self.params.q_theta > 0
            return super().make_outputs()

    with pytest.raises(
        RuntimeError, match=r"the plant model reads parameter q_theta \(a controller parameter\); .* also_reads"
    ):
        _with_plant(Peeking)()
    with pytest.raises(AttributeError):
        _with_plant(Greedy)()


def test_guides_come_from_the_requirements():
    lab = reglab.load_lab("pendulum")
    lines = lab.scenario("balance").lines(lab)
    by_name = {line.name: line for line in lines}
    # peak_torque <= 10 N m drawn at +-10 over the whole run; the settling band from 4 + 6 s, 2 % of the 0.2 step.
    assert (by_name["peak_torque_upper"].value, by_name["peak_torque_lower"].value) == (10.0, -10.0)
    band = by_name["settling_time_theta_1_upper"]
    assert band.signal == "state.theta" and band.start == 10.0 and band.value == pytest.approx(0.2 + 0.004)
