"""Step-response metrics for recorded trajectories.

Every metric is measured against the *target* (the reference the step goes
to) and the *initial* value (the output when the step starts), normalized by
the step size ``target - initial``, so negative steps give the same numbers as
positive ones.  A response that is still outside the band at the end of the
record has not settled: its settling time is ``inf``, never a number that looks
like success.  A step of size zero has no normalized metrics and raises.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from analysis.errors import ReglabError

__all__ = ["StepInfo", "overshoot", "rise_time", "settling_time", "steady_state_error", "step_info"]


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


def _prepare(t, y, target, initial, t_step):
    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if t.shape != y.shape or t.size < 2:
        raise ReglabError(f"t and y must be 1-D of equal length >= 2; got {t.shape} and {y.shape}")
    if not np.all(np.diff(t) > 0):
        raise ReglabError("t must be strictly increasing")
    if not (np.isfinite(target)):
        raise ReglabError(f"target must be finite; got {target}")
    t_step = t[0] if t_step is None else float(t_step)
    after = t >= t_step - 1e-12 * max(1.0, abs(t_step))
    if after.sum() < 2:
        raise ReglabError(f"the record has fewer than 2 samples after the step at t = {t_step}")
    t, y = t[after] - t_step, y[after]
    initial = y[0] if initial is None else float(initial)
    size = float(target) - initial
    if size == 0 or not np.isfinite(size):
        raise ReglabError("the step has zero size (target equals the initial value): normalized metrics are undefined")
    return t, y, float(target), initial, size


def settling_time(
    t, y, target: float, *, band: float = 0.02, initial: float | None = None, t_step: float | None = None
) -> float:
    """Time in s after ``t_step`` from which ``|y - target| <= band * |step|`` to the end of the record.

    ``inf`` if the last sample is still outside the band (or any sample is NaN
    from then on): the response did not settle within the record.
    """
    if not (0 < band < 1):
        raise ReglabError(f"band must be in (0, 1); got {band}")
    t, y, target, _, size = _prepare(t, y, target, initial, t_step)
    outside = ~(np.abs(y - target) <= band * abs(size))
    if outside[-1]:
        return float("inf")
    if not outside.any():
        return 0.0
    last = np.flatnonzero(outside)[-1]
    return float(t[last + 1])


def overshoot(t, y, target: float, *, initial: float | None = None, t_step: float | None = None) -> float:
    """Largest excursion beyond the target, in percent of the step size (0 if none)."""
    t, y, target, initial, size = _prepare(t, y, target, initial, t_step)
    normalized = (y - initial) / size
    return float(max(0.0, np.nanmax(normalized) - 1.0) * 100.0)


def rise_time(
    t, y, target: float, *, levels=(0.1, 0.9), initial: float | None = None, t_step: float | None = None
) -> float:
    """Time in s from first reaching ``levels[0]`` to first reaching ``levels[1]`` of the step; inf if never."""
    lo, hi = levels
    if not (0 <= lo < hi <= 1):
        raise ReglabError(f"levels must satisfy 0 <= low < high <= 1; got {levels}")
    t, y, target, initial, size = _prepare(t, y, target, initial, t_step)
    normalized = (y - initial) / size
    reached_lo, reached_hi = np.flatnonzero(normalized >= lo), np.flatnonzero(normalized >= hi)
    if reached_hi.size == 0:
        return float("inf")
    return float(t[reached_hi[0]] - t[reached_lo[0]])


def steady_state_error(t, y, target: float, *, window: float, t_step: float | None = None) -> float:
    """Mean of ``target - y`` over the last ``window`` s of the record (same unit as y)."""
    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if not (window > 0):
        raise ReglabError(f"window must be positive; got {window}")
    tail = t >= t[-1] - window
    if t_step is not None and t[-1] - window < t_step:
        raise ReglabError(f"the steady-state window of {window} s reaches back before the step")
    return float(np.mean(target - y[tail]))


def step_info(
    t,
    y,
    target: float,
    *,
    initial: float | None = None,
    t_step: float | None = None,
    band: float = 0.02,
    window: float | None = None,
) -> StepInfo:
    """All step metrics at once; ``window`` (s) for the steady-state error defaults to the last 10 % of the record."""
    tt, yy, target, initial, size = _prepare(t, y, target, initial, t_step)
    normalized = (yy - initial) / size
    i_peak = int(np.nanargmax(normalized))
    window = 0.1 * tt[-1] if window is None else window
    tail = tt >= tt[-1] - window
    return StepInfo(
        rise_time=rise_time(tt, yy, target, initial=initial, t_step=0.0),
        settling_time=settling_time(tt, yy, target, band=band, initial=initial, t_step=0.0),
        overshoot=float(max(0.0, normalized[i_peak] - 1.0) * 100.0),
        undershoot=float(max(0.0, -np.nanmin(normalized)) * 100.0),
        peak=float(yy[i_peak]),
        peak_time=float(tt[i_peak]),
        steady_state_error=float(np.mean(target - yy[tail])),
        initial=initial,
        target=target,
    )
