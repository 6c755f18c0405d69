"""Step-response metrics for recorded trajectories, on python-control's ``step_info``.

Every metric is measured against the *target* (the reference the step goes to) and the *initial*
value (the output when the step starts), normalized by the step size ``target - initial``, so
negative steps give the same numbers as positive ones.  Rise time, settling time, overshoot and
undershoot are ``control.step_info``'s, computed on the response shifted to start from zero, with
``yfinal=`` the step size.  What this module adds is only what ``step_info`` lacks:

* **a step from a nonzero value**: ``step_info`` measures every response from zero; here the
  response is shifted by its initial value first (the last sample *before* the step when the record
  has one, else ``initial``, else the first sample);
* **a response that never settles** has ``settling_time = inf`` (``step_info`` gives NaN), and one
  that never reaches the upper rise level has ``rise_time = inf`` (``step_info`` fails on it);
* the peak in the response's own units, and :func:`steady_state_error` over a window.

Three issues of python-control's step metrics, and where they stand in 0.10.2 (each tested):

* **#554** (overshoot of a biproper system measured from the jump after the step): fixed upstream.
  A record that starts at the jump must still pass ``initial`` here (a step response starts from
  rest, 0, as :func:`lti_step_info` says).
* **#337** (a negative final value broke rise and settling time): fixed upstream; a step down gives
  exactly the numbers of its mirror image.
* **#640** (``dcgain()`` of a system with a pole and a zero at s = 0 is 0/0 = NaN, and then every
  metric): still there, and avoided by passing ``yfinal=`` from :func:`dc_gain`, which cancels the
  common roots first and says plainly when the gain is infinite (an uncancelled integrator, whose
  step response never settles: #564).

A step of size zero has no normalized metrics and raises; a target that is not finite (a NaN DC gain
passed on) is refused with a one-line error, as is every malformed record: t and y of different
lengths or with fewer than 2 samples, a t that is not finite or not strictly increasing, a t_step
outside the record.  NaN or inf in y is accepted: it is a diverged run, which has not settled.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike

from reglab.errors import ReglabError
from reglab.validation import number, real_part

__all__ = [
    "StepInfo",
    "dc_gain",
    "lti_step_info",
    "overshoot",
    "rise_time",
    "settling_time",
    "steady_state_error",
    "step_info",
]


@dataclass(frozen=True)
class StepInfo:
    """Metrics of one step response; times in s from the step, overshoot in percent of the step."""

    rise_time: float
    settling_time: float
    overshoot: float
    undershoot: float
    peak: float
    peak_time: float
    steady_state_error: float
    initial: float
    target: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


# ------------------------------------------------------------------ argument checks
# At most this many samples in lti_step_info's grid: 80 MB per signal, seconds of work; beyond it a
# typo (T in ms, n_points = 1e9) would end in a MemoryError instead of a message.
_MAX_SAMPLES = 10_000_000


def _signal(value: Any, name: str) -> np.ndarray:
    """``value`` as a 1-D float array: one signal, real, given as a sequence or an (N,), (N, 1) or (1, N) array."""
    if value is None or isinstance(value, str | bytes):
        raise ReglabError(f"{name} must be an array of real numbers; got {type(value).__name__}")
    value = real_part(value, name, "samples")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ReglabError(f"{name} must be an array of real numbers ({exc})") from None
    if sum(length > 1 for length in array.shape) > 1:
        # ravel() would splice the rows of a matrix into one signal.
        raise ReglabError(f"{name} must be one signal (1-D); got shape {array.shape}: pick one row or column")
    return array.ravel()


def _samples(t: Any, y: Any, *, at_least: int) -> tuple[np.ndarray, np.ndarray]:
    """``t`` and ``y`` as 1-D float arrays of one length, ``at_least`` samples; t finite and strictly increasing."""
    t, y = _signal(t, "t"), _signal(y, "y")
    if t.size != y.size:
        raise ReglabError(f"t and y must have the same length; got len(t) = {t.size} and len(y) = {y.size}")
    if t.size < at_least:
        raise ReglabError(f"t and y must have at least {at_least} sample(s); got {t.size}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ReglabError(f"t must be finite; t[{bad[0]}] = {t[bad[0]]}")
    bad = np.flatnonzero(~(np.diff(t) > 0))
    if bad.size:
        i = int(bad[0])
        raise ReglabError(f"t must be strictly increasing; t[{i + 1}] = {t[i + 1]:g} follows t[{i}] = {t[i]:g}")
    # y may hold NaN or inf: a diverged run's record, which the metrics report as not settled.
    return t, y


def _target(target: Any) -> float:
    if isinstance(target, bool) or target is None:
        raise ReglabError(f"target must be a number (the value the step goes to); got {target!r}")
    try:
        value = float(target)
    except (TypeError, ValueError):
        raise ReglabError(f"target must be a number (the value the step goes to); got {target!r}") from None
    if not math.isfinite(value):
        raise ReglabError(
            f"target must be finite; got {target} "
            "(a NaN DC gain is 0/0: reglab.analysis.dc_gain cancels the common root)"
        )
    return value


def _optional_time(value: Any, name: str) -> float | None:
    return None if value is None else number(value, name, unit="s")


def _prepare(
    t: Any, y: Any, target: Any, initial: Any, t_step: Any
) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    t, y = _samples(t, y, at_least=2)
    target = _target(target)
    if initial is not None:
        initial = number(initial, "initial")  # finite: the output before the step
    t_step = t[0] if t_step is None else number(t_step, "t_step", unit="s")
    # A step up to one sample before the record is a record that starts at the first sample after
    # it (the 1e-9 absorbs the round-off of t[1] - t[0]); earlier, or after the end, the record does
    # not hold the step.
    if not t[0] - (t[1] - t[0]) * (1 + 1e-9) <= t_step <= t[-1]:
        raise ReglabError(f"t_step = {t_step:g} s is outside the record, which spans [{t[0]:g}, {t[-1]:g}] s")
    after = t >= t_step - 1e-12 * max(1.0, abs(t_step))
    if after.sum() < 2:
        raise ReglabError(f"the record has fewer than 2 samples after the step at t = {t_step}")
    if initial is None:
        # The value *before* the step (python-control issue #554): the first
        # sample at the step instant may already hold a direct feedthrough's jump.
        before = np.flatnonzero(~after)
        initial = y[before[-1]] if before.size else y[after][0]
    t, y = t[after] - t_step, y[after]
    initial = float(initial)
    if not math.isfinite(initial):  # taken from a record that is NaN or inf before the step
        raise ReglabError(f"the initial value must be finite; got {initial} (the record's value at the step)")
    size = target - initial
    if size == 0 or not np.isfinite(size):
        raise ReglabError("the step has zero size (target equals the initial value): normalized metrics are undefined")
    return t, y, target, initial, size


def _control_info(
    t: np.ndarray, y: np.ndarray, initial: float, size: float, band: float, levels: tuple[float, float] = (0.1, 0.9)
) -> dict[str, float] | None:
    """``control.step_info`` of the shifted response ``y - initial`` (from the step on) to ``yfinal = size``.

    None when the response never reaches ``levels[1]`` of the step (``step_info`` has no answer then).
    """
    shifted = y - initial
    if not np.any((shifted / size) >= levels[1]):
        return None
    return control.step_info(shifted, t, yfinal=size, SettlingTimeThreshold=band, RiseTimeLimits=levels)


def _check_band(band: float) -> None:
    number(band, "band", low=0.0, high=1.0, low_open=True, high_open=True)


def _levels(levels: Any) -> tuple[float, float]:
    accepted = "a pair (low, high) of fractions of the step with 0 <= low < high <= 1"
    try:
        pair = not isinstance(levels, str | bytes) and len(levels) == 2
    except TypeError:  # a number, a 0-d array: no len()
        pair = False
    if not pair:
        raise ReglabError(f"levels must be {accepted}; got {levels!r}")
    lo, hi = (number(level, f"levels[{i}]") for i, level in enumerate(levels))
    if not (0 <= lo < hi <= 1):
        raise ReglabError(f"levels must satisfy 0 <= low < high <= 1; got {tuple(levels)}")
    return lo, hi


def settling_time(
    t: ArrayLike,
    y: ArrayLike,
    target: float,
    *,
    band: float = 0.02,
    initial: float | None = None,
    t_step: float | None = None,
) -> float:
    """Time in s after ``t_step`` from which ``|y - target| < band * |step|`` to the end of the record.

    ``inf`` if the last sample is still outside the band: the response did not settle within the record.

    Raises
    ------
    ReglabError
        t and y of different lengths or fewer than 2 samples, not real, not finite, or t not
        strictly increasing; a target or initial value that is not a finite number; a t_step
        outside the record (or with fewer than 2 samples after it); a step of zero size; a band
        outside (0, 1).
    """
    _check_band(band)
    t, y, target, initial, size = _prepare(t, y, target, initial, t_step)
    if not abs(y[-1] - target) < band * abs(size):
        return math.inf
    info = _control_info(t, y, initial, size, band, (0.0, min(1.0 - band, 0.9)))
    return math.inf if info is None or math.isnan(info["SettlingTime"]) else float(info["SettlingTime"])


def overshoot(
    t: ArrayLike, y: ArrayLike, target: float, *, initial: float | None = None, t_step: float | None = None
) -> float:
    """Largest excursion beyond the target, in percent of the step size (0 if none).

    Raises
    ------
    ReglabError
        As :func:`settling_time` (without the band).
    """
    t, y, target, initial, size = _prepare(t, y, target, initial, t_step)
    info = _control_info(t, y, initial, size, 0.02, (0.0, 1.0))
    return 0.0 if info is None else float(info["Overshoot"])


def rise_time(
    t: ArrayLike,
    y: ArrayLike,
    target: float,
    *,
    levels: tuple[float, float] = (0.1, 0.9),
    initial: float | None = None,
    t_step: float | None = None,
) -> float:
    """Time in s from first reaching ``levels[0]`` to first reaching ``levels[1]`` of the step; inf if never.

    Raises
    ------
    ReglabError
        As :func:`settling_time`; and ``levels`` that is not a pair ``0 <= low < high <= 1``.
    """
    lo, hi = _levels(levels)
    t, y, target, initial, size = _prepare(t, y, target, initial, t_step)
    info = _control_info(t, y, initial, size, 0.02, (lo, hi))
    return math.inf if info is None else float(info["RiseTime"])


def steady_state_error(
    t: ArrayLike,
    y: ArrayLike,
    target: float,
    *,
    window: float,
    end: float | None = None,
    t_step: float | None = None,
) -> float:
    """Mean of ``target - y`` over the last ``window`` s of the record (same unit as y).

    With ``end`` (s), over ``[end - window, end)`` instead: the steady state before something
    else happens at ``end`` (a load step).  ``t_step`` refuses a window reaching back before the step.

    Raises
    ------
    ReglabError
        t and y of different lengths or empty, not real, not finite, or t not strictly
        increasing; a target, window, end or t_step that is not a finite number (window > 0); a
        t_step after the record; a window reaching back before the step or holding no sample.
    """
    t, y = _samples(t, y, at_least=1)
    target = _target(target)
    window = number(window, "window", low=0.0, low_open=True, unit="s")
    end = _optional_time(end, "end")
    t_step = _optional_time(t_step, "t_step")
    if t_step is not None and t_step > t[-1]:
        raise ReglabError(f"t_step = {t_step:g} s is after the end of the record ({t[-1]:g} s)")
    if end is None:
        start = t[-1] - window
        inside = t >= start
    else:
        start = end - window
        inside = (t >= start) & (t < end)
    if t_step is not None and start < t_step:
        raise ReglabError(f"the steady-state window of {window} s reaches back before the step")
    if not inside.any():
        raise ReglabError(
            f"the record has no samples in the steady-state window [{start:g}, {end if end is not None else t[-1]:g}] s"
        )
    return float(np.mean(target - y[inside]))


def step_info(
    t: ArrayLike,
    y: ArrayLike,
    target: float,
    *,
    initial: float | None = None,
    t_step: float | None = None,
    band: float = 0.02,
    window: float | None = None,
) -> StepInfo:
    """All step metrics at once; ``window`` (s) for the steady-state error defaults to the last 10 % of the record.

    Raises
    ------
    ReglabError
        As :func:`settling_time`; and a ``window`` that is not a positive number of seconds.
    """
    tt, yy, target, initial, size = _prepare(t, y, target, initial, t_step)
    _check_band(band)
    normalized = (yy - initial) / size
    i_peak = int(np.argmax(normalized))
    window = 0.1 * tt[-1] if window is None else number(window, "window", low=0.0, low_open=True, unit="s")
    tail = tt >= tt[-1] - window
    settled = abs(yy[-1] - target) < band * abs(size)
    info = _control_info(tt, yy, initial, size, band)
    if info is None:  # never reached 90 % of the step
        rise, settling, over = math.inf, math.inf, 0.0
        under = float(max(0.0, -np.min(normalized)) * 100.0)
    else:
        rise, over, under = float(info["RiseTime"]), float(info["Overshoot"]), float(info["Undershoot"])
        settling = float(info["SettlingTime"]) if settled and not math.isnan(info["SettlingTime"]) else math.inf
    return StepInfo(
        rise_time=rise,
        settling_time=settling,
        overshoot=over,
        undershoot=under,
        peak=float(yy[i_peak]),
        peak_time=float(tt[i_peak]),
        steady_state_error=float(np.mean(target - yy[tail])),
        initial=initial,
        target=target,
    )


# ------------------------------------------------------------------ LTI systems
def _cancel_root(num: np.ndarray, den: np.ndarray, root: float) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Divide ``root`` out of ``num`` and ``den`` as often as each has it; also return how often each had it.

    A coefficient polynomial "has" the root when its value there is below
    1e-10 of the sum of its coefficients' magnitudes (exact zeros, as in #640,
    and round-off of a few ulps both pass; a genuine nonzero value does not).
    """

    def strip(coeffs: np.ndarray) -> tuple[np.ndarray, int]:
        coeffs = np.trim_zeros(np.asarray(coeffs, dtype=float), "f")
        count = 0
        while coeffs.size > 1 and abs(np.polyval(coeffs, root)) <= 1e-10 * np.abs(coeffs).sum():
            coeffs = np.polydiv(coeffs, [1.0, -root])[0]
            count += 1
        return coeffs, count

    num, kn = strip(num)
    den, kd = strip(den)
    return num, den, kn, kd


def _siso_polynomials(sys: Any) -> tuple[np.ndarray, np.ndarray, bool]:
    if not isinstance(sys, control.StateSpace | control.TransferFunction):
        raise ReglabError(f"expected a python-control StateSpace or TransferFunction; got {type(sys).__name__}")
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ReglabError(
            f"the system has {sys.ninputs} inputs and {sys.noutputs} outputs; pick one channel, e.g. sys[0, 0]"
        )
    tf = control.tf(sys) if isinstance(sys, control.StateSpace) else sys
    return np.asarray(tf.num[0][0], dtype=float), np.asarray(tf.den[0][0], dtype=float), _is_discrete(sys)


def _is_discrete(sys: control.StateSpace | control.TransferFunction) -> bool:
    # strict: python-control gives a static system (no states, or a constant transfer function)
    # dt = None, "either", which isdtime() without strict calls discrete; it is taken as
    # continuous here, as design.py does.  dt = True (discrete, sample time unspecified) is discrete.
    return bool(sys.isdtime(strict=True))


def dc_gain(sys: control.StateSpace | control.TransferFunction) -> float:
    """The static gain of a stable SISO system, with common roots at s = 0 (z = 1) cancelled first.

    python-control's ``dcgain()`` evaluates ``num(0) / den(0)``, which is
    0/0 = NaN for a transfer function with a pole *and* a zero at the origin
    (python-control issue #640) although the cancelled system has a perfectly
    good gain.  Here each factor ``s`` (``z - 1`` in discrete time) that both
    polynomials contain is divided out first.

    Returns
    -------
    float
        ``num(0) / den(0)`` after the cancellation (``num(1) / den(1)`` in
        discrete time); 0 when the numerator keeps more roots there.

    Raises
    ------
    ReglabError
        When the denominator keeps more roots there (an integrator): the gain
        is infinite and a step response never settles (python-control issue
        #564); or for a MIMO system.
    """
    num, den, discrete = _siso_polynomials(sys)
    root = 1.0 if discrete else 0.0
    num, den, kn, kd = _cancel_root(num, den, root)
    if kd > kn:
        where = "z = 1" if discrete else "s = 0"
        raise ReglabError(
            f"the system keeps {kd - kn} uncancelled pole(s) at {where} (an integrator): its DC gain is infinite "
            "and its step response grows without bound, so it has no final value"
        )
    if kn > kd:
        return 0.0
    return float(np.polyval(num, root) / np.polyval(den, root))


def lti_step_info(
    sys: control.StateSpace | control.TransferFunction,
    T: float | None = None,
    *,
    band: float = 0.02,
    n_points: int = 20001,
) -> StepInfo:
    """Step metrics of a stable SISO python-control system, done right.

    The response is ``control.step_response`` on a fine uniform grid
    (``n_points`` samples up to ``T`` s, or up to python-control's own choice
    of final time): python-control's default grid is coarse enough to move
    the numbers (``control.step_info`` of the thesis's PID loop of Lab 2 gives
    1.770 s settling time and 5.94 % overshoot on its grid; the response
    itself has 1.744 s and 5.97 %).  The target is :func:`dc_gain` (#640),
    the initial value is 0 -- the system starts from rest, whatever its first
    sample says (#554) -- and every metric is normalized by the signed step
    (#337).

    Raises
    ------
    ReglabError
        For an unstable or marginally stable system (after cancelling common
        roots at the origin): its step response has no final value.  Also for
        a MIMO system, a ``T`` that is not a positive number of seconds, an
        ``n_points`` that is not an integer in [3, 10^7], a discrete grid of more
        than 10^7 samples, or a band outside (0, 1).
    """
    _check_band(band)
    if isinstance(n_points, bool) or not isinstance(n_points, int | np.integer):
        raise ReglabError(f"n_points must be an integer in [3, {_MAX_SAMPLES}]; got {n_points!r}")
    if not 3 <= n_points <= _MAX_SAMPLES:
        raise ReglabError(f"n_points = {n_points} is not accepted; use an integer in [3, {_MAX_SAMPLES}]")
    target = dc_gain(sys)  # first: an integrator gets its own message
    num, den, discrete = _siso_polynomials(sys)
    _, den_c, _, _ = _cancel_root(num, den, 1.0 if discrete else 0.0)
    poles = np.roots(den_c) if den_c.size > 1 else np.array([])
    unstable = np.abs(poles) >= 1.0 if discrete else poles.real >= 0.0
    if unstable.any():
        raise ReglabError(
            f"the system has poles {np.round(poles[unstable], 6).tolist()} on or beyond the stability boundary: "
            "its step response has no final value, so step metrics are undefined"
        )
    if T is None:
        t_end = float(control.step_response(sys).time[-1])
    else:
        if isinstance(T, bool):  # float(True) would be a final time of 1 s
            raise ReglabError(f"T must be a final time in s; got {T!r}")
        try:
            t_end = float(T)
        except (TypeError, ValueError):
            raise ReglabError(f"T must be a final time in s; got {T!r}") from None
        if not (math.isfinite(t_end) and t_end > 0):
            raise ReglabError(f"T must be a positive final time in s; got {T!r}")
    if discrete:
        samples = t_end / float(sys.dt) + 1
        if samples > _MAX_SAMPLES:
            raise ReglabError(
                f"T = {t_end:g} s is {samples:.3g} samples of dt = {float(sys.dt):g} s; "
                f"at most {_MAX_SAMPLES} are taken: choose a shorter T"
            )
        t = np.arange(0.0, t_end + 0.5 * sys.dt, sys.dt)
    else:
        t = np.linspace(0.0, t_end, int(n_points))
    response = control.step_response(sys, t)
    return step_info(response.time, np.asarray(response.outputs).ravel(), target, initial=0.0, band=band)
