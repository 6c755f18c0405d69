"""Template: swing the Furuta pendulum up by energy control, catch it, balance it (thesis 3.7).

Fill in the parts marked TODO; the sheet is README.md beside this file.  As handed out, the swing-up
returns 0 and the switch never hands over, so the pendulum stays hanging and the check fails.
"""

import math

import numpy as np
from reglab.analysis import sampled_lq

SWING_UP, BALANCE = 0, 1


def wrap(angle):
    """An angle (rad) wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class MySwingUp:
    """Swing the pendulum up by energy control, catch it near the top, balance it with LQ state feedback."""

    outputs = ("x1", "x2", "x3", "x4")  # arm angle, pendulum angle from upright (wrapped), their rates
    inputs = ("drive",)  # torque on the arm (N m, thesis) or motor voltage (V, QUBE)
    # Recorded each sample: `mode` (1 = balance) is what the spec's capture_time reads, `u_command` its
    # peak_command; `swingup_energy` is drawn beside the lab's energies, with the line Er.
    signal_names = ("mode", "u_command", "swingup_energy")

    def __init__(self, lab):
        p = lab.params  # nominal values: `reglab check` varies the plant, not what you are told
        self.sample_time = p.control_period  # s
        self.u_max = p.input_limit  # N m or V

        # The apparatus, from the parameters (kg m^2, N m).
        m3, L2, l3 = p.pendulum_mass, p.arm_length, p.pendulum_length / 2
        self.J_B = lab.plant.pendulum_pivot_inertia  # the pendulum about its hinge B: J3 + m3 l3^2
        self.J_ax = p.pendulum_axial_inertia  # the pendulum about its own axis
        self.J0 = p.column_inertia + p.arm_inertia + m3 * L2**2 + self.J_ax  # about the vertical, pendulum upright
        self.c = m3 * L2 * l3  # coupling
        self.mgl = lab.plant.pendulum_mgl  # m3 g l3
        self.Er = 2.0 * self.mgl  # J: upright at rest, measured from hanging at rest

        # Which energy to pump: "available" (the free arm's, task 1) or "pendulum" (its own).
        # TODO (task 2): choose it per plant: does the arm keep its momentum over a swing?
        self.measure = "available"

        # TODO (task 1): your swing-up gain(s), in (N m or V) / J.
        self.k = 0.0

        # Balance: discrete LQ on MuJoCo's linearization at the upright, with the lab's weights (given).
        Q1 = np.diag([p.q_arm, p.q_pendulum, p.q_arm_rate, p.q_pendulum_rate])
        self.L = sampled_lq(lab.plant.balance_model(), Q1, [[p.q_input]], self.sample_time).gain.ravel()

        # The switch, with hysteresis (rad): catch inside capture_angle, give up outside fall_angle.
        self.capture_angle = 0.2
        self.fall_angle = 0.6
        self.reset()

    def reset(self):
        self.mode = SWING_UP
        self.x1_ref = 0.0  # rad: where the arm is held while balancing (set it at each catch)
        self.u = 0.0
        self.E = 0.0

    def energy(self, y):
        """``(E, dE/du)``: the energy to pump (J, 0 hanging at rest, Er upright at rest) and its rate per unit input."""
        x2, x4 = y[1], y[3]
        V = self.mgl * (1.0 + math.cos(x2))  # potential energy from hanging, J
        own = 0.5 * self.J_B * x4**2 + V  # the pendulum's own energy in the arm's frame (pre-lab question 1)
        if self.measure == "pendulum":
            return own, -x4 * math.cos(x2)  # dE/du up to a positive factor, the arm at rest (question 3)
        # TODO (task 1): the free arm's available energy E_tot - H^2 / (2 J0) and its dE/du (question 5),
        # with x3 = y[2].  Until then, the pendulum's own energy.
        return own, -x4 * math.cos(x2)

    def swing_up(self, y):
        """The swing-up input (N m or V) while the pendulum is far from upright."""
        self.E, _rate = self.energy(y)  # J, and dE/du
        # TODO (task 1): your swing-up rule, e.g. Åström and Furuta's u = sat(k (Er - E) sign(dE/du)),
        # saturated at u_max; mind the start at rest, where dE/du = 0.
        return 0.0

    def balance(self, y):
        """The LQ command about the upright (unclamped), the arm held at x1_ref (given)."""
        dx = np.array([y[0] - self.x1_ref, wrap(y[1]), y[2], y[3]])
        return float(-self.L @ dx)

    def step(self, t, y, r):
        # TODO (task 1): the switch with hysteresis, on the angle from upright abs(wrap(y[1])) (rad): to BALANCE
        # below capture_angle (set x1_ref to the arm's angle y[0] at the catch), back to SWING_UP above fall_angle.
        if self.mode == BALANCE:
            self.E = self.energy(y)[0]
            self.u = self.balance(y)
        else:
            self.u = self.swing_up(y)
        return self.u

    def signals(self):
        return np.array([float(self.mode), self.u, self.E])
