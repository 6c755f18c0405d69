"""Linear against nonlinear: a lab's linearization run beside its MuJoCo model, and where it stops being good.

The thesis (chapter 4) designs every controller from a linearization.  How far from the operating
point may the plant go before that linear model is no longer good enough?  This module answers it
the same way for every MuJoCo lab with an operating point:

* the **scenario** (:class:`ComparisonScenario`, made by :func:`comparison_scenario`, usually named
  ``linear-vs-nonlinear``) starts the MuJoCo model at ``x0 + a d`` (operating point ``x0``,
  deviation direction ``d``, amplitude ``a``) with the input held at the operating point's ``u0``,
  and runs it through the ordinary runner; its controller
  (:class:`reglab.controllers.LinearPrediction`) holds ``u0`` and reports the linearized model's
  free response from the same deviation, ``x0 + expm(A t) a d`` (exact: no integration), as its
  signals ``signal.linear_<state>``.  Both are in the one recording, side by side.
* the **report** gives the *linearization error*
  ``e(a) = max_t |x(t) - x_lin(t)| / max_t |x_lin(t) - x0|`` over the compared states (one unit,
  e.g. angles), at the scenario's amplitude and over a sweep of amplitudes, and the **amplitude
  limit**: the largest ``a`` with ``e(a) <= tolerance`` (interpolated between the sweep's points).
  It is in the metrics, in the run's ``report`` (``error_vs_amplitude`` in ``--json``), and in the
  recording as ``/comparison``.

For small ``a`` the relative error grows like ``a`` (like ``a^2`` for a plant symmetric about its
operating point, as the pendulum is: ``sin`` has no quadratic term), so the limit is where that
power reaches the tolerance; an integrator with its own first-order error (Euler) puts a floor under
``e`` at small amplitudes, which ``small_amplitude_error`` (``e`` at the sweep's smallest amplitude)
shows.

What a lab provides (the pendulum does it in a few lines): an operating point that is an
equilibrium under its ``ctrl`` (the input is held there; ``qpos`` and ``qvel`` entries map one to
one, nq == nv, as for hinges and slides and a plugin's act states), and one scenario made by
:func:`comparison_scenario`.  The scenario class brings everything else: its controller, metrics,
panels (``signal.linear_x`` beside ``state.x``) and recording.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import control
import numpy as np

from reglab.controllers.open_loop import LinearPrediction
from reglab.errors import ReglabError
from reglab.model.lab import Lab
from reglab.model.plant_model import PlantModel
from reglab.model.scenario import Episode, Reference, Scenario
from reglab.model.spec import Line, Metric, Requirement, Spec
from reglab.validation import number

if TYPE_CHECKING:
    from reglab.simulation.trajectory import Trajectory

__all__ = ["ComparisonScenario", "comparison_scenario", "error_sweep", "free_responses", "linearization_error"]


@dataclass(frozen=True)
class ComparisonScenario(Scenario):
    """A linear-vs-nonlinear scenario: the MuJoCo model from ``x0 + amplitude d`` beside its linearization.

    Attributes
    ----------
    operating_point : str
        Where the linearization is taken; an equilibrium under its ``ctrl``.
    direction : mapping
        Initial deviation per unit amplitude, by state name (others: zero).
    amplitude : float
        The deviation of this scenario's run.
    compared : tuple of str
        States the error is measured on (one unit).
    amplitudes : tuple of float
        The sweep for the error-against-amplitude report (positive, increasing).
    tolerance : float
        Relative error still good enough.
    unit : str
        The amplitude's unit.
    """

    operating_point: str = ""
    direction: Mapping[str, float] = field(default_factory=dict)
    amplitude: float = 0.0
    compared: tuple[str, ...] = ()
    amplitudes: tuple[float, ...] = ()
    tolerance: float = 0.1
    unit: str = ""

    def controller(self, lab: Lab) -> LinearPrediction:
        point = lab.operating_point(self.operating_point)
        x0 = _point_state(lab, point)
        return LinearPrediction(
            lab.linearize(self.operating_point),
            x0,
            lab.plant.point_input(point),
            lab.initial_state(self) - x0,
            lab.control_period,
            state_names=lab.states.names,
            state_units=lab.states.units,
        )

    def metric_definitions(self, lab: Lab) -> tuple[Metric, ...]:
        unit = f" {self.unit}" if self.unit else ""
        return (
            Metric(
                "linearization_error",
                "",
                f"max |x - x_lin| / max |x_lin - x0| over {', '.join(self.compared)} at amplitude "
                f"{self.amplitude:g}{unit}",
                _together,
            ),
            Metric(
                "small_amplitude_error",
                "",
                f"the same at the sweep's smallest amplitude, {self.amplitudes[0]:g}{unit}",
                _together,
            ),
            Metric(
                "amplitude_limit",
                self.unit,
                f"largest amplitude with linearization error <= {self.tolerance:g}",
                _together,
            ),
        )

    def metrics(self, lab: Lab, trajectory: Trajectory, episode: Episode) -> dict[str, float]:
        """Its own linearization error, the smallest amplitude's, and the limit (the sweep goes in the report)."""
        nonlinear = trajectory.values("state")
        names = lab.states.names
        if "signal" in trajectory.groups and all(f"linear_{s}" in trajectory.names("signal") for s in names):
            linear = np.column_stack([trajectory[f"signal.linear_{s}"] for s in names])
        else:  # another controller ran the scenario: predict here, from the same start
            _, _, linear_full = free_responses(lab, self, self.amplitude)
            linear = linear_full[: len(trajectory)]
        sweep = error_sweep(lab, self)
        episode.report.update(sweep)
        return {
            "linearization_error": linearization_error(lab, self, nonlinear, linear),
            "small_amplitude_error": float(sweep["errors"][0]),
            "amplitude_limit": float(sweep["amplitude_limit"]),
        }

    def lines(self, lab: Lab) -> list[Line]:
        return []

    def panels(self, lab: Lab) -> list[tuple[str, list[str]]]:
        """The lab's panels with ``signal.linear_x`` beside each ``state.x`` (and not its controller's signals)."""
        out = []
        for title, columns in lab.presentation.panels():
            kept = [c for c in columns if not c.startswith("signal.")]
            extra = [f"signal.linear_{c.partition('.')[2]}" for c in columns if c.startswith("state.")]
            out.append((title, kept + extra))
        return out

    def record_final(self, lab: Lab, rec: Any, trajectory: Trajectory, episode: Episode) -> None:
        """The error-against-amplitude table, to ``/comparison`` of the recording."""
        import rerun as rr

        sweep = episode.report
        unit = f" [{self.unit}]" if self.unit else ""
        lines = [
            f"Linearization at **{self.operating_point}**: relative error max|x - x_lin| / max|x_lin - x0| "
            f"over {self.duration:g} s, tolerance {self.tolerance:g}",
            "",
            f"| amplitude{unit} | error | good enough |",
            "|---|---|---|",
        ]
        for a, e in sweep["error_vs_amplitude"]:
            lines.append(f"| {a:.4g} | {e:.3g} | {'yes' if e <= self.tolerance else 'no'} |")
        lines += ["", f"amplitude limit: {sweep['amplitude_limit']:.4g}{unit}"]
        rec.log("/comparison", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), static=True)


def _together(trajectory: Trajectory, scenario: Scenario) -> float:
    """The comparison's metrics come from one sweep of amplitudes, computed with each other by
    :meth:`ComparisonScenario.metrics`."""
    raise NotImplementedError("a linear-vs-nonlinear scenario computes its metrics together: scenario.metrics(...)")


def _plant(lab: Lab | PlantModel) -> PlantModel:
    return lab.plant if isinstance(lab, Lab) else lab


def comparison_scenario(
    lab: Lab | PlantModel,
    *,
    operating_point: str,
    direction: Mapping[str, float],
    amplitude: float,
    horizon: float,
    compared: Sequence[str],
    amplitudes: Sequence[float],
    tolerance: float = 0.1,
    unit: str = "",
    name: str = "linear-vs-nonlinear",
    description: str | None = None,
) -> ComparisonScenario:
    """A scenario that runs ``lab``'s MuJoCo model beside its linearization at ``operating_point``.

    ``horizon`` is the duration of every run (s); the spec asks the scenario's amplitude to lie within
    the limit and the smallest amplitude's error to be below a tenth of the tolerance.  The other
    arguments are the :class:`ComparisonScenario` attributes.  ``lab`` is the lab's plant model (a task
    makes its scenarios from it) or the lab.
    """
    lab = _plant(lab)
    point = lab.operating_point(operating_point)
    for key in list(direction) + list(compared):
        if key not in lab.states:
            raise ReglabError(f"unknown state {key!r} for lab {lab.lab_name}; use one of {', '.join(lab.states.names)}")
    amplitudes = tuple(float(a) for a in amplitudes)
    if not amplitudes or any(a <= 0 for a in amplitudes) or any(b <= a for a, b in itertools.pairwise(amplitudes)):
        raise ReglabError("amplitudes must be positive and strictly increasing")
    tolerance = number(tolerance, "tolerance", low=0.0, high=1.0, low_open=True, high_open=True)
    x0 = _point_state(lab, point)
    names = lab.states.names
    start = {n: float(x0[i] + amplitude * direction.get(n, 0.0)) for i, n in enumerate(names)}
    spec = Spec(
        (
            Requirement("linearization_error", tolerance, "<=", f"state.{compared[0]}"),
            Requirement("small_amplitude_error", tolerance / 10, "<="),
            Requirement("amplitude_limit", float(amplitude), ">="),
        )
    )
    default = (
        f"start {amplitude:g} {unit} from {operating_point} with the input held, beside the linearized model; "
        "report the linearization error against amplitude"
    ).replace("  ", " ")
    return ComparisonScenario(
        name=name,
        description=description or default,
        duration=float(horizon),
        reference=Reference(tuple(0.0 for _ in lab.references)),
        spec=spec,
        initial_state=start,
        operating_point=operating_point,
        direction=dict(direction),
        amplitude=float(amplitude),
        compared=tuple(compared),
        amplitudes=amplitudes,
        tolerance=float(tolerance),
        unit=unit,
    )


def _point_state(lab: Lab | PlantModel, point: Any) -> np.ndarray:
    """``[qpos, qvel, act]`` of an operating point of a lab whose positions and velocities map one to one."""
    plant = _plant(lab)
    m = plant.model
    if m is None:
        raise ReglabError(f"lab {plant.lab_name} has no MuJoCo model to compare its linearization with")
    if m.nq != m.nv:
        raise ReglabError(
            f"lab {plant.lab_name} has nq = {m.nq} != nv = {m.nv} (ball or free joints): "
            "compare in tangent coordinates instead"
        )
    return plant.point_state(point)


def _one_sample_map(lab: Lab, scenario: ComparisonScenario) -> np.ndarray:
    """``expm(A h)`` of the linearization at the scenario's point, h the control period (zero-order hold)."""
    A = np.asarray(lab.linearize(scenario.operating_point).A)
    n = A.shape[0]
    return np.asarray(control.c2d(control.ss(A, np.zeros((n, 1)), np.eye(n), 0), lab.control_period).A)


# ----------------------------------------------------------------- the runs
def free_responses(
    lab: Lab, scenario: ComparisonScenario, amplitude: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The MuJoCo model's and the linear model's free responses from deviation ``amplitude``.

    Both start at ``x0 + amplitude d`` with the input held at ``u0``, sampled every control period
    for the scenario's duration.

    Returns
    -------
    t, x_nonlinear, x_linear : ndarray
        Times (s) and states ``[qpos, qvel, act]`` (rows per sample).
    """
    (nonlinear,) = _nonlinear_responses(lab, scenario, [amplitude])
    return _linear_response(lab, scenario, amplitude, nonlinear)


def _nonlinear_responses(lab: Lab, scenario: ComparisonScenario, amplitudes: Sequence[float]) -> list[np.ndarray]:
    """The MuJoCo model's free responses, one per amplitude: runs of the closed loop (all of them at once, as
    members) with the input held at the operating point's by an open-loop controller."""
    from reglab.controllers.open_loop import OpenLoop
    from reglab.simulation.connection import connect
    from reglab.simulation.engine import simulate_setups
    from reglab.simulation.run import RunSetup

    point = lab.operating_point(scenario.operating_point)
    x0, u0 = _point_state(lab, point), lab.plant.point_input(point)
    d = np.array([scenario.direction.get(n, 0.0) for n in lab.states.names])
    setups = []
    for amplitude in amplitudes:
        start = x0 + amplitude * d
        free = Scenario(
            name=f"{scenario.name} (free response)",
            description=scenario.description,
            duration=scenario.duration,
            reference=scenario.reference,
            spec=Spec(()),
            initial_state={name: float(v) for name, v in zip(lab.states.names, start, strict=True)},
        )
        hold = OpenLoop(Reference(tuple(float(v) for v in u0)), lab.control_period)
        connection = connect(lab, hold, free)
        episode = Episode(lab, free, seed=0, sample_time=connection.sample_time, duration=free.duration)
        setups.append(RunSetup(lab, lab, free, hold, connection, episode, {}))
    out = []
    for run in simulate_setups(setups):
        if run.error is not None:
            raise run.error
        assert run.trajectory is not None
        out.append(run.trajectory.values("state"))
    return out


def _linear_response(
    lab: Lab, scenario: ComparisonScenario, amplitude: float, nonlinear: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, the nonlinear response and the linear model's, ``x0 + expm(A t) a d`` by powers of the exact
    one-sample map."""
    point = lab.operating_point(scenario.operating_point)
    x0 = _point_state(lab, point)
    d = np.array([scenario.direction.get(n, 0.0) for n in lab.states.names])
    n = nonlinear.shape[0]
    t = np.arange(n) * lab.control_period
    step = _one_sample_map(lab, scenario)
    linear = np.empty_like(nonlinear)
    dx = amplitude * d
    for i in range(n):
        linear[i] = x0 + dx
        dx = step @ dx
    return t, nonlinear, linear


def linearization_error(lab: Lab, scenario: ComparisonScenario, nonlinear: np.ndarray, linear: np.ndarray) -> float:
    """``max_t |x - x_lin| / max_t |x_lin - x0|`` over the compared states (rows are samples)."""
    x0 = _point_state(lab, lab.operating_point(scenario.operating_point))
    index = lab.states.indices(scenario.compared)
    deviation = np.max(np.abs(linear[:, index] - x0[index]))
    if not deviation > 0:
        raise ReglabError(f"the deviation does not move the compared states {', '.join(scenario.compared)}")
    return float(np.max(np.abs(nonlinear[:, index] - linear[:, index])) / deviation)


def error_sweep(lab: Lab, scenario: ComparisonScenario) -> dict[str, Any]:
    """The linearization error at each of the scenario's amplitudes, and the amplitude limit.

    Each point is a MuJoCo run and a linear run over the scenario's horizon.

    Returns
    -------
    dict
        ``error_vs_amplitude`` (``[[a, e], ...]``), ``amplitudes``, ``errors``, ``tolerance``, ``amplitude_limit`` (the
        amplitude where the error reaches the tolerance, interpolated in log-log between the
        bracketing sweep points and refined by two more runs; ``inf`` when even the largest amplitude
        is within it), ``unit``, ``operating_point``.
    """

    def errors_at(amplitudes: Sequence[float]) -> list[float]:
        out = []
        for a, nonlinear in zip(amplitudes, _nonlinear_responses(lab, scenario, amplitudes), strict=True):
            _, _, linear = _linear_response(lab, scenario, a, nonlinear)
            out.append(linearization_error(lab, scenario, nonlinear, linear))
        return out

    amplitudes = list(scenario.amplitudes)
    errors = errors_at(amplitudes)
    tol = scenario.tolerance
    above = [i for i, e in enumerate(errors) if not e <= tol]
    if not above:
        limit = math.inf
    elif above[0] == 0:
        limit = 0.0 if not errors[0] < math.inf else amplitudes[0] * math.sqrt(tol / errors[0])
    else:
        # The error is locally a power of the amplitude (a for an asymmetric nonlinearity, a^2 for a
        # symmetric one), so interpolate log e against log a, and refine the bracket twice (regula falsi).
        lo, hi = amplitudes[above[0] - 1], amplitudes[above[0]]
        e_lo, e_hi = errors[above[0] - 1], errors[above[0]]
        limit = lo
        for iteration in range(3):
            if not (e_lo > 0 and e_hi > e_lo):
                break
            slope = math.log(e_hi / e_lo) / math.log(hi / lo)
            limit = lo * math.exp(math.log(tol / e_lo) / slope)
            if iteration == 2:
                break
            (e_mid,) = errors_at([limit])
            if e_mid <= tol:
                lo, e_lo = limit, e_mid
            else:
                hi, e_hi = limit, e_mid
    return {
        "error_vs_amplitude": [[a, e] for a, e in zip(amplitudes, errors, strict=True)],
        "amplitudes": amplitudes,
        "errors": errors,
        "tolerance": tol,
        "amplitude_limit": limit,
        "unit": scenario.unit,
        "operating_point": scenario.operating_point,
    }
