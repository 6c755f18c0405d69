"""Lab 6, the Furuta pendulum: the model two ways, the energies, the swing-up, the supervisor and the specs."""

from __future__ import annotations

import copy
import dataclasses
import functools
import math

import control
import mujoco
import numpy as np
import pytest
from reglab.analysis import OperatingPoint, linearize
from reglab.controllers.swingup import (
    BALANCE,
    SWING_UP,
    EnergySwingUp,
    LinearStateFeedback,
    RotaryPendulumEnergy,
    SwingUpSupervisor,
)
from reglab.labs.furuta import FurutaLab

import reglab
from reglab import Disturbance
from reglab.errors import ReglabError

SETS = ["thesis", "qube-servo-2"]


@functools.cache
def lab_for(params: str, **overrides) -> FurutaLab:
    return FurutaLab(params, overrides or None)


@functools.cache
def run(params: str, scenario: str, **overrides):
    """One run per set-up, shared between tests (read-only by convention)."""
    return reglab.run(lab_for(params, **overrides), scenario)


def analytic_upright(lab: FurutaLab, arm_rate: float = 0.0):
    """The full 3D model linearized at the upright, from the parameters (independent of the MJCF).

    ``M q'' = K q + e1 tau - D q'`` with the inertia about the vertical J0 =
    column + arm + m3 L2^2 + rod 3 about its own axis, and the centrifugal
    stiffness (J_B - J_axial) w0^2 of an arm turning at w0.
    """
    p = lab.params
    m3, L2, l3, g = p.pendulum_mass, p.arm_length, p.pendulum_length / 2, p.g
    JB = p.pendulum_inertia + m3 * l3**2
    J0 = p.column_inertia + p.arm_inertia + m3 * L2**2 + p.pendulum_axial_inertia
    M = np.array([[J0, m3 * L2 * l3], [m3 * L2 * l3, JB]])
    K = np.diag([0.0, m3 * g * l3 + (JB - p.pendulum_axial_inertia) * arm_rate**2])
    return M, K


def state_space(M, K, D=None, gain=1.0):
    Mi = np.linalg.inv(M)
    D = np.zeros((2, 2)) if D is None else D
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [Mi @ K, -Mi @ D]])
    return A, np.concatenate([np.zeros(2), gain * Mi[:, 0]])


# ------------------------------------------------------------------ the model
def test_thesis_rods_are_3_19_with_the_density():
    m = lab_for("thesis").model
    rho, w, L = 7700.0, 0.002, 1.0
    mass = rho * w**2 * L  # 0.0308 kg; the thesis's m = w^2 L (no density) would be 4e-6 kg
    for body in ("rod1", "rod2", "rod3"):
        assert m.body(body).mass[0] == pytest.approx(mass, rel=1e-12)
    # Rod 3 about its centre across the rod, and about its own axis (solid box); rod 2 about A.
    assert m.body("rod3").inertia[0] == pytest.approx(mass * (L**2 + w**2) / 12, rel=1e-12)
    assert m.body("rod3").inertia[2] == pytest.approx(mass * 2 * w**2 / 12, rel=1e-9)
    assert m.body("rod2").inertia[2] == pytest.approx(mass * (L**2 + w**2) / 12 + mass * L**2 / 4, rel=1e-12)
    assert m.opt.gravity[2] == -9.81
    # qpos are the thesis's states: upright at x2 = 0, rod 3's centre L3/2 above B.
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert np.allclose(d.site_xpos[m.site("G3").id] - d.site_xpos[m.site("B").id], [0, 0, 0.5])
    # x2 > 0 tilts rod 3 the way B moves when x1 grows (+y at x1 = 0), as in the 2D model.
    d.qpos[:] = [0.0, 0.1]
    mujoco.mj_forward(m, d)
    assert d.site_xpos[m.site("C").id][1] == pytest.approx(math.sin(0.1), rel=1e-12)


def test_mujoco_linearization_against_the_thesis_2d_model_and_the_explained_difference():
    lab = lab_for("thesis")
    mj = lab.linearize("upright")
    thesis = lab.plant.thesis_linear_model()
    A3, B3 = state_space(*analytic_upright(lab))
    scale_A, scale_B = np.abs(mj.A).max(), np.abs(mj.B).max()
    # The 2D model misses rod 1's and rod 3's axial inertia and the sections' w^2 terms:
    # a real but small difference, about w^2 / L^2 = 4e-6.
    gap_A = np.abs(mj.A - thesis.A).max() / scale_A
    gap_B = np.abs(mj.B - thesis.B).max() / scale_B
    assert 1e-6 < gap_A < 1e-5 and 1e-6 < gap_B < 1e-5
    # With those inertias added, analytic and MuJoCo agree to the central differences'
    # round-off (h = 1e-6: about 1e-10 relative).
    assert np.abs(mj.A - A3).max() / scale_A < 1e-9
    assert np.abs(mj.B.ravel() - B3).max() / scale_B < 1e-9
    # ...so the whole MuJoCo-2D difference is the one explained.
    assert np.abs((mj.A - thesis.A) - (A3 - thesis.A)).max() / scale_A < 1e-9
    # Same unstable pole to 1e-6: the 2D model is a good design model for this rod.
    unstable = max(np.linalg.eigvals(mj.A).real)
    assert unstable == pytest.approx(max(np.linalg.eigvals(thesis.A).real), rel=1e-5)


@pytest.mark.parametrize("arm_rate", [1.0, 3.0])
def test_a_turning_arm_changes_the_linearization_the_thesis_says_it_does_not(arm_rate):
    # The thesis: "x1 and x1' need not be zero".  x1' does matter: centrifugal stiffness.
    lab = lab_for("thesis")
    turning = linearize(
        lab.model, OperatingPoint(qpos=[0.0, 0.0], qvel=[arm_rate, 0.0], ctrl=[0.0]), sensors=["x1", "x2", "x3", "x4"]
    )
    A_turning, _ = state_space(*analytic_upright(lab, arm_rate))
    A_rest, _ = state_space(*analytic_upright(lab))
    assert np.abs(turning.A - A_turning).max() / np.abs(A_turning).max() < 1e-9
    # At 3 rad/s the pendulum's stiffness is 1.6 times the resting one.
    ratio = turning.A[3, 1] / A_rest[3, 1]
    p = lab.params
    l3 = p.pendulum_length / 2
    stiffening = (lab.plant.pendulum_pivot_inertia - p.pendulum_axial_inertia) * arm_rate**2
    assert ratio == pytest.approx(1 + stiffening / (p.pendulum_mass * p.g * l3), rel=1e-9)
    assert ratio > 1.05


@pytest.mark.parametrize("params", SETS)
def test_hanging_natural_frequency(params):
    # Small swings with the arm free: MuJoCo's linearization at the hanging point against
    # the analytic model (gravity restoring; for the QUBE with its damping and motor).
    lab = lab_for(params)
    p = lab.params
    M, K = analytic_upright(lab)
    if params == "thesis":
        plant = lab.linearize("hanging")
        A, _ = state_space(M, -K)
        # Undamped: omega^2 = m g l J0 / (J0 J_B - c^2), the pendulum slowed by the arm's recoil.
        omega = math.sqrt(K[1, 1] * M[0, 0] / np.linalg.det(M))
        assert max(np.linalg.eigvals(plant.A).imag) == pytest.approx(omega, rel=1e-9)
    else:
        plant = control.modred(lab.linearize("hanging"), elim_states=[4], method="matchdc", warn_unstable=False)
        R, k = p.motor_resistance, p.motor_constant
        A, _ = state_space(M, -K, np.diag([p.arm_damping + k * k / R, p.pendulum_damping]))
    got, want = np.linalg.eigvals(plant.A), np.linalg.eigvals(A)
    # Pair each analytic eigenvalue with the nearest of MuJoCo's (the double zero is
    # numerically split by round-off).
    assert max(np.abs(got - w).min() for w in want) < 1e-8 * np.abs(want).max()


@pytest.mark.parametrize("motor", ["plugin", "native"])
def test_qube_motor_is_the_dc_motor_ode(motor):
    lab = lab_for("qube-servo-2", motor=motor)
    m, p = lab.model, lab.params
    if motor == "plugin":
        assert m.actuator_plugin[0] >= 0 and m.actuator_dyntype[0] == mujoco.mjtDyn.mjDYN_NONE
    else:
        assert m.actuator_plugin[0] == -1 and m.actuator_dyntype[0] == mujoco.mjtDyn.mjDYN_DCMOTOR
    assert m.na == 1 and lab.states.names[-1] == "current"
    assert lab.inputs[0].unit == "V" and list(m.actuator_ctrlrange[0]) == [-10.0, 10.0]
    full = lab.linearize("upright")
    R, k, L, dt = p.motor_resistance, p.motor_constant, p.motor_inductance, p.timestep
    M, K = analytic_upright(lab)
    D = np.diag([p.arm_damping, p.pendulum_damping])
    # The current: L di/dt = V - R i - km x3, exactly, for both.
    assert full.A[4, 4] == pytest.approx(-R / L, rel=1e-8)
    assert full.A[4, 2] == pytest.approx(-k / L, rel=1e-8)
    assert full.B[4, 0] == pytest.approx(1 / L, rel=1e-8)
    # The torque k i on the arm: the plugin's exactly; the native actuator's (actearly)
    # with the current at the end of the step: k exp(-R dt / L) i plus a direct voltage path.
    _, torque_per_current = state_space(M, K, D, gain=k)
    if motor == "plugin":
        assert np.allclose(full.A[2:4, 4], torque_per_current[2:], rtol=1e-8)
        assert np.allclose(full.B[2:4, 0], 0.0, atol=1e-9)
    else:
        assert np.allclose(full.A[2:4, 4], math.exp(-R * dt / L) * torque_per_current[2:], rtol=1e-8)
        direct = (1 - math.exp(-R * dt / L)) / R * torque_per_current[2:]
        assert np.allclose(full.B[2:4, 0], direct, rtol=1e-8)
    # Current residualized: the torque kt (V - km x3) / R with both frictions, for both motors.
    reduced = lab.plant.balance_model()
    A, B = state_space(M, K, D + np.diag([k * k / R, 0.0]), gain=k / R)
    assert np.abs(reduced.A - A).max() / np.abs(A).max() < 1e-9
    assert np.abs(reduced.B.ravel() - B).max() / np.abs(B).max() < 1e-9


# ------------------------------------------------------------------ Quanser's model of the QUBE-Servo 2
# Quanser's published values, typed in here (not read from the lab): the QUBE-Servo 2 user manual's parameter
# table (motor, hub, arm, pendulum; the Qube-Servo 3 manual's Table 2.2 repeats the hub, arm and pendulum) and
# Quanser's QUBE-Servo 2 parameter file qube2_rotpen_param.m, which takes the arm's inertia as Mr Lr^2 / 12
# and the pendulum's as Mp Lp^2 / 12 about its centre.  Sources: the lab's page (docs/labs/furuta.md).
Q_RM, Q_KT, Q_KM = 8.4, 0.042, 0.042  # ohm, N m/A, V s/rad
Q_MR, Q_LR, Q_MP, Q_LP, Q_G = 0.095, 0.085, 0.024, 0.129, 9.81  # kg, m, kg, m, m/s^2
Q_JM, Q_JH = 4.0e-6, 0.6e-6  # rotor and hub, kg m^2 (in the manual, not in Quanser's pendulum model)
Q_JR, Q_JP = Q_MR * Q_LR**2 / 12, Q_MP * Q_LP**2 / 12  # kg m^2, as qube2_rotpen_param.m has them
#: Quanser's damping in that file, and reglab's (the QUBE initialization script's "determined by experiment").
Q_DR, Q_DP, REGLAB_DR, REGLAB_DP = 1.5e-3, 5e-4, 5e-4, 2e-5  # N m s/rad


def quanser_rotpen_upright(Jr: float, Jp: float, Dr: float, Dp: float):
    """Quanser's QUBE-Servo 2 linear model at the upright with the voltage input: ``(A, B, Jt)``.

    The courseware's formulas (as in its QUBE2_ROTPEN_ABCD_eqns.m): states (theta, alpha, theta', alpha'),
    alpha from upright counter-clockwise (reglab's x2 is -alpha), Jr the arm's inertia, Jp the pendulum's about
    its centre, then the motor's torque kt (V - km theta') / Rm.
    """
    mp, Lr, lp, g = Q_MP, Q_LR, Q_LP / 2, Q_G
    Jt = Jr * Jp + mp * lp**2 * Jr + Jp * mp * Lr**2
    A = np.array(
        [
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, mp**2 * lp**2 * Lr * g / Jt, -Dr * (Jp + mp * lp**2) / Jt, -mp * lp * Lr * Dp / Jt],
            [0.0, mp * g * lp * (Jr + mp * Lr**2) / Jt, -mp * lp * Lr * Dr / Jt, -Dp * (Jr + mp * Lr**2) / Jt],
        ]
    )
    B = np.array([0.0, 0.0, (Jp + mp * lp**2) / Jt, mp * lp * Lr / Jt])
    # The back-emf adds kt km / Rm to the arm's damping; then the input is the voltage (torque kt / Rm per volt).
    A[2:, 2] -= Q_KT * Q_KM / Q_RM * B[2:]
    return A, Q_KT / Q_RM * B, Jt


def qube_upright_in_quanser_states(lab: FurutaLab):
    """The lab's design model (MuJoCo's linearization, current residualized) with x2 -> alpha = -x2."""
    T = np.diag([1.0, -1.0, 1.0, -1.0])
    plant = lab.plant.balance_model()
    return T @ plant.A @ T, T @ plant.B.ravel()


def test_qube_is_quanser_linear_model_once_the_deliberate_differences_are_removed():
    # Given Quanser's arm inertia and damping, without the rotor and hub (column_inertia) and the pendulum's
    # inertia about its own axis, MuJoCo's 3D model is Quanser's linear model exactly (to the central differences'
    # round-off).
    lab = lab_for(
        "qube-servo-2",
        arm_inertia=Q_JR,
        column_inertia=0.0,
        pendulum_axial_inertia=0.0,
        arm_damping=Q_DR,
        pendulum_damping=Q_DP,
    )
    A, B = qube_upright_in_quanser_states(lab)
    A_q, B_q, _ = quanser_rotpen_upright(Q_JR, Q_JP, Q_DR, Q_DP)
    assert np.abs(A - A_q).max() / np.abs(A_q).max() < 1e-9
    assert np.abs(B - B_q).max() / np.abs(B_q).max() < 1e-9
    # The damping-free entries as published, to their 4 decimals, in the public QUBE initialization script
    # reglab takes its damping from (its LQR model: Jr = Mr Lr^2 / 12, states theta, theta', alpha, alpha').
    assert (A[2, 1], A[3, 1], B[2], B[3]) == pytest.approx((149.2751, 261.6091, 49.7275, 49.1493), abs=6e-5)


def test_qube_differs_from_quanser_by_the_arm_about_its_end_and_the_inertia_it_adds():
    lab = lab_for("qube-servo-2")
    A, B = qube_upright_in_quanser_states(lab)
    # The arm turns about its end: a uniform rod's inertia there is its centre's plus the parallel-axis term.
    arm = Q_MR * Q_LR**2 / 12 + Q_MR * (Q_LR / 2) ** 2
    assert arm == pytest.approx(Q_MR * Q_LR**2 / 3, rel=1e-12)
    # What reglab adds about the vertical: rotor Jm and hub Jh (the manual's), and the pendulum about its own
    # axis (a solid aluminium rod of the pendulum's mass and length: reglab's estimate).
    radius = math.sqrt(Q_MP / (2700.0 * math.pi * Q_LP))
    added = Q_JM + Q_JH + Q_MP * radius**2 / 2  # 4.86e-6 kg m^2
    assert added == pytest.approx(4.86e-6, abs=5e-9)
    # With that arm and those additions (and reglab's damping), Quanser's formulas give reglab's model exactly.
    A_q, B_q, Jt = quanser_rotpen_upright(arm + added, Q_JP, REGLAB_DR, REGLAB_DP)
    assert np.abs(A - A_q).max() / np.abs(A_q).max() < 1e-9
    assert np.abs(B - B_q).max() / np.abs(B_q).max() < 1e-9
    J0 = arm + added + Q_MP * Q_LR**2
    assert (J0, Jt) == pytest.approx((4.071e-4, 3.688e-8), rel=2e-4)  # the lab page's table
    # Against Quanser's QUBE-Servo 2 model (its Jr = Mr Lr^2 / 12, no additions), as the lab page states.
    A_p, B_p, Jt_p = quanser_rotpen_upright(Q_JR, Q_JP, REGLAB_DR, REGLAB_DP)
    assert Q_JR + Q_MP * Q_LR**2 == pytest.approx(2.306e-4, rel=2e-4)
    assert Jt / Jt_p == pytest.approx(2.75, abs=0.005)
    assert (A[2, 1], A[3, 1], B[2], B[3]) == pytest.approx((54.18, 167.62, 18.05, 17.84), abs=0.006)
    assert (A_p[2, 1], A_p[3, 1], B_p[2], B_p[3]) == pytest.approx((149.28, 261.61, 49.73, 49.15), abs=0.006)
    unstable, unstable_p = max(np.linalg.eigvals(A).real), max(np.linalg.eigvals(A_p).real)
    assert (unstable, unstable_p) == pytest.approx((12.49, 14.46), abs=0.006)
    # The arm's time constant under the motor's back-emf and the bearing: 0.57 s, against Quanser's 0.32 s.
    arm_damping = REGLAB_DR + Q_KT * Q_KM / Q_RM
    assert (J0 / arm_damping, (Q_JR + Q_MP * Q_LR**2) / arm_damping) == pytest.approx((0.573, 0.325), abs=5e-4)


# ------------------------------------------------------------------ energies
def mujoco_energies(m, d, q, v):
    """MuJoCo's own view of the apparatus at ``(q, v)``: its energy (its inertia tensors, the energy flag on),
    the momentum about the vertical from its mass matrix, and the pendulum's kinetic energy from the rod's
    body velocity: the independent side of the lab's closed-form energies."""
    d.qpos[:], d.qvel[:] = q, v
    mujoco.mj_forward(m, d)
    momentum = np.empty(m.nv)
    mujoco.mj_mulM(m, d, momentum, d.qvel)
    rod3 = m.body("rod3").id
    velocity = np.empty(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, m.site("G3").id, velocity, 0)
    w3, v3 = velocity[:3], velocity[3:]
    axis = d.xmat[rod3].reshape(3, 3)[:, 2]
    spin = w3 @ axis
    across = w3 - spin * axis
    J3, J3_axial = m.body_inertia[rod3][0], m.body_inertia[rod3][2]
    T3 = 0.5 * m.body_mass[rod3] * (v3 @ v3) + 0.5 * J3 * (across @ across) + 0.5 * J3_axial * spin**2
    return float(d.energy.sum()), float(momentum[0]), float(T3)


@pytest.mark.parametrize("params", SETS)
def test_energies_from_the_state_match_mujoco_and_the_controller_model(params):
    # The lab's derived energies are the closed-form model the swing-up uses; MuJoCo computes the same
    # quantities its own way (its inertia tensors, mass matrix and body velocities).
    lab = lab_for(params)
    m = copy.copy(lab.model)
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d = mujoco.MjData(m)
    hanging, _, _ = mujoco_energies(m, d, [0.0, math.pi], [0.0, 0.0])
    free_arm = dataclasses.replace(lab.task.energy_model(), measure="available")
    rng = np.random.default_rng(6)
    for _ in range(20):
        q, v = rng.uniform(-math.pi, math.pi, 2), rng.uniform(-6, 6, 2)
        energy, momentum, pendulum_kinetic = mujoco_energies(m, d, q, v)
        _, _, T3, V3, E, H, E_available, E_pendulum = lab.plant.energies(q, v)
        # MuJoCo's own energy, measured from hanging at rest; its momentum about the vertical.
        assert E == pytest.approx(energy - hanging, rel=1e-12, abs=1e-15)
        assert H == pytest.approx(momentum, rel=1e-12, abs=1e-15)
        assert T3 == pytest.approx(pendulum_kinetic, rel=1e-12, abs=1e-15)
        J0 = float(mujoco_upright_inertia(lab))
        assert E_available == pytest.approx(E - H**2 / (2 * J0), rel=1e-12, abs=1e-15)
        # The controller's model from the parameters is the same function of the state.
        potential, total, h, available, _ = free_arm.evaluate(np.concatenate([q, v]))
        assert (potential, total, h, available) == (V3, E, H, E_available)
        assert E_pendulum == pytest.approx(0.5 * lab.plant.pendulum_pivot_inertia * v[1] ** 2 + V3, rel=1e-12)
        # (3.18d) with w3 the whole angular velocity of rod 3 counts a spin about its own
        # axis that a slender rod does not have: J3 x3^2 cos^2 x2 / 2 too much.
        J3, J3_axial = lab.params.pendulum_inertia, lab.params.pendulum_axial_inertia
        spin = v[0] * math.cos(q[1])
        literal = T3 + 0.5 * (J3 - J3_axial) * spin**2
        m3, L2, l3 = lab.params.pendulum_mass, lab.params.arm_length, lab.params.pendulum_length / 2
        v_G3_squared = (L2 * v[0] + l3 * math.cos(q[1]) * v[1]) ** 2 + (l3 * v[0] * math.sin(q[1])) ** 2
        v_G3_squared += (l3 * math.sin(q[1]) * v[1]) ** 2
        assert literal == pytest.approx(0.5 * m3 * v_G3_squared + 0.5 * J3 * (v[0] ** 2 + v[1] ** 2), rel=1e-12)
    # Upright at rest the pendulum holds Er = 2 m g l (for the QUBE: 2 mp g lp = 0.0304 J).
    assert lab.plant.energies(np.zeros(2), np.zeros(2))[3] == pytest.approx(lab.plant.reference_energy, rel=1e-12)
    if params == "qube-servo-2":
        assert lab.plant.reference_energy == pytest.approx(2 * 0.024 * 9.81 * 0.129 / 2, rel=1e-12)


def mujoco_upright_inertia(lab) -> float:
    """J0 from MuJoCo: the (arm, arm) entry of the mass matrix with the pendulum upright, kg m^2."""
    d = mujoco.MjData(lab.model)
    mujoco.mj_forward(lab.model, d)
    full = np.zeros((lab.model.nv, lab.model.nv))
    mujoco.mj_fullM(lab.model, d, full)
    return float(full[0, 0])


def test_frictionless_open_loop_conserves_energy_momentum_and_the_available_energy():
    # Input off: E and H are conserved, so E_available is too -- a guard that waited for it
    # to fall below lowerElevel (as the thesis's does) would wait forever on this model.
    lab = lab_for("thesis")
    d = mujoco.MjData(lab.model)
    d.qpos[:], d.qvel[:] = [0.3, 2.0], [1.5, 0.0]
    rows = []
    for i in range(5000):
        mujoco.mj_step(lab.model, d)
        if i % 100 == 0:
            rows.append(lab.plant.energies(d.qpos.copy(), d.qvel.copy()))
    rows = np.array(rows)
    # RK4 at 1 ms over 5 s: drift about 1e-10 (measured 9e-11).
    for column in (4, 5, 6):
        assert np.ptp(rows[:, column]) < 1e-9 * abs(rows[0, column])
    assert np.ptp(rows[:, 3]) > 0.05  # the pendulum did swing


# ------------------------------------------------------------------ the spec
@pytest.mark.parametrize("params", SETS)
@pytest.mark.parametrize("scenario", ["swingup", "balance"])
def test_both_sets_meet_their_specs(params, scenario):
    result = run(params, scenario)
    failed = [row for row in result.spec if not row.passed]
    assert not failed, result.table()


def test_the_qube_on_the_native_dc_motor_meets_the_same_spec():
    # The cross-check: same physics, another integration of the current.
    plugin, native = run("qube-servo-2", "swingup"), run("qube-servo-2", "swingup", motor="native")
    assert native.passed, native.table()
    assert native.metrics["capture_time"] == pytest.approx(plugin.metrics["capture_time"], abs=0.05)


@pytest.mark.parametrize("params", SETS)
def test_swing_up_reaches_the_top_and_the_supervisor_catches_it(params):
    result = run(params, "swingup")
    tr = result.trajectory
    lab = lab_for(params)
    mode = tr["signal.mode"]
    catch = int(np.flatnonzero(mode == BALANCE)[0])
    assert np.all(mode[catch:] == BALANCE), "caught once, kept"
    # Swung up from hanging at rest by reversals at the input limit, and caught near the top
    # with a command within the limit.
    assert abs(tr["state.x2"][0]) == pytest.approx(math.pi)
    assert tr["signal.reversals"][catch] >= 3
    u = tr["signal.u_command"][:catch]
    limit = lab.params.input_limit
    assert np.all(np.isclose(np.abs(u), limit) | (u == 0.0)), "bang-bang: full input or off"
    assert abs(tr["derived.x2_wrapped"][catch]) < lab.params.controllerswitchvalue
    # The swing-up's energy reached Er before the catch.
    assert tr["signal.swingup_energy"][catch - 1] >= 0.9 * lab.plant.reference_energy
    assert result.metrics["upright_hold"] >= 5.0


@pytest.mark.parametrize("params", SETS)
def test_balance_survives_a_push_that_matters(params):
    result = run(params, "balance")
    tr = result.trajectory
    after = tr.time > 1.0
    # The push tips the pendulum past the 3 degree band (so the hold is earned), not past the fall angle.
    assert np.abs(tr["derived.x2_wrapped"][after]).max() > math.radians(3)
    assert np.all(tr["signal.mode"] == BALANCE)


def test_the_input_limit_is_checked_on_the_command_not_the_clamped_input():
    # A harder push makes the LQ ask for more than +-0.5 N m; the actuator clamps it.
    result = run("thesis", "balance", push=0.2)
    tr = result.trajectory
    assert np.abs(tr["input.drive"]).max() <= 0.5
    assert result.metrics["peak_command"] > 0.55
    failed = {row.name for row in result.spec if not row.passed}
    assert failed == {"peak_command"}, result.table()


@pytest.mark.parametrize(("params", "push"), [("thesis", 0.5), ("qube-servo-2", 0.03)])
def test_fall_back_to_swing_up_and_catch_again(params, push):
    lab = lab_for(params)
    base = lab.scenario("balance")
    scenario = dataclasses.replace(base, disturbances=(Disturbance("push", "pendulum", push, 1.0, 1.1),))
    tr = reglab.simulate(lab, scenario, lab.task.default_controller(scenario))
    mode, angle = tr["signal.mode"], tr["derived.x2_wrapped"]
    falls = np.flatnonzero(np.diff(mode) < 0) + 1
    catches = np.flatnonzero(np.diff(mode) > 0) + 1
    assert falls.size >= 1 and catches.size >= 1 and catches[-1] > falls[0]
    # It falls back exactly when |x2| passes fall_angle, and catches inside controllerswitchvalue.
    assert abs(angle[falls[0]]) > lab.params.fall_angle >= abs(angle[falls[0] - 1])
    assert abs(angle[catches[-1]]) < lab.params.controllerswitchvalue
    assert mode[-1] == BALANCE
    assert np.abs(angle[tr.time > tr.time[-1] - 3.0]).max() < math.radians(3)
    if params == "thesis":
        # The fall left more than upperElevel in the frictionless model: the guard braked it
        # back down (at the limit) before the catch, where waiting would never have ended.
        swinging = mode == SWING_UP
        Er = lab.plant.reference_energy
        assert tr["signal.swingup_energy"][swinging].max() > 1.1 * Er
        braking = swinging & (tr["signal.guard"] == 1) & (tr["signal.u_command"] != 0)
        assert np.count_nonzero(braking) > 0
        assert tr["signal.swingup_energy"][catches[-1]] < lab.params.upperElevel * Er


@pytest.mark.parametrize("params", SETS)
def test_the_thesis_text_taken_literally_does_not_swing_up(params):
    lab = lab_for(params)
    p, Er = lab.params, lab.plant.reference_energy
    good = lab.task.default_controller(lab.scenario("swingup"))
    literal = EnergySwingUp(
        lab.task.energy_model(),
        p.input_limit,
        p.switchvalue * Er,
        p.energymultiplier,
        p.upperElevel * Er,
        p.lowerElevel * Er,
        sample_time=p.control_period,
        literal=True,
    )
    supervisor = SwingUpSupervisor(
        literal,
        good.balance,
        p.controllerswitchvalue,
        p.fall_angle,
        input_limit=p.input_limit,
        hold=(0,),
        sample_time=p.control_period,
    )
    result = reglab.run(lab, "swingup", controller=supervisor)
    tr = result.trajectory
    assert result.metrics["capture_time"] == math.inf
    # The first push fills the total energy (mostly the turning arm) up to switchvalue while
    # the pendulum's potential energy stays below it: the input stops and never reverses.
    assert tr["signal.reversals"][-1] == 0
    assert tr["signal.total_energy"].max() >= p.switchvalue * Er
    assert tr["signal.potential_energy"].max() < p.switchvalue * Er
    assert np.abs(tr["derived.x2_wrapped"]).min() > math.radians(90), "never even above the horizontal"


# ------------------------------------------------------------------ the controller's logic
def _energy() -> RotaryPendulumEnergy:
    return RotaryPendulumEnergy(1.0, 0.5, 0.0, 0.2, 1.0, measure="pendulum")


def _y(angle, rate, arm_rate=0.0):
    return np.array([0.0, angle, arm_rate, rate])


def test_swing_up_levels_reversals_and_guard():
    # Er = 2 J; levels 0.1 J x2; guard 2.2 J / 2.0 J.
    swing = EnergySwingUp(_energy(), 1.0, 0.1, 2.0, 2.2, 2.0)
    r = np.zeros(0)
    # Hanging at rest: push at the limit.
    assert swing.step(0.0, _y(math.pi, 0.0), r)[0] == 1.0
    # Below the horizontal the pumping sign is that of -x4 cos x2 = +x4.
    assert swing.step(0.0, _y(math.pi - 0.2, 0.1), r)[0] == 1.0
    assert swing.level == 0.1 and swing.reversals == 0
    # Energy at the level: input off; then the swing turns (x4 changes sign): level doubled.
    E_level = swing.energy.evaluate(_y(math.pi - 0.5, 0.05))[3]
    assert E_level > 0.1
    assert swing.step(0.0, _y(math.pi - 0.5, 0.05), r)[0] == 0.0
    assert swing.step(0.0, _y(math.pi - 0.5, -0.05), r)[0] == -1.0
    assert swing.level == pytest.approx(0.2) and swing.reversals == 1
    # A turn without reaching the level keeps the level.
    swing.step(0.0, _y(math.pi - 0.1, 0.05), r)
    assert swing.level == pytest.approx(0.2) and swing.reversals == 2
    # Above the horizontal the sign flips with cos x2.
    swing.level[:] = 10.0  # one member: its level
    assert swing.step(0.0, _y(1.0, 0.5), r)[0] == -1.0
    # Guard: off at upperElevel (2.25 J >= 2.2), still off between the levels (2.06 J),
    # back on below lowerElevel (1.98 J < 2.0); no braking with friction to take energy out.
    assert swing.step(0.0, _y(0.0, 1.0), r)[0] == 0.0 and swing.guard
    assert swing.step(0.0, _y(0.0, 0.5), r)[0] == 0.0 and swing.guard
    assert swing.step(0.0, _y(0.3, 0.3), r)[0] != 0.0 and not swing.guard


def test_free_arm_guard_brakes_above_the_upper_level():
    free = RotaryPendulumEnergy(1.0, 0.5, 0.0, 0.2, 1.0, measure="available")
    swing = EnergySwingUp(free, 1.0, 0.1, 2.0, 2.2, 2.0)
    y = _y(0.0, 2.0)  # well above 2.2 J
    _, _, _, available, pumping = free.evaluate(y)
    assert available > 2.2
    u = swing.step(0.0, y, np.zeros(0))
    assert u[0] == -math.copysign(1.0, pumping), "brakes: the sign that lowers the available energy"


def test_supervisor_hysteresis():
    energy = _energy()
    swing = EnergySwingUp(energy, 1.0, 0.1, 2.0, 2.2, 2.0)
    balance = LinearStateFeedback([[0.0, -10.0, 0.0, -1.0]], wrap=(0, 1))
    sup = SwingUpSupervisor(swing, balance, 0.2, 0.6, input_limit=5.0, hold=(0,))
    r = np.zeros(0)
    sup.step(0.0, _y(0.5, 0.0), r)
    assert sup.mode == SWING_UP
    sup.step(0.0, _y(0.15, 0.0), r)
    assert sup.mode == BALANCE
    # Between the capture and the fall angle it keeps balancing...
    sup.step(0.0, _y(0.5, 0.0), r)
    assert sup.mode == BALANCE
    # ...falls back past fall_angle, and stays in swing-up until inside the capture angle again.
    sup.step(0.0, _y(0.7, 0.0), r)
    assert sup.mode == SWING_UP and sup.falls == 1
    sup.step(0.0, _y(0.5, 0.0), r)
    assert sup.mode == SWING_UP
    # A full turn later the pendulum is upright again (angles wrap).
    sup.step(0.0, _y(2 * math.pi + 0.1, 0.0), r)
    assert sup.mode == BALANCE and sup.captures == 2
    # No catch when the balance law would ask for more than the limit (|-10*0.1 - 1*8| > 5).
    sup.reset()
    sup.step(0.0, _y(0.1, 8.0), r)
    assert sup.mode == SWING_UP
    assert sup.signals()[1] in (1.0, -1.0, 0.0)


def test_supervisor_returns_the_unclamped_command():
    swing = EnergySwingUp(_energy(), 1.0, 0.1, 2.0, 2.2, 2.0)
    balance = LinearStateFeedback([[0.0, -100.0, 0.0, 0.0]], wrap=(1,))
    sup = SwingUpSupervisor(swing, balance, 0.2, 0.6)
    u = sup.step(0.0, _y(0.15, 0.0), np.zeros(0))
    assert u[0] == pytest.approx(15.0) and sup.signals()[1] == pytest.approx(15.0)


# ------------------------------------------------------------------ recording
def test_recording_shows_the_pendulum_energies_levels_mode_and_input(tmp_path):
    from rerun.chunk import RrdReader

    out = tmp_path / "furuta.rrd"
    reglab.run(lab_for("thesis"), "swingup", duration=4.0, out=out)
    entities = set(RrdReader(str(out)).store().schema().entity_paths())
    wanted = {
        "/world/rod1",
        "/world/rod2",
        "/world/rod3/rod3",
        "/signals/state/x1",
        "/signals/derived/x2_wrapped",
        "/signals/derived/E",
        "/signals/derived/V3",
        "/signals/signal/swingup_energy",
        "/signals/signal/switchvalue",
        "/signals/guide/upperElevel",
        "/signals/guide/lowerElevel",
        "/signals/signal/mode",
        "/signals/signal/u_command",
        "/signals/input/drive",
        "/signals/guide/peak_command_upper",
    }
    assert wanted <= entities, wanted - entities


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("overrides", "words"),
    [
        ({"lowerElevel": 1.2, "upperElevel": 1.1}, "lowerElevel"),
        ({"controllerswitchvalue": 0.7, "fall_angle": 0.6}, "fall_angle"),
        ({"control_period": 0.0025}, "whole multiple"),
        ({"swingup_energy": "total"}, "swingup_energy"),
        ({"pendulum_axial_inertia": 0.006}, "pendulum_axial_inertia"),
    ],
)
def test_bad_parameters_are_refused(overrides, words):
    with pytest.raises(ReglabError, match=words):
        FurutaLab("thesis", overrides)


def test_bad_controller_arguments_are_refused():
    energy = _energy()
    with pytest.raises(ReglabError, match="energymultiplier"):
        EnergySwingUp(energy, 1.0, 0.1, 0.5, 2.2, 2.0)
    with pytest.raises(ReglabError, match="lower_level"):
        EnergySwingUp(energy, 1.0, 0.1, 2.0, 2.0, 2.2)
    with pytest.raises(ReglabError, match="RotaryPendulumEnergy"):
        EnergySwingUp("energy", 1.0, 0.1, 2.0, 2.2, 2.0)
    with pytest.raises(ReglabError, match="measure"):
        RotaryPendulumEnergy(1.0, 0.5, 0.0, 0.2, 1.0, measure="total")
    with pytest.raises(ReglabError, match="capture_angle < fall_angle"):
        SwingUpSupervisor(EnergySwingUp(energy, 1.0, 0.1, 2.0, 2.2, 2.0), LinearStateFeedback([[1.0] * 4]), 0.6, 0.2)
    with pytest.raises(ReglabError, match="wrap"):
        LinearStateFeedback([[1.0] * 4], wrap=(4,))


@pytest.mark.parametrize(("params", "limit"), [("thesis", 0.112), ("qube-servo-2", 0.308)])
def test_linear_vs_nonlinear_about_hanging(params, limit):
    # The linear model about hanging holds (10 %) to about 0.11 rad on the thesis's light arm, 0.31 rad on the
    # QUBE; the error at small amplitude is second order (the swing is symmetric about hanging).
    result = reglab.run("furuta", "linear-vs-nonlinear", params=params)
    assert result.passed, result.table()
    assert result.metrics["amplitude_limit"] == pytest.approx(limit, rel=0.02)
    errors = dict(result.report["error_vs_amplitude"])
    assert errors[0.03] / errors[0.01] == pytest.approx(9.0, rel=0.15)


@pytest.mark.parametrize("params", SETS)
def test_a_runs_derived_energies_are_mujocos_at_each_sample(params):
    # A run's derived energies, every seventh sample, against MuJoCo's own energy and momentum there.
    lab = lab_for(params)
    traj = reglab.run(lab, "swingup", duration=3.0).trajectory
    m = copy.copy(lab.model)
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d = mujoco.MjData(m)
    hanging, _, _ = mujoco_energies(m, d, [0.0, math.pi], [0.0, 0.0])
    X, E, H = traj.values("state"), traj["derived.E"], traj["derived.H"]
    scale = np.abs(E).max()
    for i in range(0, len(traj), 7):
        energy, momentum, _ = mujoco_energies(m, d, X[i, :2], X[i, 2:4])
        assert abs(E[i] - (energy - hanging)) <= 1e-12 * scale
        assert abs(H[i] - momentum) <= 1e-12 * max(abs(momentum), 1e-3)


def test_the_balance_design_reports_python_controls_continuous_lq_gain_beside_its_own():
    # The continuous gain is a comparison, made when the design is asked for: python-control's lqr.
    from reglab.model.registry import load_lab

    lab = load_lab("furuta")
    p = lab.params
    design = lab.task.default_controller(lab.scenario(None)).design["balance"]
    Q1 = np.diag([p.q_arm, p.q_pendulum, p.q_arm_rate, p.q_pendulum_rate])
    K, _, _ = control.lqr(lab.plant.balance_model(), Q1, [[p.q_input]])
    np.testing.assert_allclose(design["L_continuous"], K, rtol=1e-8)
    assert not np.allclose(design["L"], K, rtol=1e-3)  # the sampled design is another gain
