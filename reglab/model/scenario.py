"""Scenarios and episodes: what a run does, and the state of one run while it happens.

A :class:`Scenario` says what a run is: its initial state, reference, duration, disturbances and the
spec it must meet.  It also owns the run's behaviour, in methods a scenario class may override
(dm_control's ``Task`` is the model): which controller runs it by default, which metrics it computes
and how, how its spec is drawn, what the recording adds at the end.  By default each asks the lab;
the linear-vs-nonlinear comparison (:mod:`reglab.model.linearity`) overrides them, and a lab whose
scenarios need typed settings of their own (integral action on or off, an open-loop input) subclasses
:class:`Scenario` with fields for them.

An :class:`Episode` is one run of a scenario (Drake's ``Context``, dm_control's episode): the seed
and the noise it draws, the control samples, the disturbance schedule, and what the run found (its
``report``).  Nothing of a run is kept on the lab or the scenario, so one lab can run many scenarios
and seeds, in any order, with the same results.  The runner and the dm_env environments
(:mod:`reglab.simulation.env`) both use it, so they share the noise and truncation code.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from reglab.errors import ReglabError
from reglab.model.spec import Line, Metric, Spec

if TYPE_CHECKING:
    from reglab.model.lab import Lab
    from reglab.simulation.trajectory import Trajectory

__all__ = ["Disturbance", "Episode", "OpenLoopScenario", "Reference", "Scenario"]


@dataclass(frozen=True)
class Reference:
    """A piecewise-constant reference: ``initial`` until the first step, then each step's value.

    ``steps`` is a sequence of ``(time in s, values)`` in increasing time.
    """

    initial: tuple[float, ...]
    steps: tuple[tuple[float, tuple[float, ...]], ...] = ()

    def __post_init__(self) -> None:
        times = [t for t, _ in self.steps]
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ReglabError("reference steps must be in strictly increasing time")
        for _, values in self.steps:
            if len(values) != len(self.initial):
                raise ReglabError("every reference step must have as many values as the initial reference")

    def sample(self, t: np.ndarray) -> np.ndarray:
        """The reference at times ``t`` (s): an array of shape ``(len(t), n_references)``."""
        t = np.asarray(t, dtype=float)
        out = np.tile(np.asarray(self.initial, dtype=float), (t.size, 1))
        for time, values in self.steps:
            out[t >= time - 1e-12] = values
        return out

    def step_times(self) -> list[float]:
        return [t for t, _ in self.steps]


@dataclass(frozen=True)
class Disturbance:
    """A generalized force ``value`` on ``joint`` from ``start`` to ``stop`` s (N m on a hinge, N on a slide).

    On a plant without joints (an LTI plant) ``joint`` names the input the value is added to.  It takes
    effect at the first control sample at or after ``start`` and ends at the first at or after ``stop``.
    """

    name: str
    joint: str
    value: float
    start: float
    stop: float = math.inf


@dataclass(frozen=True)
class Scenario:
    """A run's set-up and behaviour: initial state, reference, duration, disturbances, its spec.

    ``initial_state`` maps state names to values; states not named start at the lab's default (its
    first operating point).  The methods below are what the runner and the recorder call; each asks
    the lab by default, and a subclass overrides them to bring behaviour of its own.
    """

    name: str
    description: str
    duration: float
    reference: Reference
    spec: Spec
    initial_state: Mapping[str, float] = field(default_factory=dict)
    disturbances: tuple[Disturbance, ...] = ()

    # -------------------------------------------------------------- behaviour
    def controller(self, lab: Lab) -> Any:
        """The controller that runs this scenario when none is given."""
        return lab.task.default_controller(self)

    def metric_definitions(self, lab: Lab) -> tuple[Metric, ...]:
        """Every metric the scenario's runs are judged on, each with its computation."""
        return lab.task.metric_definitions()

    def metrics(self, lab: Lab, trajectory: Trajectory, episode: Episode) -> dict[str, float]:
        """The metrics of one run (NaN for one the run was too short to measure)."""
        return {m.name: float(m.compute(trajectory, self)) for m in self.metric_definitions(lab)}  # type: ignore[misc]

    def lines(self, lab: Lab) -> list[Line]:
        """The lines a recording draws: each requirement's guide, then the lab's own lines."""
        out = [line for requirement in self.spec for line in requirement.lines(self)]
        return out + list(lab.presentation.lines(self))

    def panels(self, lab: Lab) -> list[tuple[str, list[str]]]:
        """The recording's time-series panels: ``(title, [column, ...])``."""
        return lab.presentation.panels()

    def record_final(self, lab: Lab, rec: Any, trajectory: Trajectory, episode: Episode) -> None:
        """Log what the recording shows once, at the end (targets, paths, frequency responses)."""
        lab.presentation.record_final(rec, trajectory, self)


@dataclass(frozen=True)
class OpenLoopScenario(Scenario):
    """A scenario that drives the plant with a schedule of inputs, no feedback (a model illustration).

    ``inputs`` is a :class:`Reference` of input values (one per lab input); its controller is
    :class:`reglab.controllers.OpenLoop` at the lab's control period.
    """

    inputs: Reference = field(default_factory=lambda: Reference(()))

    def controller(self, lab: Lab) -> Any:
        from reglab.controllers.open_loop import OpenLoop

        return OpenLoop(self.inputs, lab.control_period)


class Episode:
    """One run of a scenario on a lab: seed, noise, samples, disturbance schedule, and the run's report.

    Parameters
    ----------
    lab, scenario : Lab, Scenario
        What runs.
    seed : int or sequence of int
        Seeds ``numpy.random.default_rng``, from which the measurement noise of every sample is drawn
        at once (so a seed fixes a run bit for bit, whatever the controller does).
    sample_time : float
        The control sample time, s.
    duration : float
        Seconds to run; the run has ``floor(duration / sample_time) + 1`` samples, the first at t = 0.
    """

    def __init__(self, lab: Lab, scenario: Scenario, *, seed: int | Sequence[int], sample_time: float, duration: float):
        self.lab, self.scenario, self.seed = lab, scenario, seed
        self.sample_time, self.duration = float(sample_time), float(duration)
        self.n_samples = math.floor(self.duration / self.sample_time + 1e-9) + 1
        self.times = np.arange(self.n_samples) * self.sample_time
        self.noise = lab.plant.measurement_noise(np.random.default_rng(seed), self.n_samples)
        #: What the run found beyond its metrics (a scenario's own results), reported with them.
        self.report: dict[str, Any] = {}

    def references(self) -> np.ndarray:
        """The reference at every sample, shape ``(n_samples, n_references)``."""
        return self.scenario.reference.sample(self.times)

    def initial_state(self) -> np.ndarray:
        """The plant's state at t = 0 (``[qpos, qvel, act]``, or an LTI plant's x)."""
        return self.lab.task.initial_state(self.scenario)

    def initial_control(self) -> np.ndarray:
        """The input before the first sample (it also fills the delay buffers of delayed actuators)."""
        return self.lab.task.initial_control(self.scenario)
