"""A lab as a dm_env environment: one episode driven through the dm_env interface."""

from __future__ import annotations

import dm_env
import numpy as np
import pytest

import reglab
from reglab.simulation.env import make_environment


def test_one_episode_balances_through_dm_env():
    lab = reglab.load_lab("pendulum", "thesis")
    scenario = lab.scenario("balance")
    env = make_environment(lab, "balance", seed=0)
    policy = lab.task.default_controller(scenario)
    policy.reset()
    spec = env.action_spec()
    assert spec.shape == (1,) and spec.minimum[0] == -20 and spec.maximum[0] == 20
    timestep = env.reset()
    assert timestep.step_type == dm_env.StepType.FIRST
    assert set(timestep.observation) == {"theta"}
    steps, rewards, t = 0, [], 0.0
    while not timestep.last():
        r = scenario.reference.sample(np.array([t]))[0]
        action = policy.step(t, timestep.observation["theta"], r)
        timestep = env.step(action)
        rewards.append(timestep.reward)
        steps += 1
        t = env.physics.data.time
    # The episode lasts the scenario's duration at the control period.
    assert steps == round(scenario.duration / lab.control_period)
    assert env.physics.angle() == pytest.approx(0.2, abs=4e-3)
    # The reward is the negated stage cost: it never exceeds zero and it shrinks as the loop settles.
    assert max(rewards) <= 0
    assert np.mean(rewards[-100:]) > np.mean(rewards[:50])


def test_observation_noise_is_seeded():
    first = [make_environment("pendulum", seed=s).reset().observation["theta"][0] for s in (1, 1, 2)]
    assert first[0] == first[1] != first[2]
    assert abs(first[0] - 0.1) <= 0.0025  # initial tilt, noise within half the width


def test_plugin_lab_observes_its_act_states():
    # The tanks measure x1, x2, which are the plugin's act entries (no sensor): the observation is them plus noise.
    env = make_environment("tanks", seed=3)
    timestep = env.reset()
    for _ in range(20):
        timestep = env.step(np.array([3.0, 3.0]))
    levels = env.physics.levels()
    width = reglab.load_lab("tanks").params.noise_width
    for j, name in enumerate(("x1", "x2")):
        assert abs(timestep.observation[name][0] - levels[j]) <= width / 2
    assert levels[0] > 0.1  # the pumps filled the tanks
