"""Lab 4, the four-tank process: the thesis's numbers, Johansson's zeros, the operating points, the scenarios."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.optimize
from reglab.analysis import care_residual, kalman, lq, static_prefilter
from reglab.labs.tanks import TanksLab, levels_for_pumps

import reglab

A_312 = np.array([[-0.03924, 0, 0.056057, 0], [0, -0.03924, 0, 0.056057], [0, 0, -0.056057, 0], [0, 0, 0, -0.056057]])
B_312 = np.array([[0.03, 0], [0, 0.03], [0, 0.07], [0.07, 0]])
THESIS_L = np.array([[10.4897, 19.9467, -7.84041, 9.46573], [19.9467, 10.4897, 9.46573, -7.84041]])
THESIS_LR = np.array([[-0.00638905, 31.6316], [31.6316, -0.00638905]])
THESIS_K = np.array([[0.687759, 0.687759], [0.687759, 0.687759], [0.0262125, 0.0262125], [0.0262125, 0.0262125]])
SETS = ["thesis", "johansson-minimum-phase", "johansson-non-minimum-phase"]


@pytest.fixture(scope="module")
def thesis_lab():
    return TanksLab("thesis")


def test_operating_point_is_the_thesis_x0(thesis_lab):
    assert np.allclose(thesis_lab.plant.x0, [1.27421, 1.27421, 0.624363, 0.624363], atol=1e-5)


def test_linearization_from_mujoco_matches_3_12(thesis_lab):
    plant = thesis_lab.linearize("x0")
    # (3.12) is printed to 5-6 significant digits: 1e-5 is its rounding.
    assert np.allclose(plant.A, A_312, atol=1e-5)
    assert np.allclose(plant.B, B_312, atol=1e-9)
    assert np.array_equal(plant.C, np.eye(4)[:2])
    A, B, _ = thesis_lab.plant.analytic_linearization()
    assert np.allclose(plant.A, A, atol=1e-9) and np.allclose(plant.B, B, atol=1e-12)


def test_thesis_lq_gain_and_prefilter(thesis_lab):
    plant = thesis_lab.linearize("x0")
    M = np.eye(4)[:2]
    design = lq(plant, 1000 * np.eye(2), np.eye(2), M=M)
    assert np.allclose(design.gain, THESIS_L, atol=1e-3)
    assert np.allclose(static_prefilter(plant, design.gain, M=M), THESIS_LR, atol=1e-3)


def test_thesis_kalman_gain_is_the_transposed_riccati_equation(thesis_lab):
    # Reproduced by the control-form equation with A where the filter needs A^T ...
    assert np.allclose(thesis_lab.task.thesis_kalman_gain(), THESIS_K, atol=2e-6)
    # ... which is not the filter equation (3.14) for that noise model: the correct gain differs.
    A, _, C = thesis_lab.plant.analytic_linearization()
    N = np.array([[1.0], [1.0], [0.0], [0.0]])
    correct = kalman(control.ss(A, np.zeros((4, 2)), C, 0), [[1.0]], np.eye(2), N=N)
    assert care_residual(A.T, C.T, N.T, [[1.0]], np.eye(2), correct.covariance) < 1e-10
    assert np.abs(correct.gain - THESIS_K).max() > 0.01
    assert np.all(correct.poles.real < 0)


@pytest.mark.parametrize(
    ("params", "published"),
    [("johansson-minimum-phase", (-0.060, -0.018)), ("johansson-non-minimum-phase", (-0.057, 0.013))],
)
def test_johansson_zeros(params, published):
    lab = TanksLab(params)
    zeros = np.sort(control.zeros(lab.linearize("x0")).real)
    # Johansson (2000) prints two digits; our operating point is the model's, not his measured levels.
    assert np.allclose(zeros, np.sort(published), atol=1.5e-3)
    # Two ways: his closed form (1 + s T3)(1 + s T4) = (1 - g1)(1 - g2) / (g1 g2), T_i = 1 / |A_ii|.
    p, A = lab.params, lab.linearize("x0").A
    T3, T4 = -1 / A[2, 2], -1 / A[3, 3]
    ratio = (1 - p.gamma1) * (1 - p.gamma2) / (p.gamma1 * p.gamma2)
    assert np.allclose(np.sort(np.roots([T3 * T4, T3 + T4, 1 - ratio]).real), zeros, atol=1e-6)
    minimum_phase = p.gamma1 + p.gamma2 > 1
    assert (zeros.max() < 0) == minimum_phase


def test_the_thesis_set_is_non_minimum_phase(thesis_lab):
    # gamma1 + gamma2 = 0.6 < 1: a zero at +0.0747 rad/s (the thesis does not say so).
    zeros = control.zeros(thesis_lab.linearize("x0")).real
    assert zeros.max() == pytest.approx(0.0747, abs=1e-4)


@pytest.mark.parametrize("params", SETS)
def test_operating_point_finder_round_trip(params):
    lab = TanksLab(params)
    u, levels = lab.plant.pumps_for_levels(*lab.plant.x0[:2])
    assert np.allclose(u, lab.plant.u0, rtol=1e-10)
    assert np.allclose(levels, lab.plant.x0, rtol=1e-10)
    assert np.allclose(levels_for_pumps(lab.params, *u), levels)


def test_operating_point_finder_refuses_what_the_pumps_cannot_do(thesis_lab):
    with pytest.raises(reglab.ReglabError, match=r"need pump voltages \(.*\) V, outside the pumps' range \[0, 10\] V"):
        thesis_lab.plant.pumps_for_levels(200.0, 1.0)
    with pytest.raises(reglab.ReglabError, match="must be >= 0"):
        thesis_lab.plant.pumps_for_levels(-1.0, 1.0)
    balanced = TanksLab("thesis", {"gamma1": 0.5, "gamma2": 0.5})
    with pytest.raises(reglab.ReglabError, match="gamma1 \\+ gamma2 = 1"):
        balanced.plant.pumps_for_levels(1.0, 1.0)


@pytest.fixture(scope="module")
def runs():
    return {(ps, sc): reglab.run(TanksLab(ps), sc) for ps in SETS for sc in ("operating-point", "far", "integral")}


@pytest.mark.parametrize("params", SETS)
def test_operating_point_and_integral_meet_the_spec(runs, params):
    for scenario in ("operating-point", "integral"):
        result = runs[params, scenario]
        assert result.passed, result.table()


@pytest.mark.parametrize("params", SETS)
def test_far_from_x0_the_linear_design_leaves_a_static_error(runs, params):
    far, near = runs[params, "far"], runs[params, "operating-point"]
    rows = {row.name: row for row in far.spec}
    assert not rows["static_error"].passed, "the far scenario fails on its static error, by design"
    assert rows["settling_time"].passed and rows["pump_margin"].passed
    assert far.metrics["static_error"] > 10 * near.metrics["static_error"]
    # Integral action removes the model error; what is left is noise and the slowest mode's tail.
    assert far.metrics["static_error"] > 5 * runs[params, "integral"].metrics["static_error"]


def test_the_thesis_controller_at_r_4_has_its_static_error(thesis_lab):
    # The thesis's own continuous loop (L, Lr, its K) on the nonlinear plant, in deviation coordinates:
    # solve for its equilibrium at r = 4 directly (no simulation).  That is fig 3.13's "fairly large" error.
    A, B, C = thesis_lab.plant.analytic_linearization()
    x0, u0, p = thesis_lab.plant.x0, thesis_lab.plant.u0, thesis_lab.params
    K, r = thesis_lab.task.thesis_kalman_gain(), np.array([4.0, 4.0])

    def residual(z):
        x, xhat = z[:4], z[4:]
        u = u0 - THESIS_L @ xhat + THESIS_LR @ (r - x0[:2])
        q = np.array([p.a1, p.a2, p.a3, p.a4]) * np.sqrt(2 * p.g * np.maximum(x, 0))
        plant = [-q[0] + q[2] + 0.03 * u[0], -q[1] + q[3] + 0.03 * u[1], -q[2] + 0.07 * u[1], -q[3] + 0.07 * u[0]]
        observer = A @ xhat + B @ (u - u0) + K @ (x[:2] - x0[:2] - C @ xhat)
        return np.concatenate([plant, observer])

    z = scipy.optimize.fsolve(residual, np.concatenate([[4, 4, 2, 2], [2.7, 2.7, 1.4, 1.4]]), xtol=1e-13)
    error = 100 * (r - z[:2]) / r
    assert np.allclose(error, -1.21, atol=0.01)  # the levels settle 1.2 % above r


def test_observer_is_low_pass(thesis_lab):
    omega, gains = thesis_lab.task.observer_frequency_response()
    low, high = np.abs(gains["y1->x1"][0]), np.abs(gains["y1->x1"][-1])
    assert low == pytest.approx(1.0, abs=0.05)  # it follows a slow measurement
    assert high < 0.6 * low  # and attenuates fast noise (at the Nyquist frequency, pi rad/s at 1 Hz)
    top = np.abs(gains["y1->x1"][omega > 0.3])
    assert np.all(np.diff(top) < 0), "falling over the top decade"
    assert np.abs(gains["u1->x1"][-1]) < np.abs(gains["u1->x1"][0])


def test_levels_stay_physical_in_every_run(runs):
    for result in runs.values():
        X = result.trajectory.values("state")
        assert np.all(np.isfinite(X)) and X.min() >= 0
        U = result.trajectory.values("input")
        assert U.min() >= 0 and U.max() <= result.params["pump_max"]


def test_linear_vs_nonlinear_scenario():
    # The linearization holds (10 %) up to levels about 2.5 x0; fig 3.13's r = 4 (a = 2.14) is beyond it.
    result = reglab.run("tanks", "linear-vs-nonlinear")
    assert result.passed, result.table()
    assert 1.0 < result.metrics["amplitude_limit"] < 2.14
    errors = dict(result.report["error_vs_amplitude"])  # [[amplitude, error], ...]
    assert errors[0.1] / errors[0.01] == pytest.approx(10.0, rel=0.1)  # first order in the amplitude
    assert errors[2.14] > 0.1
