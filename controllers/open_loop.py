"""Controllers that do not feed back: an input schedule, and a linear model's prediction beside the plant."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Self

import control
import numpy as np
from reglab.controllers.base import ControllerBase

from reglab.errors import ReglabError

if TYPE_CHECKING:
    from reglab.model.lab import Lab
    from reglab.model.scenario import Reference, Scenario

__all__ = ["LinearPrediction", "OpenLoop"]


class OpenLoop(ControllerBase):
    """Inputs from a schedule, no feedback: ``schedule`` is a :class:`reglab.Reference` of input values.

    ``step`` returns the schedule's value at ``t`` (piecewise constant: the initial value until its
    first step, and so on).  ``sample_time`` is the controller's period in s.
    """

    sample_time: float

    def __init__(self, schedule: Reference, sample_time: float):
        self.schedule = schedule
        self.sample_time = float(sample_time)
        self._times = [t for t, _ in schedule.steps]
        self._values = [np.asarray(schedule.initial, dtype=float)] + [
            np.asarray(v, dtype=float) for _, v in schedule.steps
        ]
        self.reset()

    @classmethod
    def for_lab(cls, lab: Lab, scenario: Scenario) -> Self:
        """The scenario's own schedule when it has one, else the operating point's input, held."""
        from reglab.model.scenario import Reference

        own = scenario.controller(lab)
        if isinstance(own, cls):
            return own
        u0 = tuple(float(v) for v in lab.initial_control(scenario))
        return cls(Reference(u0), lab.control_period)

    def reset(self) -> None:
        self._next = 0

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> np.ndarray:
        # Samples come in increasing time: walk the schedule instead of searching it.
        while self._next < len(self._times) and t >= self._times[self._next] - 1e-12:
            self._next += 1
        return self._values[self._next]

    @property
    def design(self) -> dict[str, Any]:
        return {
            "schedule": {
                "initial": list(self.schedule.initial),
                "times": [t for t, _ in self.schedule.steps],
                "values": [list(v) for _, v in self.schedule.steps],
            }
        }


class LinearPrediction(ControllerBase):
    """Holds an input ``u0`` and reports a linear model's free response from a deviation, beside the plant.

    It does not feed back (``step`` returns ``u0`` whatever it measures); its signals
    ``linear_<state>`` are ``x0 + expm(A t) dx0``, the response of ``dx/dt = A dx`` from ``dx0``,
    exact at the samples (powers of the one-sample map), so a recording shows the linearization
    beside the plant's states.

    Parameters
    ----------
    plant : control.StateSpace
        The continuous linear model in deviations from ``x0`` (its states are the plant's).
    x0, u0 : array_like
        The operating point: state and input.
    dx0 : array_like
        The initial deviation.
    sample_time : float
        s.
    state_names, state_units : sequence of str
        The states, for the signals' names (``linear_<name>``) and units.
    """

    sample_time: float

    def __init__(
        self,
        plant: control.StateSpace,
        x0: Any,
        u0: Any,
        dx0: Any,
        sample_time: float,
        *,
        state_names: Sequence[str],
        state_units: Sequence[str] = (),
    ):
        if not isinstance(plant, control.StateSpace) or plant.isdtime():
            raise ReglabError("LinearPrediction needs a continuous control.StateSpace")
        self.plant = plant
        self.x0, self.u0 = np.asarray(x0, dtype=float).copy(), np.asarray(u0, dtype=float).copy()
        self.dx0 = np.asarray(dx0, dtype=float).copy()
        n = plant.nstates
        if self.x0.shape != (n,) or self.dx0.shape != (n,) or len(state_names) != n:
            raise ReglabError(f"LinearPrediction needs x0, dx0 and state_names of {n} entries (one per state)")
        self.sample_time = float(sample_time)
        self._step = np.asarray(control.c2d(control.ss(plant.A, np.zeros((n, 1)), np.eye(n), 0), self.sample_time).A)
        self.signal_names = tuple(f"linear_{s}" for s in state_names)
        units = list(state_units) or [""] * n
        self.signal_units = {f"linear_{s}": u for s, u in zip(state_names, units, strict=True)}
        self.reset()

    def reset(self) -> None:
        self._dx = self.dx0.copy()
        self._report = self.x0 + self._dx

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> np.ndarray:
        self._report = self.x0 + self._dx
        self._dx = self._step @ self._dx
        return self.u0

    def signals(self) -> np.ndarray:
        """The linear model's state at the latest sample, in the plant's state order."""
        return self._report

    @property
    def design(self) -> dict[str, Any]:
        return {
            "A": np.asarray(self.plant.A),
            "B": np.asarray(self.plant.B),
            "x0": self.x0,
            "u0": self.u0,
            "initial_deviation": self.dx0,
        }
