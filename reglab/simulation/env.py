"""Every lab as a dm_env environment, for code that expects that interface (reinforcement learning, other tooling).

The task is the lab's scenario, run by the closed loop that runs :func:`reglab.run`
(:class:`reglab.simulation.loop.ClosedLoop`), with the agent in the controller's place: the episode's
seeded noise, its disturbance schedule and its number of samples (:class:`reglab.Episode`), the lab's
plant stepped at the lab's control period.  The observation is the measured outputs (with the
episode's noise), the action is the inputs (clipped to the actuators' ranges; deviation inputs get
their operating value added), the reward is the negated stage cost of the lab
(:meth:`reglab.Lab.stage_cost`) at the step's end, of the input the plant applied.  The first episode
of an environment made with ``seed`` draws exactly the noise of ``reglab.run(..., seed=seed)``; later
episodes draw fresh noise from ``(seed, episode number)``.  A MuJoCo lab's environment has
``env.physics`` (the lab's dm_control Physics, named access included, on the plant's own data, current
after every step).

    env = make_environment("pendulum", seed=0)
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(policy(timestep.observation))
"""

from __future__ import annotations

import collections
from collections.abc import Mapping
from typing import Any

import dm_env
import numpy as np
from dm_env import specs

import reglab.model.physics  # noqa: F401  (chooses dm_control's render backend before dm_control loads)
from reglab.errors import ReglabError
from reglab.model.lab import Lab
from reglab.model.registry import LabLike
from reglab.model.scenario import Episode, Scenario
from reglab.simulation.connection import Connection, sample_steps

__all__ = ["LabEnvironment", "make_environment"]


class _Agent:
    """The agent in the controller's place: each sample's input is the action the environment was given."""

    def __init__(self) -> None:
        self.action = np.zeros(0)

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> np.ndarray:
        return self.action


class LabEnvironment(dm_env.Environment):
    """A lab's scenario as a dm_env environment (see the module docstring)."""

    def __init__(self, lab: Lab, scenario: Scenario, *, seed: int = 0):
        from reglab.simulation.engine import output_map
        from reglab.simulation.plants import LtiPlants, MujocoSingle

        self.lab, self.scenario, self.seed = lab, scenario, seed
        self.control_timestep, self._nstep = sample_steps(lab, lab.control_period, "the lab's control_period")
        self.physics: Any = None
        self._outputs = output_map(lab)
        if lab.model is not None:
            self.physics = lab.physics()
            self.plant: Any = MujocoSingle(
                self.physics.model.ptr,
                self._outputs,
                ctrl_index=lab.plant.input_order(),
                data=self.physics.data.ptr,
                current=True,
            )
        else:
            self.plant = LtiPlants([lab.plant.system], lab.plant.plant_timestep(), lab.inputs.names, lab.input_limits)  # type: ignore[attr-defined]
        self._low, self._high = lab.input_limits
        self._agent = _Agent()
        self._connection = Connection(
            self._agent, self.control_timestep, self._nstep, None, None, None, len(lab.inputs), False
        )
        self._episodes = 0
        self._sample = 0
        self._loop: Any = None

    def _observation(self) -> collections.OrderedDict[str, np.ndarray]:
        y = self._loop.Y[0, self._sample]
        return collections.OrderedDict((o.name, np.array([v])) for o, v in zip(self.lab.outputs, y, strict=True))

    def reset(self) -> dm_env.TimeStep:
        from reglab.simulation.loop import ClosedLoop, EachMember, MemberRun

        seed = self.seed if self._episodes == 0 else [self.seed, self._episodes]
        self._episodes += 1
        episode = Episode(
            self.lab, self.scenario, seed=seed, sample_time=self.control_timestep, duration=self.scenario.duration
        )
        run = MemberRun(self.lab, self._connection, episode)
        self._loop = ClosedLoop([run], self.plant, EachMember([self._agent]), self._outputs, check_ranges=False)
        self._loop.start()
        self._sample = 0
        self._loop.sample(0)
        return dm_env.restart(self._observation())

    def step(self, action: Any) -> dm_env.TimeStep:
        loop = self._loop
        if loop is None or self._sample >= loop.n - 1:
            return self.reset()
        n = len(self.lab.inputs)
        expected = f"shape ({n},) (the inputs {', '.join(self.lab.inputs.names)})"
        try:
            u = np.asarray(action, dtype=float)
        except (TypeError, ValueError):
            raise ReglabError(f"the action must be numbers of {expected}; got {action!r:.60}") from None
        if u.size != n or u.ndim > 1:
            raise ReglabError(f"the action must have {expected}; got {u.shape}")
        if np.isnan(u).any():
            # +-inf is clipped to the actuator's range below, like any value beyond it; NaN has no place there.
            bad = self.lab.inputs.names[int(np.flatnonzero(np.isnan(u.reshape(n)))[0])]
            raise ReglabError(f"the action for input {bad} is NaN; give a number (beyond the range is clipped)")
        self._agent.action = np.clip(u.reshape(n), self._low, self._high)
        if not np.isfinite(self._agent.action).all():
            bad = self.lab.inputs.names[int(np.flatnonzero(~np.isfinite(self._agent.action))[0])]
            raise ReglabError(f"the action for input {bad} is infinite and its range unlimited; give a finite number")
        i = self._sample
        loop.act(i)
        loop.hold(i)
        if loop.stopped:
            raise loop.runs[0].error
        self._sample = i + 1
        loop.sample(self._sample)
        observation = self._observation()
        state = loop.X[0, self._sample].copy()
        reward = -self.lab.task.stage_cost(state, loop.U[0, i], loop.R[0, self._sample])
        if self._sample >= loop.n - 1:
            return dm_env.truncation(reward, observation)
        return dm_env.transition(reward, observation)

    def observation_spec(self) -> collections.OrderedDict[str, specs.Array]:
        return collections.OrderedDict((o.name, specs.Array((1,), np.float64, name=o.name)) for o in self.lab.outputs)

    def action_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((len(self._low),), np.float64, self._low, self._high, name="inputs")


def make_environment(
    lab: LabLike,
    scenario: str | None = None,
    *,
    params: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    seed: int = 0,
) -> LabEnvironment:
    """A dm_env environment for ``lab``'s ``scenario`` (the default one when None), stepping at the control period."""
    from reglab.model.registry import as_lab

    lab_obj = as_lab(lab, params, overrides)
    return LabEnvironment(lab_obj, lab_obj.scenario(scenario), seed=seed)
