"""Lab 5, the five-bar robot arm: kinematics two ways, the thesis's H against the exact Jacobian, MuJoCo's
constrained dynamics against first principles, the closed loop against a linear model, the spec, singular
configurations and the workspace's one-line errors."""

from __future__ import annotations

import collections
import dataclasses
import functools
import math
import re

import mujoco
import numpy as np
import pytest
from reglab.controllers import PID
from reglab.controllers.task_space import (
    JacobianTaskSpacePID,
    ThesisTaskSpacePID,
    closed_chain_jacobian,
    damped_inverse,
    thesis_matrix,
)
from reglab.labs.fivebar import (
    FiveBarLab,
    angles_from_tip,
    assemble,
    loop_points,
    reduced_inertia,
    tip_from_angles,
    tip_gain,
    workspace_annulus,
)
from rerun.chunk import RrdReader

import reglab
from reglab import Reference
from reglab.errors import ReglabError

SETS = ("thesis", "desk")
CONTROLLERS = ("thesis", "jacobian")
SCENARIOS = ("reach", "waypoints")


@functools.cache
def lab_of(params: str, **overrides) -> FiveBarLab:
    return FiveBarLab(params, overrides or None)


@functools.cache
def run(params: str, scenario: str, controller: str = "thesis", **overrides):
    """One run per set-up, shared between tests (read-only by convention)."""
    return reglab.run(FiveBarLab(params, {"controller": controller, **overrides}), scenario)


def run_with_reference(params: str, target, controller: str = "jacobian", duration: float | None = None):
    """The reach scenario's start with another target, bypassing the lab's workspace check on purpose."""
    lab = FiveBarLab(params, {"controller": controller})
    base = lab.scenario("reach")
    lab.scenarios["custom"] = dataclasses.replace(
        base, name="custom", reference=Reference(tuple(target)), duration=duration or base.duration
    )
    return lab, reglab.run(lab, "custom")


def cross(a, b) -> float:
    """z component of a x b for 2-vectors."""
    return float(a[0] * b[1] - a[1] * b[0])


def points_of(qpos, lab) -> np.ndarray:
    """``[x1, y1, x2, y2, x3, y3]`` from the analytic kinematics."""
    pts = loop_points(qpos, lab.params.L1, lab.params.L2)
    return np.concatenate([pts["p1"], pts["p2"], pts["tip1"]])


def tips_in_workspace(L1: float, L2: float, n_radius: int = 5, n_angle: int = 7) -> list[tuple[float, float]]:
    inner, outer = workspace_annulus(L1, L2)
    return [
        (r * math.cos(a), r * math.sin(a))
        for r in np.linspace(inner, outer, n_radius)
        for a in np.linspace(-math.pi, math.pi, n_angle, endpoint=False) + 0.3
    ]


def mujoco_tip_jacobian(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """d(tip)/d(v1, v2) from MuJoCo's site Jacobians, the elbows eliminated through the connect constraint."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    jac = {}
    for site in ("tip1", "tip2"):
        jacp = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jacp, None, model.site(site).id)
        jac[site] = jacp[:2]
    driven, elbows = [0, 2], [1, 3]  # dofs v1, e1, v2, e2
    constraint = jac["tip1"] - jac["tip2"]
    elbow_per_driven = -np.linalg.solve(constraint[:, elbows], constraint[:, driven])
    return jac["tip1"][:, driven] + jac["tip1"][:, elbows] @ elbow_per_driven


# ------------------------------------------------------------------------------------------ kinematics
@pytest.mark.parametrize("params", SETS)
@pytest.mark.parametrize("branch", ["left", "right"])
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_assembled_start_closes_the_loop_exactly(params, branch, scenario):
    lab = lab_of(params, branch=branch)
    L1, L2 = lab.params.L1, lab.params.L2
    # A moving start too: the elbow rates must keep the loop closed.
    scen = lab.scenario(scenario)
    moving = dataclasses.replace(scen, initial_state={**scen.initial_state, "v1_dot": 0.3, "v2_dot": -0.2})
    qpos, qvel = np.split(lab.initial_state(moving), 2)
    pts = loop_points(qpos, L1, L2)
    # (3.16e, f) at the assembled tip, to rounding (a few ulps of L^2).
    for p in (pts["p1"], pts["p2"]):
        assert abs(np.sum((pts["tip1"] - p) ** 2) - L2**2) < 1e-13 * L2**2
    assert np.linalg.norm(pts["tip1"] - pts["tip2"]) < 1e-14 * (L1 + L2)
    # MuJoCo agrees: the equality's position and velocity residuals are ~0 at t = 0.
    m, d = lab.model, mujoco.MjData(lab.model)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert rows.sum() == 3
    assert np.abs(d.efc_pos[rows]).max() < 1e-14 * (L1 + L2)
    assert np.abs(d.efc_vel[rows]).max() < 1e-13 * (L1 + L2)
    # The start is where the scenario says (the reach start, or the square's first corner).
    expected = [lab.params.start_x, lab.params.start_y] if scenario == "reach" else lab.task.square_corners()[0]
    assert np.allclose(d.site("tip1").xpos[:2], expected, atol=1e-12)


@pytest.mark.parametrize("params", SETS)
@pytest.mark.parametrize("branch", ["left", "right"])
def test_forward_and_inverse_kinematics_round_trip(params, branch):
    L1, L2 = lab_of(params).params.L1, lab_of(params).params.L2
    other = "right" if branch == "left" else "left"
    for x, y in tips_in_workspace(L1, L2):
        v1, v2 = angles_from_tip(x, y, L1, L2, branch)
        assert np.allclose(tip_from_angles(v1, v2, L1, L2, branch), [x, y], atol=1e-12)
        p1 = L1 * np.array([math.cos(v1), math.sin(v1)])
        p2 = L1 * np.array([math.cos(v2), math.sin(v2)])
        tip = np.array([x, y])
        side = cross(p2 - p1, tip - p1)
        assert np.sign(side) == (1 if branch == "left" else -1)
        # With L2 >= L1, "left" is driven link 1 counterclockwise of the base-to-tip line.
        assert np.sign(cross(tip, p1)) == (1 if branch == "left" else -1)
        # The other solution of (3.16) is the mirror image in the line through the elbows.
        mirror = tip_from_angles(v1, v2, L1, L2, other)
        u = (p2 - p1) / np.linalg.norm(p2 - p1)
        reflected = p1 + 2 * ((tip - p1) @ u) * u - (tip - p1)
        assert np.allclose(mirror, reflected, atol=1e-12)


def test_rhombus_other_solution_is_the_folded_tip_where_h_lies():
    # L1 = L2: the second solution of (3.16) is the tip on the base for every v1, v2.  There the
    # true Jacobian is zero (the tip cannot move), MuJoCo agrees, and the thesis's H is regular.
    lab = lab_of("thesis")
    for v1, v2 in [(2.0, 0.7), (1.2, -0.4), (3.0, 1.0)]:
        tip = tip_from_angles(v1, v2, 1.0, 1.0, "right")
        assert np.allclose(tip, 0.0, atol=1e-15)
        qpos = assemble(v1, v2, 1.0, 1.0, "right")
        y = points_of(qpos, lab)
        assert np.abs(closed_chain_jacobian(y)).max() < 1e-15
        assert np.abs(mujoco_tip_jacobian(lab.model, qpos)).max() < 1e-9
        assert abs(np.linalg.det(thesis_matrix(y))) == pytest.approx(abs(math.sin(v1 - v2)), rel=1e-12)


@pytest.mark.parametrize("params", SETS)
@pytest.mark.parametrize("branch", ["left", "right"])
def test_closed_chain_jacobian_three_ways_and_the_thesis_matrix(params, branch):
    lab = lab_of(params, branch=branch)
    L1, L2 = lab.params.L1, lab.params.L2
    gains = []
    for x, y in tips_in_workspace(L1, L2, 4, 5):
        v = np.array(angles_from_tip(x, y, L1, L2, branch))
        qpos = assemble(*v, L1, L2, branch)
        pts = points_of(qpos, lab)
        J = closed_chain_jacobian(pts)
        # 1. Central differences of the analytic forward kinematics (error ~ h^2 = 1e-12 relative).
        h = 1e-6
        fd = np.column_stack(
            [
                (tip_from_angles(*(v + h * e), L1, L2, branch) - tip_from_angles(*(v - h * e), L1, L2, branch))
                / (2 * h)
                for e in np.eye(2)
            ]
        )
        assert np.allclose(J, fd, atol=1e-8 * L1)
        # 2. MuJoCo's site Jacobians with the elbows eliminated through the constraint.
        assert np.allclose(J, mujoco_tip_jacobian(lab.model, qpos), atol=1e-10 * L1)
        # 3. The thesis's H: the same matrix up to the scalar K1 = rho^2 / (rho^2 + L2^2 - L1^2).
        H = thesis_matrix(pts)
        K1 = tip_gain(math.hypot(x, y), L1, L2)
        assert np.allclose(J, K1 * H, atol=1e-12 * L1)
        gains.append(K1)
        # H's columns are the tip's directions: perpendicular to the outer link that stays put.
        assert abs(H[:, 0] @ (pts[4:6] - pts[2:4])) < 1e-12 and abs(H[:, 1] @ (pts[4:6] - pts[0:2])) < 1e-12
    if L1 == L2:
        assert np.allclose(gains, 1.0, atol=1e-12), "the rhombus: J = H exactly, the thesis's K1 = 1"
    else:
        # The thesis's "constant gain" varies fourfold across the desk arm's workspace.
        assert min(gains) < 0.25 and max(gains) > 0.85


@pytest.mark.parametrize("params", SETS)
def test_analytic_kinematics_match_mujoco_sites_over_a_run(params):
    result = run(params, "waypoints", "jacobian")
    traj = result.trajectory
    lab = lab_of(params)
    pts = loop_points(traj.values("state")[:, :4], lab.params.L1, lab.params.L2)
    measured = traj.values("output")  # noise-free sensors: MuJoCo's site positions
    analytic = np.column_stack([pts["p1"], pts["p2"], pts["tip1"]])
    assert np.abs(measured - analytic).max() < 1e-12 * (lab.params.L1 + lab.params.L2)


# ------------------------------------------------------------------------------------------- dynamics
@pytest.mark.parametrize("params", SETS)
@pytest.mark.parametrize("at", ["start", "target"])
def test_mujoco_linearization_against_first_principles(params, at):
    lab = lab_of(params)
    p = lab.params
    plant = lab.linearize(at)
    qpos = lab.operating_point(at).qpos
    # Acceleration of v1, v2 per unit torque = M^-1 of the closed chain's kinetic energy (boxes of
    # uniform density).  MuJoCo's soft constraint (solimp d = 0.9999) lets it err by about 1 - d.
    M = reduced_inertia(qpos, p.L1, p.L2, p.width, p.density)
    B = np.asarray(plant.B)[[4, 6]]
    assert np.allclose(B, np.linalg.inv(M), rtol=0, atol=1e-4 * np.abs(np.linalg.inv(M)).max())
    # The tip rows of C are the open chain's site Jacobian: d tip1 / d(v1, e1, v2, e2).
    v1, e1 = qpos[0], qpos[1]
    s1, s2 = p.L2 * np.sin(v1 + e1), p.L2 * np.cos(v1 + e1)
    expected = np.array([[-p.L1 * np.sin(v1) - s1, -s1, 0, 0], [p.L1 * np.cos(v1) + s2, s2, 0, 0]])
    assert np.allclose(np.asarray(plant.C)[4:6, :4], expected, atol=1e-8)
    # Eigenvalues: two rigid-body double integrators (~0) and the constraint's two critically damped
    # pairs at -1 / timeconst = -500 1/s (solref = "0.002 1").
    eig = np.sort(np.linalg.eigvals(np.asarray(plant.A)).real)
    assert np.allclose(eig[:4], -500.0, rtol=0.02)
    assert np.abs(eig[4:]).max() < 0.01


@pytest.mark.parametrize("params", SETS)
def test_small_step_closed_loop_matches_the_linear_model(params):
    # A move of 1 % of the reach: the loop should be the linear one, the double integrator
    # p'' = J M^-1 J^-1 F at the start under the same discrete PIDs, the plant held over each sample.
    lab = lab_of(params)
    p = lab.params
    start = np.array([p.start_x, p.start_y])
    step = 0.01 * (p.L1 + p.L2) * np.array([1.0, -0.5])
    _, result = run_with_reference(params, start + step)
    traj = result.trajectory
    qpos = lab.operating_point("start").qpos
    J = closed_chain_jacobian(points_of(qpos, lab))
    A = J @ np.linalg.solve(reduced_inertia(qpos, p.L1, p.L2, p.width, p.density), np.linalg.inv(J))
    h = p.control_period
    pids = [PID(p.K2, p.K2 / p.Ti, p.K2 * p.Td, sample_time=h, tf=p.Tf) for _ in range(2)]
    pos, vel, model = start.copy(), np.zeros(2), []
    target = start + step
    for _ in range(len(traj)):
        model.append(pos.copy())
        accel = A @ np.array([pids[k].update(target[k], pos[k]) for k in range(2)])
        pos, vel = pos + vel * h + accel * h * h / 2, vel + accel * h
    tip = np.column_stack([traj["derived.tip_x"], traj["derived.tip_y"]])
    # What is left is the nonlinearity (J, M change over the move), O(step / reach) = 1 % of the step.
    assert np.abs(tip - np.array(model)).max() < 0.01 * np.linalg.norm(step)
    # And the PID's zero makes the tip overshoot by about a fifth of the move, as the lab's page says.
    progress = (tip - start) @ step / (step @ step)
    assert 0.15 < progress.max() - 1 < 0.25


def test_triple_pole_rule_gives_the_parameter_sets_gains():
    for params, omega in (("thesis", 2.5), ("desk", 8.0)):
        lab = lab_of(params)
        rule = lab.plant.triple_pole_gains(omega)
        assert lab.params.K2 == pytest.approx(rule["K2"], rel=0.005)  # the sets round K2
        assert lab.params.Ti == pytest.approx(rule["Ti"]) and lab.params.Td == pytest.approx(rule["Td"])
        p = lab.params
        masses = np.linalg.eigvalsh(reduced_inertia(lab.operating_point("start").qpos, p.L1, p.L2, p.width, p.density))
        for m in masses:
            poles = np.roots([m, rule["K2"] * rule["Td"], rule["K2"], rule["K2"] / rule["Ti"]])
            assert np.all(poles.real < 0)
        heavy = np.roots([masses[-1], rule["K2"] * rule["Td"], rule["K2"], rule["K2"] / rule["Ti"]])
        assert np.allclose(heavy, -omega, atol=1e-3 * omega)  # a triple root: differences ~ eps^(1/3)


# ------------------------------------------------------------------------------------------- the spec
@pytest.mark.parametrize("params", SETS)
@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_both_controllers_meet_the_spec(params, scenario, controller):
    result = run(params, scenario, controller)
    assert result.passed, result.table()
    # Inside the workspace neither the damped inverse nor the torque scaling ever engages.
    assert result.metrics["damped_fraction"] == 0.0 and result.metrics["saturated_fraction"] == 0.0
    # Every target of the scenario was reached and held (waypoints: four corners).
    assert result.metrics["final_error"] < 1e-3


@pytest.mark.parametrize("params", SETS)
def test_loop_violation_on_every_physics_step(params):
    # Replay the recorded torques through a fresh MjData, one physics step at a time: the runner's
    # samples are reproduced and the loop stays closed between samples too.
    result = run(params, "waypoints", "jacobian")
    traj = result.trajectory
    lab = lab_of(params)
    m, d = lab.model, mujoco.MjData(lab.model)
    qpos, qvel = np.split(lab.initial_state(lab.scenario("waypoints")), 2)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    k = round(result.sample_time / m.opt.timestep)
    states = traj.values("state")
    visited = np.empty((len(traj) - 1, k, 4))
    for i, u in enumerate(traj.values("input")[:-1]):
        d.ctrl[:] = u
        for j in range(k):
            mujoco.mj_step(m, d)
            visited[i, j] = d.qpos
        mujoco.mj_forward(m, d)
        assert np.allclose(np.concatenate([d.qpos, d.qvel]), states[i + 1], rtol=0, atol=1e-9)
    pts = loop_points(visited.reshape(-1, 4), lab.params.L1, lab.params.L2)
    violation = np.linalg.norm(pts["tip1"] - pts["tip2"], axis=1)
    assert violation.max() < 1e-4 / 100, "two orders of magnitude inside the spec"
    # The derived column (analytic kinematics of the true state) is MuJoCo's own site distance.
    for row in range(0, len(traj), 97):
        d.qpos[:] = states[row, :4]
        mujoco.mj_kinematics(m, d)
        gap = np.linalg.norm(d.site("tip1").xpos - d.site("tip2").xpos)
        assert abs(traj["derived.loop_violation"][row] - gap) < 1e-14 * (lab.params.L1 + lab.params.L2)


def test_controllers_coincide_on_the_rhombus_and_differ_by_k1_otherwise():
    thesis, jacobian = run("thesis", "reach", "thesis"), run("thesis", "reach", "jacobian")
    scale = np.abs(thesis.trajectory.values("input")).max()
    assert np.abs(thesis.trajectory.values("input") - jacobian.trajectory.values("input")).max() < 1e-9 * scale
    # On the desk arm one sample of each from the same state: the torques differ by exactly K1.
    lab = lab_of("desk")
    p = lab.params
    qpos = lab.operating_point("target").qpos
    y, r = points_of(qpos, lab), np.array([p.start_x, p.start_y])
    args = (p.control_period, p.K2, p.Ti, p.Td)
    u_h = ThesisTaskSpacePID(*args, Tf=p.Tf).step(0.0, y, r)
    u_j = JacobianTaskSpacePID(*args, Tf=p.Tf).step(0.0, y, r)
    assert np.allclose(u_h, tip_gain(np.hypot(*y[4:6]), p.L1, p.L2) * u_j, rtol=1e-12)
    assert np.abs(u_h - u_j).max() > 0.2 * np.abs(u_j).max()


def test_right_branch_is_the_mirror_labelling_of_the_left():
    # Same tip, links swapped: the tip's path is the same and M1 on one branch is M2 on the other.
    left, right = run("desk", "reach", "thesis"), run("desk", "reach", "thesis", branch="right")
    for axis in ("tip_x", "tip_y"):
        assert np.allclose(left.trajectory[f"derived.{axis}"], right.trajectory[f"derived.{axis}"], atol=1e-12)
    # To the soft constraint's few-1e-8 m, which the solver resolves slightly differently per labelling.
    scale = np.abs(left.trajectory["input.M1"]).max()
    assert np.allclose(left.trajectory["input.M1"], right.trajectory["input.M2"], rtol=0, atol=1e-5 * scale)
    assert np.all(right.trajectory["derived.branch"] == -1) and np.all(right.trajectory["signal.det_H"] > 0)


# ---------------------------------------------------------------------------------- singular configurations
def test_damped_inverse_is_exact_away_from_singularities_and_bounded_near_them():
    regular = np.array([[1.0, 0.2], [0.1, 0.9]])
    inverse, lam, _, _ = damped_inverse(regular, 0.05)
    assert lam == 0.0 and np.allclose(inverse, np.linalg.inv(regular), rtol=1e-14)
    for s_min in (1e-3, 1e-6, 0.0):
        matrix = np.array([[1.0, 0.0], [0.0, s_min]])
        inverse, lam, *_ = damped_inverse(matrix, 0.05)
        assert lam > 0
        # The largest gain of M^T (M M^T + lambda^2)^-1 is at most 1 / (2 lambda).
        assert np.linalg.norm(inverse, 2) <= 1 / (2 * lam) + 1e-12
    # Continuous at the threshold: just below it the damping is tiny.
    _, lam, *_ = damped_inverse(np.diag([1.0, 0.05 * (1 - 1e-9)]), 0.05)
    assert lam < 1e-5


@pytest.mark.parametrize("controller_class", [ThesisTaskSpacePID, JacobianTaskSpacePID])
def test_controllers_at_an_exactly_singular_configuration(controller_class):
    # The thesis arm stretched straight up: both elbows at (0, 1), the tip at (0, 2); H has two equal
    # columns and J does not exist.  The torques stay finite and inside the actuators' range.
    lab = lab_of("thesis")
    p = lab.params
    low, high = lab.input_limits
    ctrl = controller_class(p.control_period, p.K2, p.Ti, p.Td, Tf=p.Tf, torque_limits=(low, high))
    y = np.array([0.0, 1.0, 0.0, 1.0, 0.0, 2.0])
    for t in (0.0, 0.01):
        u = ctrl.step(t, y, np.array([0.3, 1.6]))
        assert np.all(np.isfinite(u)) and np.all(u <= high) and np.all(u >= low)
    names = ctrl.signal_names
    assert ctrl.damped_samples == 2 and ctrl.first_damped_time == 0.0
    assert ctrl.signals()[names.index("damping")] > 0 and ctrl.signals()[names.index("det_H")] == 0.0
    # Near (not at) the singularity the plain inverse would ask for torques far past the range.
    y_near = np.array([-1e-4, 1.0, 1e-4, 1.0, 0.0, 2.0])
    plain = np.linalg.solve(ctrl.task_matrix(y_near), p.K2 * np.array([0.3, -0.4]))
    assert np.abs(plain).max() > 100 * high.max()


def test_closed_loop_pushed_to_the_rim_degrades_gracefully_and_reports():
    # A target 1 mm inside the desk arm's outer rim (outside the lab's workspace, so built by hand):
    # the arm stretches into the singularity, the damped inverse takes over, the torques stay bounded,
    # the loop stays closed, and the run says so.
    lab, result = run_with_reference("desk", (0.0, 0.349))
    m = result.metrics
    assert m["damped_fraction"] > 0.05 and m["min_rcond"] < 0.01
    assert m["peak_torque"] <= lab.params.torque_limit
    assert m["peak_loop_violation"] < 1e-4
    # Stretched straight, the driven links cross over (the branches meet at the rim): the spec flags it.
    assert m["branch_changes"] > 0 and not result.passed
    # The thesis's heavy arm, pushed the same way, also leans on the torque limit: reported too.
    _, flipped = run_with_reference("thesis", (0.0, 1.999), controller="thesis")
    assert flipped.metrics["branch_changes"] > 0 and flipped.metrics["saturated_fraction"] > 0
    assert flipped.metrics["peak_torque"] <= lab_of("thesis").params.torque_limit
    assert flipped.metrics["peak_loop_violation"] < 1e-4


# ------------------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("params", "overrides", "words"),
    [
        ("thesis", {"target_x": 3.0}, "outside the arm's workspace"),
        ("thesis", {"target_x": 0.0, "target_y": 0.05}, "outside the arm's workspace"),
        ("thesis", {"start_y": 2.5}, "the start (start_x, start_y)"),
        ("thesis", {"start_y": 1.2, "target_x": 0.05, "target_y": -1.2}, "passes"),
        ("thesis", {"square_y": 0.0, "square_side": 0.1}, "corner 1 of the square"),
        ("thesis", {"square_y": 0.0, "square_side": 0.15}, "passes"),
        ("desk", {"target_x": 0.5}, "outside the arm's workspace"),
        ("thesis", {"L1": 1.2}, "L2 >= L1"),
        ("thesis", {"time_bound": 9.0}, "shorter than dwell"),
        ("thesis", {"width": 0.6}, "slender"),
        ("thesis", {"branch": "up"}, "one of left, right"),
    ],
)
def test_bad_input_is_one_line_before_the_run(params, overrides, words):
    with pytest.raises(ReglabError) as info:
        FiveBarLab(params, overrides)
    message = str(info.value)
    assert words in message and "\n" not in message


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"K2": -1.0}, "K2 = -1.0 is not accepted"),
        ({"Td": math.nan}, "Td = nan is not accepted"),
        ({"Ti": 0.0}, "Ti = 0.0 is not accepted"),
        ({"Tf": -0.1}, "Tf = -0.1 is not accepted"),
        ({"dls_threshold": 1.5}, "dls_threshold = 1.5 is not accepted"),
        ({"max_damping_ratio": 0.0}, "max_damping_ratio = 0.0 is not accepted"),
        ({"torque_limits": (np.zeros(2), np.ones(2))}, "torque_limits must bracket zero"),
    ],
)
def test_task_space_pid_refuses_bad_settings(kwargs, words):
    settings = {"sample_time": 0.01, "K2": 1.0, "Ti": 1.0, "Td": 0.1, **kwargs}
    with pytest.raises(ReglabError, match=re.escape(words)) as info:
        ThesisTaskSpacePID(**settings)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("call", "words"),
    [
        (lambda: tip_from_angles(0.0, math.pi, 1.0, 0.9, "left"), "the loop cannot close"),
        (lambda: tip_from_angles(0.4, 0.4, 1.0, 1.0, "left"), "both elbows at one point"),
        (lambda: angles_from_tip(0.0, 2.5, 1.0, 1.0, "left"), "outside the reachable annulus"),
        (lambda: angles_from_tip(0.0, 1.0, 1.0, 1.0, "up"), "use one of left, right"),
    ],
)
def test_kinematics_refuse_what_has_no_solution(call, words):
    with pytest.raises(ReglabError, match=words) as info:
        call()
    assert "\n" not in str(info.value)


def test_start_must_close_the_loop():
    lab = lab_of("thesis")
    scen = lab.scenario("reach")
    with pytest.raises(ReglabError, match="does not close the loop"):
        lab.initial_state(dataclasses.replace(scen, initial_state={**scen.initial_state, "e1": 0.0}))
    with pytest.raises(ReglabError, match="unknown state"):
        lab.initial_state(dataclasses.replace(scen, initial_state={"x3": 0.0}))
    with pytest.raises(ReglabError, match="from the base"):  # the folded rhombus: tip on the base
        lab.initial_state(dataclasses.replace(scen, initial_state={"v1": 0.3, "v2": 0.3 + math.pi}))


def test_command_line_refuses_a_target_outside_the_workspace(capsys, tmp_path):
    from reglab.cli.commands import main

    out = tmp_path / "never.rrd"
    code = main(["run", "fivebar", "--set", "target_x=2.5", "--out", str(out)])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and "outside the arm's workspace" in err
    assert not out.exists()


# -------------------------------------------------------------------------------------------- recording
def test_recording_shows_linkage_path_targets_errors_torques_violation_and_det_h(tmp_path):
    path = tmp_path / "fivebar.rrd"
    result = reglab.run(FiveBarLab("desk"), "waypoints", out=path)
    n = len(result.trajectory)
    rows, static = collections.Counter(), {}
    for chunk in RrdReader(str(path)).stream():
        if chunk.is_static:
            static.setdefault(chunk.entity_path, []).append(chunk)
        else:
            rows[chunk.entity_path] += chunk.num_rows
    for body in ("link1", "outer1", "link2", "outer2"):
        assert rows[f"/world/{body}"] == n  # 100 Hz control, 100 frames/s: every sample
    for entity in ("/world/tip", "/world/target", "/world/loop"):
        assert rows[entity] == n
    for column in (
        "signal/ex",
        "signal/ey",
        "signal/det_H",
        "input/M1",
        "input/M2",
        "derived/loop_violation",
        "derived/tip_error",
        "derived/branch",
    ):
        assert rows[f"/signals/{column}"] == n
    assert {"/world/tip_path", "/world/targets", "/world/workspace", "/world/link1/link1"} <= set(static)
    # The static path is the true tip's, and the targets are the square's corners.
    batch = static["/world/targets"][0].to_record_batch()
    column = next(c for c in batch.schema.names if c.endswith("Points3D:positions"))
    corners = np.array(batch.column(column).to_pylist()[0])[:, :2]
    lab = lab_of("desk")
    assert np.allclose(corners, lab.task.square_corners()[[1, 2, 3, 0]], atol=1e-6)
    batch = static["/world/tip_path"][0].to_record_batch()
    column = next(c for c in batch.schema.names if c.endswith("LineStrips3D:strips"))
    strip = np.array(batch.column(column).to_pylist()[0][0])
    assert strip.shape == (n, 3)
    assert np.allclose(strip[:, 0], result.trajectory["derived.tip_x"], atol=1e-6)
