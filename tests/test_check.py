"""``reglab check``: grading under variations of the plant the controller was not tuned on."""

from __future__ import annotations

import json
import shlex
from typing import ClassVar

import pytest

import reglab
from reglab.cli.commands import main
from reglab.teaching.check import check, draw_variations


class Spy:
    """Records the parameters it is told; the pendulum's own controller does the work."""

    told: ClassVar[list] = []

    def __init__(self, lab):
        Spy.told.append(lab.params.as_dict())
        self.inner = lab.task.default_controller(lab.scenario("balance"))
        self.sample_time = self.inner.sample_time
        self.state_estimate = self.inner.state_estimate

    def reset(self):
        self.inner.reset()
        self.state_estimate = self.inner.state_estimate

    def step(self, t, y, r):
        u = self.inner.step(t, y, r)
        self.state_estimate = self.inner.state_estimate
        return u


def test_only_the_plant_varies_and_the_controller_is_told_the_nominal_parameters():
    Spy.told = []
    result = check("pendulum", Spy, variations=4, seed=3)
    nominal = reglab.load_lab("pendulum").params.as_dict()
    assert len(Spy.told) == 4 and all(told == nominal for told in Spy.told)
    plants = [v.plant for v in result.variations]
    assert all(abs(p["m"] / nominal["m"] - 1) <= 0.1 for p in plants) and len({p["m"] for p in plants}) == 4
    # The physics did use them: the run of variation 0, repeated with --plant, gives the same metrics.
    v = result.variations[0]
    again = reglab.run("pendulum", seed=v.seed, controller=Spy, plant=v.plant, initial=v.initial)
    assert again.metrics == result.outcomes[0]["metrics"]
    assert again.params == nominal and again.plant == pytest.approx(v.plant)
    plain = reglab.run("pendulum", seed=v.seed, controller=Spy, initial=v.initial)
    assert plain.metrics != again.metrics


def test_the_variations_follow_from_the_seed_and_stay_in_the_bands():
    lab = reglab.load_lab("fivebar")
    a, b, c = (draw_variations(lab, "reach", 6, s) for s in (0, 0, 1))
    assert a == b and a != c
    for v in a:
        for name, value in v.plant.items():
            assert abs(value / getattr(lab.params, name) - 1) <= lab.variations.parameters[name]
        assert v.plant["L2"] >= v.plant["L1"]  # a draw the lab refuses (L2 < L1) is drawn again
        for name, value in v.initial.items():
            assert abs(value - lab.initial_state(lab.scenario("reach"))[lab.states.index(name)]) <= 0.02


def test_a_controller_tuned_to_the_nominal_plant_passes_there_and_fails_under_variation():
    # Open loop: the voltage that holds exactly 1 rad/s on the nominal motor, no feedback at all.
    lab = reglab.load_lab("dc_motor")
    (num,), den = lab.plant.transfer_function_coefficients()
    volts = den[-1] / num  # 1 / DC gain

    class Fragile:
        def step(self, t, y, r):
            return volts * r[0]

    nominal = reglab.run(lab, controller=Fragile, overrides=None)
    assert nominal.metrics["steady_state_error"] < 1.0  # on the rig it was tuned for: within 1 %
    graded = check("dc_motor", Fragile, variations=8)
    row = next(r for r in graded.rows if r.name == "steady_state_error")
    assert row.passes < row.runs and not graded.passed and row.worst > 1.0
    # The threshold relaxes the verdict, not the rows.
    lenient = check("dc_motor", Fragile, variations=8, threshold=0.0)
    assert lenient.passed and lenient.rows == graded.rows


def test_the_cli_prints_each_rows_pass_fraction_worst_value_and_how_to_repeat_it(capsys, tmp_path):
    path = tmp_path / "mine.py"
    path.write_text(
        "class Weak:\n"
        "    def __init__(self, lab):\n"
        "        self.kp = 2.0\n"
        "    def step(self, t, y, r):\n"
        "        return self.kp * (r[0] - y[0])\n"
    )
    code = main(["check", "dc_motor", str(path), "--variations", "3"])
    out = capsys.readouterr().out
    assert code == 1
    assert "steady_state_error" in out and "/3" in out and "variation" in out
    repeat = next(line for line in out.splitlines() if "repeat variation" in line).split(": ", 1)[1]
    argv = shlex.split(repeat)
    assert argv[:2] == ["reglab", "run"] and f"{path}:Weak" in argv and "--plant" in argv
    code = main([*argv[1:], "--no-record", "--json"])
    repeated = json.loads(capsys.readouterr().out)
    assert code == 1 and repeated["plant"] and not repeated["passed"]
    code = main(["check", "dc_motor", str(path), "--variations", "3", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 1 and data["passed"] is False and len(data["variations"]) == 3
    assert {"name", "pass_fraction", "worst", "worst_variation"} <= set(data["rows"][0])


def test_the_labs_own_controllers_pass_their_robust_tasks():
    for lab, task in (("pendulum", "balance"), ("tanks", "integral"), ("dc_motor", "step"), ("fivebar", "reach")):
        result = check(lab, task=task, variations=3, seed=11)
        assert result.passed, result.table()


def test_bad_plant_and_initial_values_are_refused(capsys):
    with pytest.raises(reglab.ReglabError, match="parameter q_theta is a controller parameter"):
        reglab.run("pendulum", plant={"q_theta": 1.0})
    with pytest.raises(reglab.ReglabError, match="unknown state 'phi' for an initial value"):
        reglab.run("pendulum", initial={"phi": 0.1})
    assert main(["check", "pendulum", "--variations", "0"]) == 2
    assert "variations = 0 is not accepted; use a number in [1, 1000]" in capsys.readouterr().err
    code = main(["run", "pendulum", "--plant", "m", "--no-record"])
    assert code == 2 and "malformed --plant 'm'" in capsys.readouterr().err


def test_a_file_with_one_controller_needs_no_class_name(capsys, tmp_path):
    path = tmp_path / "two.py"
    path.write_text("class A:\n    def step(self, t, y, r):\n        return 0.0\nclass B(A):\n    pass\n")
    code = main(["check", "pendulum", str(path), "--variations", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "defines 2 controller classes (A, B)" in err
    path.write_text("import math\nclass Only:\n    def step(self, t, y, r):\n        return 0.0\n")
    code = main(["check", "pendulum", str(path), "--variations", "1", "--json"])
    assert code == 1 and json.loads(capsys.readouterr().out)["controller"] == "Only"


def test_the_variation_to_repeat_is_the_worst_of_the_first_failing_row():
    # The lab's own feedforward fails model_error_max when the true plant's gain is off (the lesson of its page).
    result = check("feedforward", None, variations=6, seed=0)
    first_failing = next(r for r in result.rows if r.passes < r.runs)
    assert result.worst_variation() == first_failing.worst_variation
    assert f"repeat variation {first_failing.worst_variation}:" in result.table()
    values = [o["metrics"][first_failing.name] for o in result.outcomes]
    assert values[first_failing.worst_variation] == max(values)  # a <= bound: the worst is the largest


@pytest.mark.parametrize("lab", ["tanks", "furuta"])
def test_check_on_the_engine_is_check_one_run_after_another(lab):
    # By name, the variations run in lock-step (reglab.simulation.engine); given as an object, one reglab.run each.
    engine = check(lab, variations=3, seed=4)
    alone = check(reglab.load_lab(lab), variations=3, seed=4)
    assert engine.outcomes == alone.outcomes
    assert engine.rows == alone.rows
    assert engine.controller == alone.controller
