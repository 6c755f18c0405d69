"""Worked solution: energy swing-up (Åström and Furuta's law), a switch with hysteresis, LQ balance.

The swing-up law is u = sat(k (Er - E) sign(dE/du)): E is the energy the pendulum can use, Er its
value upright at rest, and dE/du (its rate of change per unit input) picks the sign that pumps.  For
the pendulum's own energy on an arm at rest, sign(dE/du) = -sign(x4 cos x2), so the law is Åström
and Furuta's sat(k (E - Er) sign(x4 cos x2)).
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
        # Which energy to pump: "available" if the arm keeps its momentum over a swing (the frictionless thesis
        # arm), "pendulum" (its own) if friction and the motor's back-emf stop it sooner (the QUBE: 0.57 s against
        # a 0.59 s swing).  The same choice as the lab's own, p.swingup_energy, on both sets.
        damping = p.arm_damping  # N m s/rad
        if p.drive == "dcmotor":
            damping += p.motor_constant**2 / p.motor_resistance  # back-emf: torque kt (V - km x3) / Rm
        arm_time_constant = self.J0 / damping if damping > 0 else math.inf  # s
        swing_period = 2 * math.pi * math.sqrt(self.J_B / self.mgl)  # s, small swings about B
        self.measure = "available" if arm_time_constant > swing_period else "pendulum"

        # Swing-up gain: the input saturates until E is within 1/30 of Er ((N m or V) / J).
        self.k = 30.0 * self.u_max / self.Er

        # Balance: discrete LQ on MuJoCo's linearization at the upright, with the lab's weights (given).
        Q1 = np.diag([p.q_arm, p.q_pendulum, p.q_arm_rate, p.q_pendulum_rate])
        self.L = sampled_lq(lab.plant.balance_model(), Q1, [[p.q_input]], self.sample_time).gain.ravel()

        # The switch, with hysteresis (rad): catch inside capture_angle, give up outside fall_angle.
        self.capture_angle = 0.2
        self.fall_angle = 0.6
        self.reset()

    def reset(self):
        self.mode = SWING_UP
        self.x1_ref = 0.0  # rad: where the arm is held while balancing (set at each catch)
        self.u = 0.0
        self.E = 0.0

    def energy(self, y):
        """``(E, dE/du)``: the energy to pump (J, 0 hanging at rest, Er upright at rest) and its rate per unit input."""
        x2, x3, x4 = y[1], y[2], y[3]
        s, co = math.sin(x2), math.cos(x2)
        V = self.mgl * (1.0 + co)  # potential energy from hanging, J
        if self.measure == "pendulum":
            # The pendulum's own energy in the arm's frame; with the arm at rest dE/dt = -c x1'' x4 cos(x2),
            # and x1'' has the sign of u: -x4 cos(x2) is dE/du up to a positive factor.
            return 0.5 * self.J_B * x4**2 + V, -x4 * co
        # Free arm: the total energy E_tot and the angular momentum H about the vertical are conserved with u = 0,
        # dE_tot/dt = u x3, dH/dt = u.  H^2 / (2 J0) stays locked in the rotation; the rest is available.
        m11 = self.J0 + (self.J_B - self.J_ax) * s * s  # inertia about the vertical
        m12 = self.c * co
        total = 0.5 * (m11 * x3**2 + self.J_B * x4**2) + m12 * x3 * x4 + V
        H = m11 * x3 + m12 * x4
        return total - H**2 / (2.0 * self.J0), x3 - H / self.J0

    def swing_up(self, y):
        """u = sat(k (Er - E) sign(dE/du)); a kick at the limit when at rest (dE/du = 0)."""
        self.E, rate = self.energy(y)
        if rate == 0.0:
            return self.u_max
        return float(np.clip(self.k * (self.Er - self.E) * np.sign(rate), -self.u_max, self.u_max))

    def balance(self, y):
        """The LQ command about the upright (unclamped), the arm held at x1_ref (given)."""
        dx = np.array([y[0] - self.x1_ref, wrap(y[1]), y[2], y[3]])
        return float(-self.L @ dx)

    def step(self, t, y, r):
        angle = abs(wrap(y[1]))
        if self.mode == BALANCE and angle > self.fall_angle:
            self.mode = SWING_UP  # fallen: pump again
        if self.mode == SWING_UP and angle < self.capture_angle:
            # Catch only if the LQ law, holding the arm where it is, starts within the input limit.
            previous, self.x1_ref = self.x1_ref, y[0]
            if abs(self.balance(y)) <= self.u_max:
                self.mode = BALANCE
            else:
                self.x1_ref = previous
        if self.mode == BALANCE:
            self.E = self.energy(y)[0]
            self.u = self.balance(y)
        else:
            self.u = self.swing_up(y)
        return self.u

    def signals(self):
        return np.array([float(self.mode), self.u, self.E])
