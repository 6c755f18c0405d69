"""The linear-vs-nonlinear scenario: MuJoCo beside its linearization, and where the linear model stops being good.

The pendulum's free swing has an exact solution (Jacobi elliptic functions), so
both the MuJoCo run and the reported linearization error are checked against
theory, not against the code that computes them.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.optimize
import scipy.special
from reglab.analysis import ReglabError
from reglab.controllers import LinearPrediction
from reglab.labs.two_masses import TwoMassesLab
from rerun.chunk import RrdReader

import reglab
from reglab.cli.commands import main
from reglab.model.linearity import comparison_scenario, error_sweep, free_responses

OMEGA0 = math.sqrt(0.75)  # thesis set: H m g / (2 J) = 0.75 1/s^2
HORIZON = 2 * 2 * math.pi / OMEGA0  # two small-angle periods, 14.51 s


def scenario_in(lab, scenario) -> str:
    """Add ``scenario`` to ``lab``'s scenarios and return its name (a run takes scenarios by name)."""
    lab.scenarios[scenario.name] = scenario
    return scenario.name


def exact_swing(a: float, t: np.ndarray, omega0: float = OMEGA0) -> np.ndarray:
    """Deviation from hanging of a pendulum released at rest at ``a``: sin(phi/2) = k sn(K - w0 t | k^2)."""
    k = math.sin(a / 2)
    m = k * k
    sn, _, _, _ = scipy.special.ellipj(scipy.special.ellipk(m) - omega0 * t, m)
    return 2 * np.arcsin(k * sn)


def exact_error(a: float) -> float:
    """The linearization error over two periods from the exact solution: max |phi - a cos(w0 t)| / a."""
    t = np.linspace(0, HORIZON, 200001)
    return float(np.max(np.abs(exact_swing(a, t) - a * np.cos(OMEGA0 * t))) / a)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("lvn") / "pendulum-lvn.rrd"
    lab = reglab.load_lab("pendulum", "thesis")
    return lab, reglab.run(lab, "linear-vs-nonlinear", out=path), path


def test_mujoco_swings_as_the_exact_solution_and_the_linear_model_as_a_cosine(recorded):
    _, result, _ = recorded
    traj = result.trajectory
    t = traj.time
    assert t[-1] == pytest.approx(HORIZON, abs=0.01)
    # RK4 at 1 ms on a 7.3 s period: the MuJoCo swing is the elliptic-function solution to 1e-9 rad.
    assert np.max(np.abs(traj["state.theta"] - math.pi - exact_swing(0.2, t))) < 1e-9
    # The linear model beside it: pi + 0.2 cos(w0 t), the linearization at `hanging`, exactly.
    assert np.max(np.abs(traj["signal.linear_theta"] - math.pi - 0.2 * np.cos(OMEGA0 * t))) < 1e-9
    assert np.all(traj["input.torque"] == 0.0)


def test_the_reported_error_against_amplitude_is_the_exact_one(recorded):
    lab, result, _ = recorded
    sweep = error_sweep(lab, lab.scenario("linear-vs-nonlinear"))
    assert sweep["amplitudes"] == [0.01, 0.03, 0.1, 0.2, 0.4, 0.8, 1.6]
    for a, e in zip(sweep["amplitudes"], sweep["errors"], strict=True):
        # The exact error's own grid (73 us) resolves the maximum to ~1e-8 relative.
        assert e == pytest.approx(exact_error(a), rel=1e-4), a
    assert result.metrics["linearization_error"] == pytest.approx(exact_error(0.2), rel=1e-4)
    assert result.metrics["small_amplitude_error"] == pytest.approx(exact_error(0.01), rel=1e-4)
    # Second order in the amplitude (sin has no quadratic term): e(0.03) / e(0.01) = 9.
    assert sweep["errors"][1] / sweep["errors"][0] == pytest.approx(9.0, rel=1e-2)
    # The limit where the error reaches 10 %, against a root-finder on the exact error.
    exact_limit = scipy.optimize.brentq(lambda a: exact_error(a) - 0.1, 0.2, 0.8, xtol=1e-6)
    assert exact_limit == pytest.approx(0.380, abs=1e-3)  # 21.8 degrees over two periods
    assert result.metrics["amplitude_limit"] == pytest.approx(exact_limit, rel=1e-3)
    assert result.passed, result.table()


def test_both_models_are_in_one_recording_with_the_report(recorded):
    _, result, path = recorded
    entities = set(RrdReader(str(path)).store().schema().entity_paths())
    assert {"/signals/state/theta", "/signals/signal/linear_theta", "/comparison", "/world/pole"} <= entities
    report = result.report
    assert report["operating_point"] == "hanging" and report["amplitude_limit"] == result.metrics["amplitude_limit"]
    assert [row[0] for row in report["error_vs_amplitude"]] == [0.01, 0.03, 0.1, 0.2, 0.4, 0.8, 1.6]
    assert result.design["x0"].tolist() == [math.pi, 0.0]  # the controller's design: the linear model it runs


def test_the_limit_does_not_depend_on_g_and_the_cli_reports_it(capsys):
    # Time scales with the period, so the error against amplitude is the same under g = 9.81.
    code = main(
        ["run", "pendulum", "--params", "physical", "--scenario", "linear-vs-nonlinear", "--json", "--no-record"]
    )
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["passed"]
    assert data["metrics"]["amplitude_limit"] == pytest.approx(0.380, abs=1e-3)
    errors = [e for _, e in data["report"]["error_vs_amplitude"]]
    assert errors[0] == pytest.approx(exact_error(0.01), rel=1e-4)


def test_the_machinery_on_a_linear_lab_finds_no_limit():
    # Two masses and a spring are linear: the linearization is the model, the error is round-off.
    lab = TwoMassesLab()
    scenario = comparison_scenario(
        lab,
        operating_point="rest",
        direction={"x1": -1.0, "x2": 1.0},
        amplitude=0.1,
        horizon=1.0,
        compared=("x1", "x2"),
        amplitudes=(0.01, 0.1, 0.3),
        unit="m",
    )
    result = reglab.run(lab, scenario_in(lab, scenario))
    metrics = result.metrics
    assert metrics["linearization_error"] < 1e-8 and metrics["amplitude_limit"] == math.inf


def test_the_machinery_on_the_four_tanks():
    # What the tanks lab needs: its operating point x0 and one call.  Levels scaled by (1 + a):
    # the outflow's square root makes the error first order in a.
    lab = reglab.load_lab("tanks", "thesis")
    x0 = lab.plant.x0
    scenario = comparison_scenario(
        lab,
        operating_point="x0",
        direction={f"x{i + 1}": float(x0[i]) for i in range(4)},
        amplitude=0.2,
        horizon=300.0,
        compared=("x1", "x2", "x3", "x4"),
        amplitudes=(0.01, 0.02, 0.9),
    )
    t, nonlinear, linear = free_responses(lab, scenario, 0.01)
    assert t[-1] == pytest.approx(300.0)
    assert np.allclose(nonlinear[0], 1.01 * x0) and np.allclose(linear[0], nonlinear[0])
    assert np.allclose(nonlinear[-1], x0, rtol=2e-3)  # draining back to the operating point
    sweep = error_sweep(lab, scenario)
    assert sweep["errors"][1] / sweep["errors"][0] == pytest.approx(2.0, rel=0.02)
    assert sweep["errors"][0] < 1e-3 and sweep["errors"][2] < 0.1
    assert reglab.run(lab, scenario_in(lab, scenario)).metrics["linearization_error"] == pytest.approx(
        float(np.interp(0.2, [0.02, 0.9], sweep["errors"][1:])), rel=0.5
    )


def test_bad_comparisons_are_refused_in_one_line():
    lab = reglab.load_lab("pendulum")
    common = dict(operating_point="hanging", amplitude=0.1, horizon=1.0, compared=("theta",))
    with pytest.raises(ReglabError, match="unknown state 'phi' for lab pendulum"):
        comparison_scenario(lab, direction={"phi": 1.0}, amplitudes=(0.1,), **common)
    with pytest.raises(ReglabError, match="amplitudes must be positive and strictly increasing"):
        comparison_scenario(lab, direction={"theta": 1.0}, amplitudes=(0.2, 0.1), **common)
    with pytest.raises(ReglabError, match=r"tolerance = 2.0 is not accepted; use a number in \(0, 1\)"):
        comparison_scenario(lab, direction={"theta": 1.0}, amplitudes=(0.1,), tolerance=2.0, **common)
    with pytest.raises(ReglabError, match="unknown operating point 'sideways'"):
        comparison_scenario(
            lab, direction={"theta": 1.0}, amplitudes=(0.1,), **{**common, "operating_point": "sideways"}
        )
    from reglab.labs.feedforward import FeedforwardLab

    ff = FeedforwardLab()
    with pytest.raises(ReglabError, match="has no MuJoCo model"):
        comparison_scenario(
            ff,
            operating_point="origin",
            direction={"x1": 1.0},
            amplitude=0.1,
            horizon=1.0,
            compared=("x1",),
            amplitudes=(0.1,),
        )
    with pytest.raises(ReglabError, match="LinearPrediction needs a continuous"):
        LinearPrediction(lab.linearize("hanging", dt=0.01), [math.pi, 0], [0], [0.1, 0], 0.01, state_names=("a", "b"))
