"""Lab 3, the inverted pendulum: the thesis's numbers, the physics two ways, and the closed loop."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize
from reglab.analysis import care_residual, dare_residual, kalman, lq, sampled_noise, solve_are, static_prefilter

import reglab

THESIS_L = [32.6386, 32.9702]
THESIS_K = [4.07122, 11.0499]


def test_thesis_lq_gain_from_the_mujoco_model():
    # Q1 = diag(1000, 1000), Q2 = 1 on MuJoCo's own linearization under `thesis`.
    plant = reglab.load_lab("pendulum", "thesis").linearize("upright")
    design = lq(plant, np.diag([1000.0, 1000.0]), 1.0)
    assert np.allclose(design.gain, [THESIS_L], atol=1e-3)
    assert np.all(design.poles.real < 0)


@pytest.mark.parametrize("params", ["thesis", "physical"])
def test_prefilter_is_thesis_equation_3_6(params):
    lab = reglab.load_lab("pendulum", params)
    plant = lab.linearize("upright")
    L = lq(plant, np.diag([1000.0, 1000.0]), 1.0).gain
    p = lab.params
    assert static_prefilter(plant, L)[0, 0] == pytest.approx(L[0, 0] - p.H * p.m * p.g / 2, rel=1e-7)


@pytest.mark.parametrize("params", ["thesis", "physical"])
def test_kalman_gain_solves_its_riccati_equation(params):
    lab = reglab.load_lab("pendulum", params)
    ctrl = lab.task.default_controller(lab.scenario("balance"))
    k = ctrl.kalman_design
    Ad = scipy.linalg.expm(ctrl.plant.A * ctrl.sample_time)
    Qd = sampled_noise(ctrl.plant, k.R1, ctrl.sample_time, N=ctrl.N)
    assert dare_residual(Ad, ctrl.plant.C, Qd, k.R2, k.covariance) < 1e-8
    assert np.all(np.abs(k.poles) < 1), "the observer must be stable"
    # R2 is the true per-sample variance of the uniform noise: w^2 / 12.
    assert k.R2[0, 0] == pytest.approx(lab.params.noise_width**2 / 12)


def test_continuous_kalman_gain_and_the_thesis_published_k():
    A, _B, C = reglab.load_lab("pendulum", "thesis").plant.analytic_linearization()
    N = np.array([[0.0], [1.0]])
    # The thesis's K is not a Kalman gain of this model: (3.5)'s (1,1) entry would need
    # (N R1 N^T)_11 = R2 (k1^2 - 2 k2) < 0.
    assert THESIS_K[0] ** 2 - 2 * THESIS_K[1] < 0
    # It is the control-form equation (3.10) solved with A where A^T belongs (R1/R2 = 100).
    S = solve_are(A, C.T, N.T, [[100.0]], [[1.0]])
    assert np.allclose((S @ C.T).ravel(), THESIS_K, atol=1e-4)
    slipped_P = S * 0.01
    residual = A @ slipped_P + slipped_P @ A.T + N @ N.T - slipped_P @ C.T @ C @ slipped_P / 0.01
    assert np.abs(residual).max() > 0.1, "the slipped solution does not satisfy the filter equation"
    # The correct gain for the same N and ratio, and its residual.
    design = kalman(reglab.load_lab("pendulum", "thesis").linearize("upright"), 1.0, 0.01, N=N)
    assert care_residual(A.T, C.T, N.T, [[1.0]], [[0.01]], design.covariance) < 1e-12
    assert np.allclose(design.gain.ravel(), [4.6429, 10.7781], atol=1e-4)
    assert np.all(design.poles.real < 0)
    assert np.all(np.linalg.eigvals(A - np.array(THESIS_K).reshape(2, 1) @ C).real < 0)


@pytest.mark.parametrize("params", ["thesis", "physical"])
def test_open_loop_mujoco_matches_the_analytic_ode(params):
    # J theta'' = (H/2) m g sin(theta) + U, from 0.5 rad off hanging, with a constant torque.
    lab = reglab.load_lab("pendulum", params)
    p = lab.params
    d = mujoco.MjData(lab.model)
    d.qpos[0], d.ctrl[0] = np.pi - 0.5, 0.3
    U, steps = 0.3, 5000
    times, thetas = [], []
    for _ in range(steps):
        mujoco.mj_step(lab.model, d)
        times.append(d.time)
        thetas.append(float(d.qpos[0]))

    def rhs(_, s):
        return [s[1], (p.H / 2 * p.m * p.g * np.sin(s[0]) + U) / p.J]

    ref = scipy.integrate.solve_ivp(
        rhs, (0, times[-1]), [np.pi - 0.5, 0.0], t_eval=times, rtol=1e-12, atol=1e-12, method="DOP853"
    )
    # RK4 at 1 ms: local error ~ (omega dt)^5, so ~1e-12 over 5 s even at omega = 3 rad/s.
    assert np.abs(np.array(thetas) - ref.y[0]).max() < 1e-8


def test_open_loop_energy_is_conserved():
    lab = reglab.load_lab("pendulum", "physical")
    physics = lab.physics()
    p = lab.params
    physics.data.qpos[:] = 2.5
    physics.data.qvel[:] = 0.7
    physics.forward()
    e0 = physics.energy()
    # Potential from the hinge (the centre of mass H/2 above it at cos theta) plus J w^2 / 2: the model's
    # own energy flag is off, and energy() must not depend on it.
    assert not physics.model.ptr.opt.enableflags & 2
    assert e0 == pytest.approx(p.m * p.g * p.H / 2 * np.cos(2.5) + p.J * 0.7**2 / 2, rel=1e-12)
    physics.step(10_000)
    assert abs(physics.energy() - e0) < 1e-9 * abs(e0)
    assert np.allclose(physics.tip_position(), [2 * np.sin(physics.angle()), 0, 2 * np.cos(physics.angle())])


@pytest.mark.parametrize("params", ["thesis", "physical"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_closed_loop_meets_the_spec(run_lab, params, seed):
    result = run_lab("pendulum", params, seed)
    failed = [row for row in result.spec if not row.passed]
    assert not failed, result.table()


@pytest.mark.parametrize("params", ["thesis", "physical"])
def test_nonlinear_static_error_is_the_fixed_point_of_the_loop(run_lab, params):
    # Noise-free, the run ends at the equilibrium of the nonlinear plant under the linear
    # controller and observer: solve it independently and compare.
    result = run_lab("pendulum", params, 0, noise_width=0.0)
    lab = reglab.load_lab("pendulum", params, {"noise_width": 0.0})
    ctrl = lab.task.default_controller(lab.scenario("balance"))
    p = lab.params
    c = p.H * p.m * p.g / 2
    r = 0.2

    def residual(theta):
        # Observer fixed point with y = theta: xpred = Ad xhat + Bd u, xhat = xpred + M (theta - C xpred).
        eye = np.eye(2)
        Mf, Ad, Bd, C, L, Lr = ctrl.filter_gain, ctrl.Ad, ctrl.Bd, ctrl.C, ctrl.L, ctrl.Lr
        # xhat = (I - Mf C)(Ad xhat + Bd u) + Mf theta, u = -L xhat + Lr r
        G = eye - Mf @ C
        xhat = np.linalg.solve(eye - G @ (Ad - Bd @ L), G @ Bd @ Lr @ [r] + Mf.ravel() * theta)
        u = (-L @ xhat + Lr @ [r])[0]
        return c * np.sin(theta) + u

    theta_eq = scipy.optimize.brentq(residual, 0.1, 0.3, xtol=1e-14)
    final = result.trajectory["state.theta"][-1]
    assert final == pytest.approx(theta_eq, abs=2e-5)
    if params == "physical":
        # The linear design promises theta = r; the nonlinear plant sits below it.
        assert r - theta_eq > 3e-4
