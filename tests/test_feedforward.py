"""Lab 2, feedforward from the reference (thesis 3.3): realizations, figs 3.4-3.5, the naive way, CLI, dm_env.

Every number is checked two ways: the lab (runner + LtiPlants + the sampled
controller) against python-control (continuous transfer functions, and the
same sampled-data loop assembled from ``control.c2d`` blocks).
"""

from __future__ import annotations

import dataclasses
import json
import math

import control
import numpy as np
import pytest
from conftest import cli
from reglab.analysis import ReglabError, lti_step_info, observable_canonical_form
from reglab.labs.feedforward import PLANT_DEN, PLANT_NUM, STEP_TIME, FeedforwardLab, _pid_polynomials, naive_feedforward
from rerun.chunk import RrdReader

import reglab
from reglab.simulation.env import make_environment
from reglab.simulation.plants import LtiPlants

s = control.tf("s")
G = (10 * s + 20) / (s**3 + 5 * s**2 + 14 * s + 24)  # the thesis's Lab 2, typed in (not from the lab)
F = (0.711 * s**2 + 2.043 * s + 5.33) / (0.1 * s**2 + s)
GM = 100 / (s**2 + 20 * s + 100)


@pytest.fixture(scope="module")
def runs():
    lab = FeedforwardLab()
    return {name: reglab.run(lab, name) for name in ("pid", "feedforward")}


# ------------------------------------------------------------------ realizations
def test_ff_is_realized_in_the_thesis_observable_canonical_form():
    Ff = FeedforwardLab().task.feedforward()
    # thesis 3.3.1, typed in.
    assert np.array_equal(Ff.A, [[-22, 1, 0], [-140, 0, 1], [-200, 0, 0]])
    assert np.allclose(Ff.B, [[-170], [-1260], [-1760]], rtol=0, atol=1e-12)
    assert np.array_equal(Ff.C, [[1, 0, 0]]) and np.allclose(Ff.D, [[10]], rtol=0, atol=1e-12)
    # The same as python-control's observable form of Gm / G ...
    reference = control.canonical_form(control.ss(control.minreal(GM / G, verbose=False)), "observable")[0]
    for name in "ABCD":
        assert np.allclose(getattr(Ff, name), getattr(reference, name), atol=1e-9), name
    # ... and its transfer function is the thesis's Ff.
    tf = control.tf(Ff)
    assert np.allclose(tf.num[0][0], [10, 50, 140, 240], atol=1e-9)
    assert np.allclose(tf.den[0][0], [1, 22, 140, 200], atol=1e-9)


def test_plant_pid_and_reference_model_realize_spec_transfer_functions():
    lab = FeedforwardLab()
    for realized, expected in ((lab.plant.system, G), (lab.task.pid(), F), (lab.task.reference_model(), GM)):
        difference = control.tf(realized) - expected
        # A realization's tf equals the original when the difference has (numerically) zero numerator.
        assert np.max(np.abs(control.minreal(difference, verbose=False).num[0][0])) < 1e-9
    assert np.allclose(lab.task.pid().D, [[7.11]], atol=1e-12)  # kp + kd / tf: F is biproper too
    assert list(lab.plant.system.state_labels) == ["x1", "x2", "x3"] and np.array_equal(lab.plant.system.C, [[1, 0, 0]])


def relative_difference(X, Y):
    """max |X - Y| over max |Y|: 0 for two zero matrices."""
    X, Y = np.asarray(X, dtype=float), np.asarray(Y, dtype=float)
    return float(np.max(np.abs(X - Y), initial=0.0) / max(float(np.max(np.abs(Y), initial=0.0)), 1e-300))


def test_observable_canonical_form_agrees_with_python_controls_observable_form():
    cases = [
        (PLANT_NUM, PLANT_DEN),
        _pid_polynomials(1.51, 5.33, 0.56, 0.1),
        ([100.0], [1.0, 20.0, 100.0]),
        FeedforwardLab().task.feedforward_polynomials(),
    ]
    rng = np.random.default_rng(3)
    for degree, biproper in ((2, False), (3, True), (5, False), (4, True)):
        den = [rng.uniform(0.5, 2.0), *rng.uniform(0.5, 5.0, degree)]
        cases.append((list(rng.standard_normal(degree + biproper)), den))
    for num, den in cases:
        ours = observable_canonical_form(num, den)
        theirs, _ = control.observable_form(control.tf2ss(list(num), list(den)))
        for name in "ABCD":
            assert relative_difference(getattr(ours, name), getattr(theirs, name)) <= 1e-9, (num, den, name)


def test_observable_canonical_form_keeps_a_cancelling_pole_zero_pair():
    # (s + 1) / ((s + 1)(s + 2)): python-control's route needs an observable realization to start from.
    with pytest.raises(ValueError, match="singular"):
        control.observable_form(control.tf2ss([1, 1], [1, 3, 2]))
    ours = observable_canonical_form([1, 1], [1, 3, 2])
    assert ours.nstates == 2 and np.linalg.matrix_rank(control.obsv(ours.A, ours.C)) == 2
    assert np.linalg.matrix_rank(control.ctrb(ours.A, ours.B)) == 1  # the cancelled mode s = -1
    for s_ in (0.3, 2.0j, -5.0):
        assert complex(ours(s_)) == pytest.approx(1 / (s_ + 2), rel=1e-12)


def test_observable_canonical_form_refuses_what_has_no_realization():
    with pytest.raises(ReglabError, match=r"improper .* differentiates its input"):
        observable_canonical_form([1, 0, 0], [1, 1])
    with pytest.raises(ReglabError, match="degree >= 1"):
        observable_canonical_form([1], [2])
    with pytest.raises(ReglabError, match="strictly proper"):
        LtiPlants([control.ss([[-1]], [[1]], [[1]], [[1]])], 1e-3, ["u"], (np.full(1, -1.0), np.full(1, 1.0)))


# -------------------------------------------------------------- figs 3.4 and 3.5
def test_pid_alone_overshoots_as_in_fig_3_4(runs):
    m = runs["pid"].metrics
    truth = lti_step_info(control.feedback(F * G, 1), 8.0)  # the continuous loop, 20001 samples
    assert truth.overshoot == pytest.approx(5.967, abs=1e-3) and truth.settling_time == pytest.approx(1.744, abs=1e-3)
    # The 1 ms hold costs phase margin: +0.04 points of overshoot here (it halves with h, see below).
    assert m["overshoot"] == pytest.approx(truth.overshoot, abs=0.1)
    assert m["settling_time"] == pytest.approx(truth.settling_time, abs=5e-3)  # a few samples of 1 ms
    # A first check's "about 5.9 %, 1.77 s" is python-control's step_info on its default grid (27 ms here):
    coarse = control.step_info(control.feedback(F * G, 1))
    assert coarse["Overshoot"] == pytest.approx(5.94, abs=0.01)
    assert coarse["SettlingTime"] == pytest.approx(1.77, abs=0.01)
    # so the lab agrees with that check to within what its grid resolves: 0.15 points of overshoot;
    # one 27 ms grid step plus its rounding to 0.01 s of settling time.
    assert m["overshoot"] == pytest.approx(5.9, abs=0.15)
    assert m["settling_time"] == pytest.approx(1.77, abs=0.0272 + 0.005)
    assert m["model_error_max"] > 0.1  # the PID's response is nowhere near Gm r
    assert runs["pid"].passed


def test_with_gm_and_ff_the_output_follows_gm_r_as_in_fig_3_5(runs):
    m = runs["feedforward"].metrics
    # In continuous time Gry = Gm exactly (python-control, minimal realization).
    Ff = GM / G
    gry = control.minreal(GM + (Ff * G - GM) / (1 + F * G), verbose=False)
    assert np.max(np.abs(control.minreal(gry - GM, verbose=False).num[0][0])) < 1e-8
    model = lti_step_info(GM, 2.0)
    assert model.settling_time == pytest.approx(0.583, abs=1e-3) and model.overshoot == 0.0
    # Sampled at 1 ms the only error is the hold of Ff r: O(h), 0.47 % of the step (halves with h, below).
    assert m["model_error_max"] < 0.006
    assert m["overshoot"] < 0.05
    # Settling: Gm's, shifted by the small model error where Gm r creeps in at 0.17 /s: < 10 ms.
    assert m["settling_time"] == pytest.approx(model.settling_time, abs=0.01)
    assert m["settling_time"] == pytest.approx(0.59, abs=0.01)  # the first check
    assert m["steady_state_error"] < 1e-5
    assert m["peak_input"] == pytest.approx(10.0, abs=1e-9)  # Ff's direct term, at the step
    assert runs["feedforward"].passed


@pytest.mark.parametrize("scenario", ["pid", "feedforward"])
def test_the_lab_is_the_sampled_data_loop_python_control_builds(runs, scenario):
    result = runs[scenario]
    h = result.sample_time
    Gd, Fd, Gmd = (control.c2d(control.ss(sys), h, "zoh") for sys in (G, F, GM))
    if scenario == "pid":
        loop = control.feedback(Gd * Fd, 1)
    else:
        Ffd = control.c2d(FeedforwardLab().task.feedforward(), h, "zoh")
        loop = control.feedback(Gd, Fd) * (Fd * Gmd + Ffd)
    t = result.trajectory.time
    y = control.forced_response(loop, t, result.trajectory["reference.r"]).outputs
    # Same arithmetic in another order: agreement to round-off.
    assert np.max(np.abs(y - result.trajectory["output.y"])) < 1e-9


def test_the_remaining_error_is_the_hold_and_halves_with_the_sample_time():
    errors = [
        reglab.run(FeedforwardLab(overrides={"control_period": h}), "feedforward").metrics["model_error_max"]
        for h in (1e-3, 5e-4)
    ]
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.05)


def test_feedforward_needs_a_good_model_of_the_plant():
    # The thesis: this strategy requires very good knowledge of G.  With the plant 20 % stronger than
    # its model, y no longer follows Gm r, but F's integral action still removes the static error.
    result = reglab.run(FeedforwardLab(overrides={"plant_gain": 1.2}), "feedforward")
    assert result.metrics["model_error_max"] > 0.02
    assert result.metrics["steady_state_error"] < 1e-3


def test_a_load_disturbance_enters_at_the_plant_input():
    lab = FeedforwardLab()
    base = lab.scenario("pid")
    lab.scenarios["load"] = dataclasses.replace(
        base, name="load", disturbances=(reglab.Disturbance("load", "u", -0.5, 3.0),)
    )
    traj = reglab.run(lab, "load").trajectory
    t, y = traj.time, traj["output.y"]
    # The load dents y after t = 3 s; static gain G(0) = 20/24 would leave -0.42 without integral action.
    assert y[(t > 3.0) & (t < 4.0)].min() < 0.97
    assert abs(y[-1] - 1.0) < 5e-3
    lab.scenarios["bad"] = dataclasses.replace(
        base, name="bad", duration=1.0, disturbances=(reglab.Disturbance("d", "torque", 1.0, 0.1),)
    )
    with pytest.raises(ReglabError, match=r"unknown input 'torque'.*inputs are u"):
        reglab.run(lab, "bad")


# ------------------------------------------------------------------ the naive way
def test_differentiating_the_step_gives_garbage_that_grows_as_the_sampling_is_refined():
    results = {h: naive_feedforward(h) for h in (1e-2, 1e-3, 1e-4)}
    # The third difference of a unit jump is ~1 / h^3: v grows a thousandfold per decade of h.
    assert results[1e-2].derivative_peak / results[1e-3].derivative_peak == pytest.approx(1e-3, rel=0.1)
    assert results[1e-3].derivative_peak > 1e9
    # The answer is O(10) (Ff's direct term), yet the naive output misses it by more than the answer,
    # and refining the sampling makes it worse: differentiation is ill-posed.
    assert results[1e-2].error > 1.0
    assert results[1e-3].error > 10 * results[1e-2].error
    assert results[1e-4].error > results[1e-3].error > 100
    # The state-space realization is exact at the samples for every h: same values at common times.
    coarse, fine = results[1e-2], results[1e-3]
    assert np.allclose(coarse.exact, fine.exact[::10], atol=1e-10)
    assert fine.exact[fine.time >= STEP_TIME][0] == pytest.approx(10.0)  # the jump through D = 10
    # and it is Ff's step response (python-control, continuous, at the same times after the step).
    after = fine.time >= STEP_TIME
    ff_step = control.step_response(control.tf([10, 50, 140, 240], [1, 22, 140, 200]), fine.time[after] - STEP_TIME)
    assert np.allclose(fine.exact[after], ff_step.outputs, atol=1e-9)


def test_differentiating_pointwise_loses_the_impulses_and_the_direct_term():
    result = naive_feedforward(1e-3, method="pointwise")
    assert result.derivative_peak == pytest.approx(240.0)  # only 240 r is left of the numerator
    at_step = result.time >= STEP_TIME
    assert result.naive[at_step][0] == pytest.approx(0.0, abs=1e-6) and result.exact[at_step][0] == pytest.approx(10)
    assert result.error == pytest.approx(10.0, rel=1e-6)
    # Wrong in shape too, not only at the jump: still far off 0.1 s later.
    later = np.searchsorted(result.time, STEP_TIME + 0.1)
    assert abs(result.naive[later] - result.exact[later]) > 1.0
    with pytest.raises(ReglabError, match="method 'symbolic' is not accepted"):
        naive_feedforward(1e-3, method="symbolic")
    with pytest.raises(ReglabError, match=r"h = 1 is not accepted"):
        naive_feedforward(1)


# ------------------------------------------------------------------ CLI and recording
def test_reglab_run_json_and_recording(capsys, tmp_path):
    out = tmp_path / "ff.rrd"
    code, text, _ = cli(capsys, "run", "feedforward", "--json", "--out", str(out))
    data = json.loads(text)
    assert code == 0 and data["passed"] is True and data["lab"] == "feedforward" and data["scenario"] == "feedforward"
    assert data["metrics"]["model_error_max"] < 0.006
    assert data["design"]["Ff"]["den"] == pytest.approx([1, 22, 140, 200])
    assert data["design"]["feedforward"] is True and data["design"]["discretization"] == "zoh"
    entities = set(RrdReader(str(out)).store().schema().entity_paths())
    for column in ("state/x1", "output/y", "reference/r", "input/u", "derived/model_error", "signal/feedforward"):
        assert f"/signals/{column}" in entities
    assert "/spec" in entities and not any(e.startswith("/world") for e in entities)  # no 3D scene
    code, text, _ = cli(capsys, "run", "feedforward", "--scenario", "pid", "--json", "--no-record")
    assert code == 0 and json.loads(text)["metrics"]["overshoot"] == pytest.approx(6.0, abs=0.05)
    code, text, _ = cli(capsys, "list", "--json")
    entry = next(e for e in json.loads(text)["labs"] if e["name"] == "feedforward")
    assert set(entry["scenarios"]) == {"feedforward", "pid"} and list(entry["operating_points"]) == ["origin"]


def test_reglab_linearize_prints_the_plant_itself(capsys):
    code, text, _ = cli(capsys, "linearize", "feedforward", "--json")
    data = json.loads(text)
    assert code == 0 and data["dt"] is None and data["operating_point"]["name"] == "origin"
    assert data["A"] == [[-5, 1, 0], [-14, 0, 1], [-24, 0, 0]] and data["C"] == [[1, 0, 0]]
    assert np.allclose(data["B"], [[0], [10], [20]]) and data["states"] == ["x1", "x2", "x3"]
    code, text, _ = cli(capsys, "linearize", "feedforward", "--dt", "0.01", "--json")
    discrete = control.c2d(control.ss(G), 0.01, "zoh")
    data = json.loads(text)
    assert data["dt"] == pytest.approx(0.01)
    # The exact ZOH map: the same eigenvalues as python-control's (realizations differ by a similarity).
    eig = np.sort_complex(np.linalg.eigvals(np.array(data["A"])))
    assert np.allclose(eig, np.sort_complex(np.linalg.eigvals(discrete.A)), atol=1e-12)
    code, text, _ = cli(capsys, "linearize", "feedforward")
    assert code == 0 and "A  (rows: x1, x2, x3" in text
    for argv, message in (
        (["--at", "upright"], "unknown operating point 'upright' for lab feedforward; use one of origin"),
        (["--dt", "-1"], "dt = -1.0 is not accepted"),
    ):
        code, _, err = cli(capsys, "linearize", "feedforward", *argv)
        assert code == 2 and message in err and err.count("\n") == 1


def test_bad_input_is_one_line(capsys):
    for argv, message in (
        (["--set", "step=0"], "parameter step = 0 is not accepted"),
        (["--set", "control_period=0.0123456"], "is not a whole multiple of the physics time step"),
        (["--scenario", "naive"], "unknown scenario 'naive' for lab feedforward; use one of feedforward, pid"),
    ):
        code, _, err = cli(capsys, "run", "feedforward", "--no-record", *argv)
        assert code == 2 and message in err and err.count("\n") == 1
    with pytest.raises(ReglabError, match="no MuJoCo physics"):
        FeedforwardLab().physics()


# ------------------------------------------------------------------------ dm_env
def test_the_lti_lab_is_a_dm_env_environment(runs):
    lab = FeedforwardLab()
    scenario = lab.scenario("feedforward")
    env = make_environment("feedforward", "feedforward", seed=0)
    policy = lab.task.default_controller(scenario)
    policy.reset()
    spec = env.action_spec()
    assert spec.shape == (1,) and spec.minimum[0] == -1e3 and spec.maximum[0] == 1e3
    assert set(env.observation_spec()) == {"y"}
    timestep = env.reset()
    ys, rewards, t = [timestep.observation["y"][0]], [], 0.0
    while not timestep.last():
        r = scenario.reference.sample(np.array([t]))[0]
        timestep = env.step(policy.step(t, timestep.observation["y"], r))
        ys.append(timestep.observation["y"][0])
        rewards.append(timestep.reward)
        t = len(rewards) * lab.control_period
    assert len(rewards) == round(scenario.duration / lab.control_period)
    # The same closed loop as the runner's, sample for sample (no noise in this lab by default).
    assert np.allclose(ys, runs["feedforward"].trajectory["output.y"], rtol=0, atol=1e-12)
    assert max(rewards) <= 0 and math.isclose(env.plant.sensors[0, 0], 1.0, abs_tol=1e-4)
    assert env.step([0.0]).first()  # after the last step, the next call starts a new episode


def test_the_lti_plant_saturates_at_its_input_limit_like_an_actuator():
    class Push:
        def __init__(self, value):
            self.value = value

        def step(self, t, y, r):
            return self.value

    beyond = reglab.run("feedforward", controller=Push(5e3), duration=0.01).trajectory
    at = reglab.run("feedforward", controller=Push(1e3), duration=0.01).trajectory
    assert np.array_equal(beyond.values("state"), at.values("state"))  # the plant got 1e3, the range's top
    assert np.all(beyond["input.u"] == 1e3)  # and that is what is recorded


def test_a_sampled_block_may_be_a_static_gain_and_matches_the_step_response_of_a_lag():
    from reglab.controllers import SampledBlock

    gain = SampledBlock(control.ss(control.tf([2.5], [1.0])), 0.01)  # no states: dt None, still continuous
    assert [gain.step_scalar(u) for u in (1.0, -2.0)] == [2.5, -5.0]
    # A first-order lag 1 / (tau s + 1) under a held unit step: y[k] = 1 - exp(-k h / tau), exactly.
    tau, h = 0.3, 0.01
    lag = SampledBlock(control.ss(control.tf([1.0], [tau, 1.0])), h)
    y = np.array([lag.step_scalar(1.0) for _ in range(50)])
    np.testing.assert_allclose(y, 1.0 - np.exp(-np.arange(50) * h / tau), atol=1e-12)
    with pytest.raises(ReglabError, match="continuous"):
        SampledBlock(control.ss(control.tf([1.0], [1.0, 0.5], 0.1)), 0.01)
