"""What a closed loop must meet: metrics, requirements on them, and the lines that show each bound.

* :class:`Metric`: a number a lab (or a scenario) computes from a run's trajectory, with its unit and
  what it measures.  A lab declares every metric it computes; a requirement naming any other is an
  error when the lab is defined, not a ``nan FAIL`` after a run.
* :class:`Requirement`: ``metric <= bound`` (or ``>=``), drawn beside the trajectory column it bounds
  (``signal``) by its :class:`Guide`.
* :class:`Spec`: the requirements of one scenario; :meth:`Spec.evaluate` gives one :class:`SpecRow`
  per requirement.  A metric that could not be measured (NaN: a run too short for it) fails its row.
* :class:`Line`: a horizontal line in a recording beside one column, from ``start`` to ``stop`` s.
  The guides of the requirements make them (:meth:`Requirement.lines`); a lab may add lines of its own
  (an actuator's limit, a switching level).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:
    from reglab.model.scenario import Scenario

__all__ = [
    "AfterEachStep",
    "Bound",
    "FinalStretch",
    "Guide",
    "Line",
    "Metric",
    "OvershootLimit",
    "Requirement",
    "SettlingBand",
    "Spec",
    "SpecRow",
    "json_number",
]


def json_number(x: float) -> float | str:
    """Finite floats as they are; inf and NaN as strings (JSON has neither)."""
    x = float(x)
    if math.isfinite(x):
        return x
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")


@dataclass(frozen=True)
class Metric:
    """A number computed from a run: ``name``, ``unit``, what it measures (``description``) and its computation.

    ``compute(trajectory, scenario)`` returns the value (NaN: the run was too short to measure it); a
    task's metrics are the methods it marks with :func:`reglab.metric`.
    """

    name: str
    unit: str
    description: str
    compute: Callable[..., float] | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Line:
    """A horizontal line at ``value`` (the unit of ``signal``) beside the column ``signal``, over ``[start, stop]`` s.

    ``stop = None`` runs to the end of the run; a line is clipped to the run's length.
    """

    name: str
    signal: str
    value: float
    start: float = 0.0
    stop: float | None = None


class Guide(ABC):
    """How a requirement is drawn: the lines it puts beside its signal (see the subclasses)."""

    @abstractmethod
    def lines(self, requirement: Requirement, scenario: Scenario) -> list[Line]:
        """The lines that show ``requirement`` in ``scenario``."""


@dataclass(frozen=True)
class Bound(Guide):
    """The bound itself as a line over the whole run (and its negative with ``symmetric``, for a peak ``|x|``).

    ``also`` names more columns that get the same lines (two torques under one peak bound).
    ``value`` draws another value than the requirement's bound (a bound in percent of a step, drawn
    in the signal's own unit).
    """

    symmetric: bool = True
    also: tuple[str, ...] = ()
    value: float | None = None

    def lines(self, requirement: Requirement, scenario: Scenario) -> list[Line]:
        value = requirement.bound if self.value is None else self.value
        out = []
        for signal in (requirement.signal, *self.also):
            if signal is None:
                continue
            stem = (
                requirement.metric if signal == requirement.signal else f"{requirement.metric}_{signal.split('.')[-1]}"
            )
            if self.symmetric:
                out += [Line(f"{stem}_upper", signal, value), Line(f"{stem}_lower", signal, -value)]
            else:
                out.append(Line(stem, signal, value))
        return out


def _segments(
    scenario: Scenario, reference: int, until: float | None
) -> list[tuple[float, float | None, float, float]]:
    """``(start, stop, previous, target)`` of each step of reference channel ``reference`` (stop None: the end).

    A reference that never steps is one step at t = 0 from zero (a start from rest).
    """
    ref = scenario.reference
    steps = [(t, values[reference]) for t, values in ref.steps] or [(0.0, ref.initial[reference])]
    previous = ref.initial[reference] if ref.steps else 0.0
    out = []
    for k, (t, target) in enumerate(steps):
        stop = steps[k + 1][0] if k + 1 < len(steps) else until
        out.append((t, stop, previous, target))
        previous = target
    return out


@dataclass(frozen=True)
class SettlingBand(Guide):
    """The band ``target +- band |step|`` around each step of a reference, from ``step + bound`` s on.

    ``channels`` pairs each column with the reference channel it follows (default: the requirement's
    signal and reference 0).  Each band ends at the next step, or at ``until`` s.
    """

    band: float = 0.02
    channels: tuple[tuple[str, int], ...] = ()
    until: float | None = None

    def lines(self, requirement: Requirement, scenario: Scenario) -> list[Line]:
        channels = self.channels
        if not channels and requirement.signal is not None:
            channels = ((requirement.signal, 0),)
        out = []
        for signal, reference in channels:
            column = signal.split(".")[-1]
            for k, (t, stop, previous, target) in enumerate(_segments(scenario, reference, self.until)):
                start = t + requirement.bound
                if stop is not None and start >= stop:
                    continue
                half = self.band * abs(target - previous)
                stem = f"{requirement.metric}_{column}_{k + 1}"
                out += [
                    Line(f"{stem}_upper", signal, target + half, start, stop),
                    Line(f"{stem}_lower", signal, target - half, start, stop),
                ]
        return out


@dataclass(frozen=True)
class OvershootLimit(Guide):
    """The largest value an overshoot bound in percent allows, ``target + bound/100 (target - previous)``.

    Drawn from each step of reference channel ``reference`` to the next (or to ``until`` s).
    """

    reference: int = 0
    until: float | None = None

    def lines(self, requirement: Requirement, scenario: Scenario) -> list[Line]:
        if requirement.signal is None:
            return []
        return [
            Line(
                f"{requirement.metric}_{k + 1}",
                requirement.signal,
                target + requirement.bound / 100 * (target - previous),
                t,
                stop,
            )
            for k, (t, stop, previous, target) in enumerate(_segments(scenario, self.reference, self.until))
        ]


@dataclass(frozen=True)
class AfterEachStep(Guide):
    """A line at ``value`` from each reference change (and t = 0) plus the bound, until the next change."""

    value: float

    def lines(self, requirement: Requirement, scenario: Scenario) -> list[Line]:
        if requirement.signal is None:
            return []
        times = [0.0, *scenario.reference.step_times()]
        out = []
        for k, t in enumerate(times):
            stop = times[k + 1] if k + 1 < len(times) else None
            start = t + requirement.bound
            if stop is None or start < stop:
                out.append(Line(f"{requirement.metric}_{k + 1}", requirement.signal, self.value, start, stop))
        return out


@dataclass(frozen=True)
class FinalStretch(Guide):
    """The band ``+- value`` over the run's last ``bound`` seconds (for "the last T s inside the band")."""

    value: float

    def lines(self, requirement: Requirement, scenario: Scenario) -> list[Line]:
        if requirement.signal is None:
            return []
        start = max(scenario.duration - requirement.bound, 0.0)
        return [
            Line(f"{requirement.metric}_band_upper", requirement.signal, self.value, start),
            Line(f"{requirement.metric}_band_lower", requirement.signal, -self.value, start),
        ]


@dataclass(frozen=True)
class Requirement:
    """One row of a spec: ``metric <= bound`` (or ``>=``).

    ``signal`` names the trajectory column the bound is drawn beside in a recording (for example
    ``"input.torque"``), or None; ``guide`` says how (None: not drawn).  The unit and the
    description are the metric's (:class:`Metric`), looked up when the spec is evaluated.
    """

    metric: str
    bound: float
    sense: Literal["<=", ">="] = "<="
    signal: str | None = None
    guide: Guide | None = None

    def __post_init__(self) -> None:
        if self.sense not in ("<=", ">="):
            raise ValueError(f"sense must be '<=' or '>='; got {self.sense!r}")
        if not math.isfinite(self.bound):
            raise ValueError(f"requirement {self.metric}: the bound must be finite; got {self.bound}")

    def passes(self, value: float) -> bool:
        """Whether ``value`` meets the bound (NaN, a metric that could not be measured, never does)."""
        if value is None or math.isnan(value):
            return False
        return bool(value <= self.bound) if self.sense == "<=" else bool(value >= self.bound)

    def lines(self, scenario: Scenario) -> list[Line]:
        """The lines that draw this requirement beside its signal in ``scenario``."""
        return [] if self.guide is None else self.guide.lines(self, scenario)


@dataclass(frozen=True)
class SpecRow:
    """One evaluated requirement."""

    name: str
    value: float
    bound: float
    sense: str
    unit: str
    passed: bool
    description: str = ""
    #: Why the metric has no value, when it has none (NaN): what the run or the controller lacks.
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "value": json_number(self.value),
            "bound": json_number(self.bound),
            "sense": self.sense,
            "unit": self.unit,
            "passed": self.passed,
            "description": self.description,
            "note": self.note,
        }


@dataclass(frozen=True)
class Spec:
    """Named requirements a closed loop must meet."""

    requirements: tuple[Requirement, ...] = field(default_factory=tuple)

    def __iter__(self):
        return iter(self.requirements)

    def metric_names(self) -> list[str]:
        return [r.metric for r in self.requirements]

    def evaluate(
        self, metrics: Mapping[str, float], definitions: Sequence[Metric], columns: Collection[str] = ()
    ) -> list[SpecRow]:
        """One row per requirement: the metric's value, its bound and whether it passes.

        ``columns`` are the run's trajectory columns: a metric that could not be measured says whether
        the run lacked the column its requirement reads (a controller without ``state_estimate``).
        """
        by_name = {m.name: m for m in definitions}
        rows = []
        for req in self.requirements:
            value = float(metrics.get(req.metric, math.nan))
            metric = by_name[req.metric]
            note = ""
            if math.isnan(value):
                note = _missing(req.signal, columns)
            rows.append(
                SpecRow(
                    req.metric, value, req.bound, req.sense, metric.unit, req.passes(value), metric.description, note
                )
            )
        return rows


def _missing(signal: str | None, columns: Collection[str]) -> str:
    """Why a requirement's metric has no value."""
    if signal is not None and columns and signal not in columns:
        group, _, name = signal.partition(".")
        if group == "estimate":
            return "not measured: it needs the controller's state_estimate, which this controller does not set"
        if group == "signal":
            return f"not measured: it needs the controller's signal {name!r}, which this controller does not report"
    return "not measured: the run is too short for it (or it is undefined for this run)"
