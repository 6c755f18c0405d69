"""Linearization of MuJoCo models: against analytic models, and continuous against discrete."""

from __future__ import annotations

import control
import mujoco
import numpy as np
import pytest
import scipy.linalg
from reglab.analysis import OperatingPoint, ReglabError, linearize, linearize_discrete

import reglab


@pytest.mark.parametrize("params", ["thesis", "physical"])
@pytest.mark.parametrize("at", ["upright", "hanging"])
def test_pendulum_matches_the_analytic_model(params, at):
    lab = reglab.load_lab("pendulum", params)
    plant = lab.linearize(at)
    A, B, C = lab.plant.analytic_linearization(at)
    # Central differences: truncation O(h^2) with h = 1e-6, round-off ~1e-10.
    assert np.allclose(plant.A, A, atol=1e-8)
    assert np.allclose(plant.B, B, atol=1e-8)
    assert np.allclose(plant.C, C, atol=1e-8)
    assert np.allclose(plant.D, 0, atol=1e-8)
    assert list(plant.state_labels) == ["theta", "theta_dot"]
    assert list(plant.input_labels) == ["torque"]
    assert list(plant.output_labels) == ["theta"]


def test_discrete_linearization_is_the_sampled_continuous_model():
    lab = reglab.load_lab("pendulum", "physical")
    continuous = lab.linearize("upright")
    for dt in (0.001, 0.01):
        discrete = lab.linearize("upright", dt=dt)
        exact = control.c2d(continuous, dt, method="zoh")
        assert discrete.dt == pytest.approx(dt)
        # MuJoCo's semi-implicit Euler step (used for the RK4 model, see the
        # docstring) differs from the exact ZOH map by O(dt^2) per step; over
        # dt/timestep steps that is O(dt * timestep).
        assert np.abs(discrete.A - exact.A).max() < 2 * 7.4 * dt * 1e-3
        assert np.abs(discrete.B - exact.B).max() < 2 * 0.75 * dt * 1e-3


def test_discrete_dt_that_is_not_a_multiple_of_the_timestep():
    lab = reglab.load_lab("pendulum", "physical")
    discrete = lab.linearize("upright", dt=0.0025)  # 3 steps of 0.000833 s
    exact = control.c2d(lab.linearize("upright"), 0.0025)
    assert discrete.dt == pytest.approx(0.0025)
    assert np.abs(discrete.A - exact.A).max() < 1e-4


BALL_PENDULUM = """
<mujoco>
  <option timestep="1e-4" integrator="Euler"/>
  <worldbody>
    <body name="bob" pos="0 0 1">
      <joint name="ball" type="ball"/>
      <geom type="capsule" fromto="0 0 0 0 0 -1" size="0.05" mass="1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="tx" joint="ball" gear="1 0 0 0 0 0"/>
    <motor name="ty" joint="ball" gear="0 1 0 0 0 0"/>
  </actuator>
  <sensor><ballquat name="q" joint="ball"/></sensor>
</mujoco>
"""


def test_ball_joint_continuous_agrees_with_transition_fd():
    # nq = 4 (a quaternion) but nv = 3: the tangent-space perturbation is what makes this work.
    model = mujoco.MjModel.from_xml_string(BALL_PENDULUM)
    tilt = np.array([np.cos(0.15), np.sin(0.15), 0.0, 0.0])  # 0.3 rad about x
    point = OperatingPoint(qpos=tilt, qvel=[0.0, 0.2, 0.0])
    continuous = linearize(model, point)
    discrete = linearize_discrete(model, point)
    dt = model.opt.timestep
    assert continuous.nstates == 6
    # Euler: A_d = I + dt A + O(dt^2).
    assert np.abs((discrete.A - np.eye(6)) / dt - continuous.A).max() < 1e-2
    assert np.abs(discrete.B / dt - continuous.B).max() < 1e-2
    # Hanging straight down is stable: the linearization's gravity block is negative definite.
    down = linearize(model, OperatingPoint(qpos=[1.0, 0.0, 0.0, 0.0]))
    stiffness = down.A[3:5, 0:2]
    assert np.all(np.linalg.eigvals(stiffness).real < 0)


def test_linearization_does_not_touch_the_model():
    lab = reglab.load_lab("pendulum")
    before = (lab.model.opt.integrator, lab.model.opt.timestep, lab.model.opt.disableflags)
    lab.linearize("upright", dt=0.01)
    lab.linearize("upright")
    assert (lab.model.opt.integrator, lab.model.opt.timestep, lab.model.opt.disableflags) == before


def test_bad_operating_points_and_steps_are_refused():
    lab = reglab.load_lab("pendulum")
    with pytest.raises(ReglabError, match="qpos must have 1 entries"):
        linearize(lab.model, OperatingPoint(qpos=[0.0, 1.0]))
    with pytest.raises(ReglabError, match=r"unknown operating point 'sideways'.*upright, hanging"):
        lab.linearize("sideways")
    with pytest.raises(ReglabError, match=r"dt = .* is not accepted; use a number in"):
        lab.linearize("upright", dt=-1.0)
    with pytest.raises(ReglabError, match="unknown sensor"):
        linearize(lab.model, sensors=["nope"])


def test_eigenvalues_of_the_upright_pendulum():
    # sqrt(H m g / (2 J)) = sqrt(0.75 g) for the uniform 2 m rod.
    for params, g in (("thesis", 1.0), ("physical", 9.81)):
        eig = np.sort(np.linalg.eigvals(reglab.load_lab("pendulum", params).linearize("upright").A).real)
        assert eig == pytest.approx([-np.sqrt(0.75 * g), np.sqrt(0.75 * g)], rel=1e-8)
    hanging = reglab.load_lab("pendulum").linearize("hanging").A
    assert scipy.linalg.norm(hanging - np.array([[0.0, 1.0], [-0.75, 0.0]])) < 1e-8
