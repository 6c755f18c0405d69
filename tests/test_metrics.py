"""Step metrics: against closed-form second-order responses and python-control, and the edge cases."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from analysis import ReglabError, overshoot, rise_time, settling_time, steady_state_error, step_info


def second_order(zeta: float, wn: float = 2.0, t_end: float = 20.0):
    t = np.linspace(0, t_end, 20001)
    _, y = control.step_response(control.tf([wn**2], [1, 2 * zeta * wn, wn**2]), t)
    return t, y


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.7])
def test_overshoot_matches_the_closed_form(zeta):
    t, y = second_order(zeta)
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert overshoot(t, y, 1.0) == pytest.approx(expected, rel=1e-4)


def test_agrees_with_python_control_on_a_well_behaved_step():
    t, y = second_order(0.5)
    info = step_info(t, y, 1.0, initial=0.0)
    ref = control.step_info(y, t)
    assert info.settling_time == pytest.approx(ref["SettlingTime"], abs=2e-3)
    assert info.rise_time == pytest.approx(ref["RiseTime"], abs=2e-3)
    assert info.overshoot == pytest.approx(ref["Overshoot"], rel=1e-3)
    assert info.peak == pytest.approx(ref["Peak"], rel=1e-6)


def test_negative_step_gives_the_same_numbers():
    t, y = second_order(0.4)
    up = step_info(t, 1.0 + y, 2.0, initial=1.0)
    down = step_info(t, 1.0 - y, 0.0, initial=1.0)
    for field in ("rise_time", "settling_time", "overshoot", "peak_time"):
        assert getattr(up, field) == pytest.approx(getattr(down, field), rel=1e-12)


def test_a_response_that_never_settles_has_infinite_settling_time():
    t = np.linspace(0, 10, 1001)
    y = 1 - np.cos(3 * t)  # undamped around the target
    assert settling_time(t, y, 1.0, initial=0.0) == math.inf
    ramp = t / 20  # never even reaches the target
    assert rise_time(t, ramp, 1.0, initial=0.0) == math.inf


def test_zero_size_step_is_refused():
    t = np.linspace(0, 1, 11)
    with pytest.raises(ReglabError, match="zero size"):
        settling_time(t, np.zeros(11), 0.0, initial=0.0)


def test_step_time_and_steady_state_error():
    t = np.linspace(0, 10, 1001)
    y = np.where(t < 2, 0.0, 0.9 * (1 - np.exp(-(t - 2) * 5)))
    assert settling_time(t, y, 0.9, t_step=2.0, initial=0.0) == pytest.approx(-math.log(0.02) / 5, abs=0.011)
    assert steady_state_error(t, y, 1.0, window=1.0) == pytest.approx(0.1, abs=1e-6)
    with pytest.raises(ReglabError, match="band must be in"):
        settling_time(t, y, 0.9, band=2.0)
