"""Per-run state lives in the run (an Episode), not on the lab; the dm_env environments share the runner's pieces."""

from __future__ import annotations

import numpy as np
import pytest

import reglab
from reglab.simulation.env import make_environment

# Labs whose runs carry state between blocks (derived signals, the comparison's sweep).
STATEFUL = [
    ("belt_drive", "spin-up"),
    ("two_masses", "push"),
    ("feedforward", "feedforward"),
    ("furuta", "swingup"),
    ("pendulum", "linear-vs-nonlinear"),
]


@pytest.mark.parametrize(("name", "scenario"), STATEFUL)
def test_one_lab_runs_again_and_between_other_runs_exactly_as_a_fresh_one(name, scenario):
    fresh = reglab.run(name, scenario, seed=1)
    lab = reglab.load_lab(name)
    first = reglab.run(lab, scenario, seed=1)
    for other in lab.scenarios:  # everything else the lab can do, in between
        reglab.run(lab, other, seed=3, duration=min(lab.scenarios[other].duration, 2.0))
    again = reglab.run(lab, scenario, seed=1)
    for result in (first, again):
        for group in result.trajectory.groups:
            assert np.array_equal(result.trajectory.values(group), fresh.trajectory.values(group)), group
        assert result.metrics == fresh.metrics and result.report.keys() == fresh.report.keys()


def test_a_short_run_reports_its_own_sweep_and_the_next_full_run_is_unaffected():
    lab = reglab.load_lab("tanks")
    short = reglab.run(lab, "linear-vs-nonlinear", duration=50.0)
    full = reglab.run(lab, "linear-vs-nonlinear")
    assert full.metrics == reglab.run("tanks", "linear-vs-nonlinear").metrics
    assert (
        short.report["amplitude_limit"] == full.report["amplitude_limit"]
    )  # the sweep is the scenario's, not the run's


def _drive(env, controller, scenario):
    """Run ``controller`` through ``env`` for one episode; the observations, inputs and rewards."""
    controller.reset()
    timestep = env.reset()
    names = list(env.observation_spec())
    ys, us, rewards = [], [], []
    i = 0
    while True:
        y = np.array([timestep.observation[n][0] for n in names])
        ys.append(y)
        if timestep.last():
            break
        t = i * env.control_timestep
        u = np.atleast_1d(np.asarray(controller.step(t, y, scenario.reference.sample(np.array([t]))[0]), dtype=float))
        us.append(u)
        timestep = env.step(u)
        rewards.append(timestep.reward)
        i += 1
    return np.array(ys), np.array(us), rewards


@pytest.mark.parametrize(("name", "scenario_name"), [("pendulum", "balance"), ("dc_motor", "step"), ("tanks", "far")])
def test_the_environments_first_episode_is_the_runners_run(name, scenario_name):
    # The same seed draws the same noise, the disturbance schedule is the same (the DC motor's load), and the
    # episode ends after the same number of samples: the closed loop through dm_env is the runner's, sample
    # for sample.
    result = reglab.run(name, scenario_name, seed=4)
    lab = reglab.load_lab(name)
    scenario = lab.scenario(scenario_name)
    env = make_environment(lab, scenario_name, seed=4)
    ys, us, rewards = _drive(env, lab.task.default_controller(scenario), scenario)
    traj = result.trajectory
    assert len(ys) == len(traj)
    assert np.array_equal(ys, traj.values("output"))
    assert np.allclose(np.clip(us, *lab.input_limits), traj.values("input")[:-1], rtol=0, atol=0)
    assert len(rewards) == len(traj) - 1 and max(rewards) <= 0
    # A second episode draws fresh noise, from (seed, 1).
    second = env.reset().observation
    first = traj.values("output")[0]
    assert any(second[n][0] != first[j] for j, n in enumerate(lab.outputs.names)) or not lab.outputs[0].noise_width


def test_a_wrong_action_says_what_shape_is_expected():
    env = make_environment("tanks")
    env.reset()
    with pytest.raises(
        reglab.ReglabError, match=r"the action must have shape \(2,\) \(the inputs u1, u2\); got \(3,\)"
    ):
        env.step(np.zeros(3))
