"""LQ / Kalman design helpers: cross-checked against python-control and brute-force integrals."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from reglab.analysis import (
    ReglabError,
    dare_residual,
    kalman,
    lq,
    sampled_cost,
    sampled_kalman,
    sampled_lq,
    sampled_noise,
    static_prefilter,
)

PENDULUM = control.ss([[0.0, 1.0], [0.75, 0.0]], [[0.0], [0.75]], [[1.0, 0.0]], 0)


def test_continuous_lq_matches_python_control():
    design = lq(PENDULUM, np.diag([1000.0, 1000.0]), 1.0)
    K, S, E = control.lqr(PENDULUM.A, PENDULUM.B, np.diag([1000.0, 1000.0]), 1.0)
    assert np.allclose(design.gain, K, rtol=1e-10)
    assert np.allclose(design.riccati, S, rtol=1e-10)
    assert np.allclose(np.sort(design.poles.real), np.sort(E.real), rtol=1e-9)


def test_discrete_lq_matches_python_control():
    plant = control.c2d(PENDULUM, 0.05)
    design = lq(plant, np.eye(2), 1.0)
    K, _S, _ = control.dlqr(plant.A, plant.B, np.eye(2), 1.0)
    assert np.allclose(design.gain, K, rtol=1e-9)
    assert np.all(np.abs(design.poles) < 1)


def test_continuous_kalman_matches_python_control():
    design = kalman(PENDULUM, 1.0, 0.01, N=[[0.0], [1.0]])
    K, P, _ = control.lqe(PENDULUM.A, [[0.0], [1.0]], PENDULUM.C, 1.0, 0.01)
    assert np.allclose(design.gain, K, rtol=1e-9)
    assert np.allclose(design.covariance, P, rtol=1e-9)


def test_sampled_cost_equals_the_integral():
    # One sample of the continuous cost, integrated numerically, for a few (x0, u).
    dt, Q, R = 0.2, np.diag([3.0, 0.5]), np.array([[2.0]])
    Qd, Rd, Nd = sampled_cost(PENDULUM, Q, R, dt)
    A, B = PENDULUM.A, PENDULUM.B
    rng = np.random.default_rng(1)
    for _ in range(3):
        x0, u = rng.normal(size=2), rng.normal(size=1)

        def integrand(t, x0=x0, u=u):
            x = (
                scipy.linalg.expm(A * t) @ x0
                + scipy.integrate.quad_vec(lambda s: scipy.linalg.expm(A * s) @ B @ u, 0, t)[0]
            )
            return x @ Q @ x + u @ R @ u

        exact = scipy.integrate.quad(integrand, 0, dt, epsabs=1e-13, epsrel=1e-12)[0]
        discrete = x0 @ Qd @ x0 + 2 * x0 @ Nd @ u + u @ Rd @ u
        assert discrete == pytest.approx(exact, rel=1e-9)


def test_sampled_noise_equals_the_integral():
    dt, N, R1 = 0.1, np.array([[0.0], [1.0]]), np.array([[2.0]])
    Qd = sampled_noise(PENDULUM, R1, dt, N=N)
    exact = scipy.integrate.quad_vec(
        lambda t: scipy.linalg.expm(PENDULUM.A * t) @ N @ R1 @ N.T @ scipy.linalg.expm(PENDULUM.A.T * t),
        0,
        dt,
        epsabs=1e-14,
    )[0]
    assert np.allclose(Qd, exact, rtol=1e-9, atol=1e-15)


def test_sampled_lq_tends_to_the_continuous_gain():
    continuous = lq(PENDULUM, np.diag([1000.0, 1000.0]), 1.0).gain
    errors = [
        np.abs(sampled_lq(PENDULUM, np.diag([1000.0, 1000.0]), 1.0, dt).gain - continuous).max()
        for dt in (1e-2, 1e-3, 1e-4)
    ]
    # First order in dt: each tenfold refinement shrinks the gap about tenfold.
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 5e-3 * np.abs(continuous).max()
    assert 5 < errors[0] / errors[1] < 20


def test_sampled_kalman_solves_its_riccati_equation():
    design = sampled_kalman(PENDULUM, 0.01, 1e-6, 0.01, N=[[0.0], [1.0]])
    Ad = scipy.linalg.expm(PENDULUM.A * 0.01)
    Qd = sampled_noise(PENDULUM, 0.01, 0.01, N=[[0.0], [1.0]])
    assert dare_residual(Ad, PENDULUM.C, Qd, design.R2, design.covariance) < 1e-8
    assert np.allclose(design.gain, Ad @ design.filter_gain)
    assert np.all(np.abs(design.poles) < 1)


@pytest.mark.parametrize("dt", [None, 0.05])
def test_static_prefilter_gives_unit_static_gain(dt):
    plant = PENDULUM if dt is None else control.c2d(PENDULUM, dt)
    L = lq(plant, np.eye(2), 1.0).gain
    Lr = static_prefilter(plant, L)
    closed = control.ss(plant.A - plant.B @ L, plant.B @ Lr, plant.C, 0, dt if dt else 0)
    assert control.dcgain(closed) == pytest.approx(1.0, rel=1e-12)


def test_thesis_prefilter_formula():
    # Thesis (3.6): l0 = l1 - H m g / 2, here with H m g / 2 = 1.
    L = lq(PENDULUM, np.diag([1000.0, 1000.0]), 1.0).gain
    assert static_prefilter(PENDULUM, L)[0, 0] == pytest.approx(L[0, 0] - 1.0, rel=1e-12)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: lq(PENDULUM, np.eye(3), 1.0), "Q1 must be 2x2"),
        (lambda: lq(PENDULUM, np.eye(2), np.eye(2)), "Q2 must be 1x1"),
        (lambda: lq(PENDULUM, np.eye(2), 1.0, M=np.ones((1, 3))), "M must have 2 columns"),
        (lambda: kalman(PENDULUM, 1.0, np.eye(2), N=[[0.0], [1.0]]), "R2 must be 1x1"),
        (lambda: kalman(PENDULUM, np.eye(2), 1.0, N=[[0.0], [1.0]]), "R1 must be 1x1"),
        (lambda: kalman(PENDULUM, 1.0, 1.0, N=np.ones((3, 1))), "N must have 2 rows"),
        (lambda: sampled_lq(PENDULUM, np.eye(2), 1.0, -0.1), "dt = -0.1 is not accepted; use a number > 0 s"),
        (lambda: sampled_lq(control.c2d(PENDULUM, 0.1), np.eye(2), 1.0, 0.1), "must be continuous"),
        (lambda: lq(np.eye(2), np.eye(2), 1.0), "plant must be a control.StateSpace"),
        (lambda: static_prefilter(PENDULUM, np.ones((1, 3))), "gain must be 1x2"),
    ],
)
def test_bad_matrices_get_messages_naming_them(call, message):
    with pytest.raises(ReglabError, match=message):
        call()


def test_the_observer_controller_reports_the_continuous_lq_gain_for_its_weights():
    # Made when the design is asked for (a sweep's members never ask): python-control's lqr on M^T Q1 M.
    from reglab.controllers import ObserverStateFeedback

    M = np.array([[1.0, 0.0]])
    controller = ObserverStateFeedback(PENDULUM, 0.05, Q1=[[40.0]], Q2=[[0.5]], R1=np.eye(2), R2=[[0.01]], M=M)
    design = controller.design
    K, _, E = control.lqr(PENDULUM.A, PENDULUM.B, M.T @ [[40.0]] @ M, [[0.5]])
    np.testing.assert_allclose(design["L_continuous"], K, rtol=1e-9)
    np.testing.assert_allclose(np.sort_complex(design["closed_loop_poles_continuous"]), np.sort_complex(E), rtol=1e-9)
