"""Lab 2: feedforward from the reference signal (thesis 3.3), on a python-control LTI plant.

* :class:`FeedforwardParameters`: ``plant_gain`` (which makes the model G
  wrong on purpose), the noise and the input limit; the PID's gains, the
  reference model's ``wm`` and ``zeta_m``, the sample time and the step.
* ``FeedforwardPlant``: no MuJoCo model; the thesis's G in observable canonical
  form (output y = x1), stepped exactly between samples
  (:class:`reglab.simulation.plants.LtiPlants`), with Gm r and Gm r - y as
  derived signals.
* ``FeedforwardTask``: the blocks F, Gm and Ff = Gm / G, each in observable
  canonical form; the scenarios ``feedforward`` (u = F (Gm r - y) + Ff r) and
  ``pid`` (u = F (r - y)), a :class:`FeedforwardScenario` each, their specs
  and metrics on the true output; the default controller,
  :class:`reglab.controllers.ReferenceFeedforward`.
* ``FeedforwardPresentation`` and :class:`FeedforwardLab`, the lab ``feedforward``.
* :func:`naive_feedforward` (its table: ``python -m reglab.labs.feedforward``):
  Ff r for a unit step computed by differentiating the reference, beside the
  exact state-space realization.

The blocks and why they work, the scenarios' specs, figs 3.4-3.5 against what
the lab measures, and where the thesis differs: docs/labs/feedforward.md.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, cast

import control
import numpy as np
from reglab.analysis import observable_canonical_form, steady_state_error, step_info
from reglab.controllers import ReferenceFeedforward, SampledBlock
from reglab.labs import THESIS_PAGE_SECTIONS

from reglab.errors import ReglabError
from reglab.model.lab import Lab
from reglab.model.lti_plant import LtiPlantModel
from reglab.model.parameters import Parameters, quantity
from reglab.model.ports import InputPort, Port, ReferencePort, StatePort
from reglab.model.presentation import Presentation
from reglab.model.scenario import Episode, Reference, Scenario
from reglab.model.spec import Bound, OvershootLimit, Requirement, SettlingBand, Spec
from reglab.model.task import Task, Tuning, Variations, metric
from reglab.simulation.trajectory import Trajectory
from reglab.validation import number

__all__ = [
    "FeedforwardLab",
    "FeedforwardParameters",
    "FeedforwardScenario",
    "NaiveFeedforward",
    "naive_feedforward",
]

#: When the reference steps, s (a sample time for every control period that divides it).
STEP_TIME = 0.5
#: Coefficients of G = (10 s + 20) / (s^3 + 5 s^2 + 14 s + 24), descending powers of s.
PLANT_NUM = (10.0, 20.0)
PLANT_DEN = (1.0, 5.0, 14.0, 24.0)


def _pid_polynomials(kp: float, ki: float, kd: float, tf: float) -> tuple[list[float], list[float]]:
    """``kp + ki / s + kd s / (tf s + 1)`` as one fraction ``num / den`` (descending powers of s)."""
    return [kp * tf + kd, kp + ki * tf, ki], [tf, 1.0, 0.0]


@dataclass(frozen=True)
class FeedforwardParameters(Parameters):
    """The thesis's blocks (docs/labs/feedforward.md); ``plant_gain`` makes the model G wrong on purpose."""

    plant_gain: float = quantity(
        1.0,
        "",
        "true plant gain relative to the model G that Ff is designed from (1: a perfect model)",
        group="plant",
        low=0.01,
        high=100.0,
    )
    noise_width: float = quantity(
        0.0, "", "measurement noise on y, uniform in [-w/2, w/2]", group="plant", low=0.0, high=10.0
    )
    input_limit: float = quantity(1e3, "", "plant input range +-input_limit", group="plant", low=1e-3, high=1e9)
    kp: float = quantity(
        1.51, "", "PID proportional gain (F = kp + ki/s + kd s/(tf s + 1))", group="controller", low=0.0, high=1e4
    )
    ki: float = quantity(5.33, "1/s", "PID integral gain", group="controller", low=0.0, high=1e4)
    kd: float = quantity(0.56, "s", "PID derivative gain", group="controller", low=0.0, high=1e4)
    tf: float = quantity(0.1, "s", "PID derivative filter time constant", group="controller", low=1e-4, high=10.0)
    wm: float = quantity(10.0, "rad/s", "reference model Gm: natural frequency", group="controller", low=0.01, high=1e3)
    zeta_m: float = quantity(1.0, "", "reference model Gm: damping ratio", group="controller", low=0.05, high=10.0)
    control_period: float = quantity(1e-3, "s", "controller sample time", group="controller", low=1e-5, high=0.05)
    step: float = quantity(1.0, "", "size of the reference step at t = 0.5 s", group="scenario", low=-1e3, high=1e3)

    def check(self) -> None:
        if self.step == 0:
            raise ReglabError("parameter step = 0 is not accepted; use a nonzero step size in [-1000, 1000]")


@dataclass(frozen=True)
class FeedforwardScenario(Scenario):
    """A step of the reference; ``feedforward`` says whether Gm and Ff run (or the PID alone)."""

    feedforward: bool = True


class FeedforwardPlant(LtiPlantModel[FeedforwardParameters]):
    """The thesis's third-order plant G (its gain the rig's, plant_gain) in observable canonical form."""

    def make_system(self) -> control.StateSpace:
        k = self.params.plant_gain
        G = observable_canonical_form([k * c for c in PLANT_NUM], list(PLANT_DEN))
        return control.ss(G.A, G.B, G.C, G.D, states=["x1", "x2", "x3"], inputs=["u"], outputs=["y"])

    # ------------------------------------------------------------------ ports
    def make_states(self) -> Sequence[StatePort]:
        return (
            StatePort("x1", "", "observable canonical state 1 (= the output y)", -1e6, 1e6),
            StatePort("x2", "", "observable canonical state 2", -1e6, 1e6),
            StatePort("x3", "", "observable canonical state 3", -1e6, 1e6),
        )

    def make_inputs(self) -> Sequence[InputPort]:
        return (InputPort("u", "", "plant input (controller output)"),)

    def make_references(self) -> Sequence[ReferencePort]:
        return (ReferencePort("r", "", "reference"),)

    def derived_signals(self) -> Sequence[Port]:
        return (
            Port("model_output", "", "Gm r: the response the reference model asks for"),
            Port("model_error", "", "Gm r - y, on the true (noise-free) output"),
        )

    def derived_computation(self, episode: Episode) -> Callable[[Trajectory, int, int], np.ndarray]:
        # Gm r exactly at the samples: the reference is piecewise constant between them, so the
        # zero-order-hold discretization of Gm is exact there.  Block by block, its state carried on.  Gm is
        # the controller's design (the run's lab's task), not the plant's.
        task = cast(FeedforwardTask, episode.lab.task)
        block = SampledBlock(task.reference_model(), episode.sample_time)
        c = np.asarray(self.system.C)[0]

        def compute(trajectory: Trajectory, start: int, stop: int) -> np.ndarray:
            model = np.array([block.step_scalar(v) for v in trajectory.values("reference")[start:stop, 0].tolist()])
            y = trajectory.values("state")[start:stop] @ c
            return np.column_stack([model, model - y])

        return compute


class FeedforwardTask(Task[FeedforwardParameters]):
    """A reference step with the reference model and feedforward (``feedforward``), and with the PID alone."""

    default_scenario = "feedforward"
    tuning = Tuning("kp", 1.2, 1.8)
    # The model error the feedforward is designed around: the true plant's gain.
    variations = Variations(parameters={"plant_gain": 0.1})

    # ------------------------------------------------------------ the blocks
    def design_model(self) -> control.TransferFunction:
        """G, the model the feedforward is designed from."""
        return control.tf(list(PLANT_NUM), list(PLANT_DEN))

    def pid(self) -> control.StateSpace:
        """F in observable canonical form (biproper: direct term kp + kd / tf)."""
        p = self.params
        return observable_canonical_form(*_pid_polynomials(p.kp, p.ki, p.kd, p.tf))

    def reference_model(self) -> control.StateSpace:
        """Gm = wm^2 / (s^2 + 2 zeta wm s + wm^2) in observable canonical form."""
        wm, zeta = self.params.wm, self.params.zeta_m
        return observable_canonical_form([wm**2], [1.0, 2 * zeta * wm, wm**2])

    def feedforward_polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """Ff = Gm / G as ``(num, den)``, normalized to a monic denominator."""
        wm, zeta = self.params.wm, self.params.zeta_m
        num = np.polymul([wm**2], PLANT_DEN)
        den = np.polymul([1.0, 2 * zeta * wm, wm**2], PLANT_NUM)
        return num / den[0], den / den[0]

    def feedforward(self) -> control.StateSpace:
        """Ff in the thesis's observable canonical form (3.3.1)."""
        return observable_canonical_form(*self.feedforward_polynomials())

    # -------------------------------------------------------------- scenarios
    def make_scenarios(self) -> Mapping[str, Scenario]:
        size = abs(self.params.step)
        reference = Reference((0.0,), ((STEP_TIME, (self.params.step,)),))

        def spec(overshoot: float, settling: float, model_error: float | None) -> Spec:
            rows = [
                Requirement("overshoot", overshoot, "<=", "output.y", OvershootLimit()),
                Requirement("settling_time", settling, "<=", "output.y", SettlingBand(0.02)),
                Requirement("steady_state_error", 1e-3 * size, "<=", "output.y"),
            ]
            if model_error is not None:
                rows.insert(0, Requirement("model_error_max", model_error, "<=", "derived.model_error", Bound()))
            return Spec(tuple(rows))

        return {
            "feedforward": FeedforwardScenario(
                name="feedforward",
                description="reference step at t = 0.5 s; u = F (Gm r - y) + Ff r: y follows Gm r",
                duration=6.0,
                reference=reference,
                spec=spec(0.5, 0.7, 0.01 * size),
                feedforward=True,
            ),
            "pid": FeedforwardScenario(
                name="pid",
                description="reference step at t = 0.5 s; u = F (r - y), the PID alone: overshoots",
                duration=6.0,
                reference=reference,
                spec=spec(10.0, 2.5, None),
                feedforward=False,
            ),
        }

    # ---------------------------------------------------------------- control
    def default_controller(self, scenario: Scenario) -> ReferenceFeedforward:
        low, high = self.plant.input_limits
        return ReferenceFeedforward(
            self.pid(),
            self.reference_model(),
            self.feedforward(),
            float(self.params.control_period),
            feedforward=not isinstance(scenario, FeedforwardScenario) or scenario.feedforward,
            input_limits=(float(low[0]), float(high[0])),
        )

    def stage_cost(self, state: np.ndarray, inputs: np.ndarray, reference: np.ndarray) -> float:
        e = float(reference[0] - np.asarray(self.plant.system.C)[0] @ state)  # type: ignore[attr-defined]
        return e * e

    def _step_info(self, trajectory: Trajectory, scenario: Scenario) -> Any:
        """The step's information on the true output (x1 = y in observable canonical form), or None for a run cut
        short (--duration) before the step has had time to act."""
        t = trajectory.time
        y = trajectory["state.x1"]
        t_step, (target,) = scenario.reference.steps[0]
        if t[-1] < t_step + 1.0:
            return None
        before = t < t_step - 1e-12
        initial = float(y[before][-1]) if before.any() else 0.0
        return step_info(t, y, target, initial=initial, t_step=t_step, band=0.02)

    @metric("%", "largest excursion of the true output beyond the step, in % of the step")
    def overshoot(self, trajectory: Trajectory, scenario: Scenario) -> float:
        info = self._step_info(trajectory, scenario)
        return math.nan if info is None else info.overshoot

    @metric("s", "2 % settling of the true output after the step, from the step")
    def settling_time(self, trajectory: Trajectory, scenario: Scenario) -> float:
        info = self._step_info(trajectory, scenario)
        return math.nan if info is None else info.settling_time

    @metric("s", "10 % to 90 % of the step")
    def rise_time(self, trajectory: Trajectory, scenario: Scenario) -> float:
        info = self._step_info(trajectory, scenario)
        return math.nan if info is None else info.rise_time

    @metric("", "|mean(r - y)| over the last 1 s")
    def steady_state_error(self, trajectory: Trajectory, scenario: Scenario) -> float:
        t_step, (target,) = scenario.reference.steps[0]
        if trajectory.time[-1] < t_step + 1.0:
            return math.nan
        return abs(steady_state_error(trajectory.time, trajectory["state.x1"], target, window=1.0))

    @metric("", "largest |Gm r - y| after the step")
    def model_error_max(self, trajectory: Trajectory, scenario: Scenario) -> float:
        t_step, _ = scenario.reference.steps[0]
        if trajectory.time[-1] < t_step + 1.0:
            return math.nan
        return float(np.max(np.abs(trajectory["derived.model_error"][trajectory.time >= t_step])))

    @metric("", "largest |u|")
    def peak_input(self, trajectory: Trajectory, scenario: Scenario) -> float:
        t_step, _ = scenario.reference.steps[0]
        if trajectory.time[-1] < t_step + 1.0:
            return math.nan
        return float(np.max(np.abs(trajectory["input.u"])))


class FeedforwardPresentation(Presentation):
    """The output beside the reference and the reference model's response; the input's two parts."""

    def panels(self) -> list[tuple[str, list[str]]]:
        return [
            ("output y, reference r, Gm r", ["output.y", "reference.r", "derived.model_output", "signal.model_output"]),
            ("error Gm r - y", ["derived.model_error"]),
            ("input u = feedback + feedforward", ["input.u", "signal.feedback", "signal.feedforward"]),
            ("plant states", ["state.x1", "state.x2", "state.x3"]),
        ]


class FeedforwardLab(Lab[FeedforwardParameters]):
    """PID with a reference model and feedforward on the thesis's third-order plant (thesis Lab 2)."""

    name = "feedforward"
    page = "../docs/labs/feedforward.md"
    page_sections = THESIS_PAGE_SECTIONS
    title = "feedforward from the reference signal: PID, reference model Gm and Ff = Gm / G (thesis 3.3)"
    parameter_type = FeedforwardParameters
    parameter_sets: ClassVar[Mapping[str, Mapping[str, float | str]]] = {"thesis": {}}
    default_parameter_set = "thesis"
    max_duration = 1e4
    plant_type = FeedforwardPlant
    task_type = FeedforwardTask
    plant: FeedforwardPlant
    task: FeedforwardTask
    presentation_type = FeedforwardPresentation


# ------------------------------------------------------------ the naive way
@dataclass(frozen=True)
class NaiveFeedforward:
    """What :func:`naive_feedforward` measured for one sample spacing ``h``.

    Attributes
    ----------
    h : float
        Spacing of the reference samples the derivatives are taken from, s.
    time, reference : ndarray
        The samples, s, and r (a unit step at ``t_step``).
    derivative_peak : float
        ``max |10 r''' + 50 r'' + 140 r' + 240 r|``: the input the ODE is driven by.
    naive, exact : ndarray
        Ff r from the naive ODE, and from the state-space realization (exact).
    error : float
        ``max |naive - exact|`` from ``t_step`` on.
    """

    method: str
    h: float
    time: np.ndarray
    reference: np.ndarray
    derivative_peak: float
    naive: np.ndarray
    exact: np.ndarray
    error: float


def naive_feedforward(
    h: float, *, method: str = "difference", duration: float = 1.0, t_step: float = 0.5
) -> NaiveFeedforward:
    """Ff r for a unit step computed the naive way -- by differentiating r -- beside the right way.

    Ff = (10 s^3 + 50 s^2 + 140 s + 240) / (s^3 + 22 s^2 + 140 s + 200) read as
    an ODE driven by derivatives of the reference::

        v = 10 r''' + 50 r'' + 140 r' + 240 r,     y''' + 22 y'' + 140 y' + 200 y = v

    and ``r`` is a step.  Two ways to get the derivatives, both wrong:

    ``method="difference"``
        What one writes in a script: the derivatives of the sampled step by
        finite differences (``numpy.gradient``, spacing ``h``), then the ODE
        integrated by an adaptive solver (``scipy.integrate.solve_ivp``,
        default tolerances) with ``v`` interpolated between samples.  The
        derivative of a unit jump over one sample is ``1 / h``, its third
        derivative ``~ 1 / h^3``: ``v`` peaks near ``2.5 / h^3`` (2.5e9 at
        1 ms).  The O(1) answer is then a small difference of enormous
        integrals, and every error of the solver (its tolerances are relative
        to those enormous states) is multiplied by ``1 / h^3``: the output is
        garbage, and *refining* the sampling makes it worse (the errors at
        h = 10, 1 and 0.1 ms: docs/labs/feedforward.md), the hallmark of an
        ill-posed operation -- differentiation has unbounded gain, ``|j w|^3``.
    ``method="pointwise"``
        The derivative of a step taken where it exists: zero on both sides of
        the jump, as the symbolic derivative of ``if t < t0 then 0 else 1``
        is.  Nothing is infinite and the solver is happy, but the impulses
        at the jump are simply lost: the ODE sees ``v = 240 r``, Ff's direct
        term (the jump of 10 that gives the plant its kick) vanishes, and the
        result is wrong by 10 at the step and wrong in shape after it.

    The right way (the thesis's 3.3.1, and :func:`reglab.analysis.observable_canonical_form`)
    never differentiates: ``Ff = 10 + (strictly proper rest)``, the step goes
    through the direct term 10 and the rest is only integrated.  ``exact`` is
    that realization's response, exact at the samples (zero-order hold of a
    piecewise-constant input), whatever ``h``.

    Parameters
    ----------
    h : float
        Sample spacing of the reference, s (1e-5 to 0.05).
    method : str
        ``"difference"`` or ``"pointwise"``.
    duration, t_step : float
        Length of the record and time of the step, s.
    """
    from scipy.integrate import solve_ivp

    if method not in ("difference", "pointwise"):
        raise ReglabError(f"method {method!r} is not accepted; use 'difference' or 'pointwise'")
    h = number(h, "h", low=1e-5, high=0.05, unit="s")
    if not (0 < t_step < duration):
        raise ReglabError(f"t_step = {t_step} must lie inside (0, duration = {duration}) s")
    num = [10.0, 50.0, 140.0, 240.0]
    den = [1.0, 22.0, 140.0, 200.0]
    n = round(duration / h) + 1
    t = np.arange(n) * h
    k_step = math.ceil(t_step / h - 1e-9)
    r = (np.arange(n) >= k_step).astype(float)
    if method == "difference":
        d1 = np.gradient(r, h)
        d2 = np.gradient(d1, h)
        d3 = np.gradient(d2, h)
    else:
        d1 = d2 = d3 = np.zeros(n)
    v = num[0] * d3 + num[1] * d2 + num[2] * d1 + num[3] * r
    # 1 / den in observable canonical form, driven by v.
    poles_only = observable_canonical_form([1.0], den)
    A, B, C = (np.asarray(m, dtype=float) for m in (poles_only.A, poles_only.B, poles_only.C))
    solution = solve_ivp(lambda s, x: A @ x + B[:, 0] * np.interp(s, t, v), (0.0, t[-1]), np.zeros(3), t_eval=t)
    naive = C[0] @ solution.y
    exact_system = observable_canonical_form(num, den)
    sampled = control.c2d(exact_system, h, method="zoh")
    phi, gamma = np.asarray(sampled.A), np.asarray(sampled.B)
    x = np.zeros(3)
    exact = np.empty(n)
    c, d = np.asarray(exact_system.C)[0], float(np.asarray(exact_system.D)[0, 0])
    for k in range(n):
        exact[k] = c @ x + d * r[k]
        x = phi @ x + gamma[:, 0] * r[k]
    after = t >= t_step - 1e-12
    return NaiveFeedforward(
        method=method,
        h=float(h),
        time=t,
        reference=r,
        derivative_peak=float(np.max(np.abs(v))),
        naive=naive,
        exact=exact,
        error=float(np.max(np.abs(naive[after] - exact[after]))),
    )


def _print_naive_table() -> None:
    print("Ff r for a unit step: the naive ODE (derivatives of r) against the state-space realization")
    print(f"{'method':>11} {'h [s]':>8} {'max |v|':>10} {'max error':>10}")
    for method in ("difference", "pointwise"):
        for h in (1e-2, 1e-3, 1e-4):
            result = naive_feedforward(h, method=method)
            print(f"{method:>11} {h:>8g} {result.derivative_peak:>10.3g} {result.error:>10.3g}")
    print("the state-space realization is exact at every h (its error is 0 by construction)")


if __name__ == "__main__":  # python -m reglab.labs.feedforward
    _print_naive_table()
    sys.exit(0)
