"""Exercise: linearize the four-tank process where it is needed (thesis chapter 4) -- the template.

Fill in the parts marked TODO, then check it:

    reglab run tanks --scenario far --controller exercises/linearization/scheduled_tanks.py:MyScheduledTanks
"""

import control
import numpy as np
from reglab.analysis import sampled_kalman, sampled_lq, static_prefilter, zoh


def operating_point(p, levels):
    """The pump voltages u0 (V) and all four levels x0 (m) at rest with x1, x2 = levels.

    At rest every tank drains what flows in: a_i sqrt(2 g x_i) = inflow_i.  The lower tanks' inflows are
    linear in u, so u0 solves a 2x2 system; then the upper tanks' levels follow from their own inflow.
    """
    # TODO (task 1): u0 from the lower tanks' balance (a 2x2 linear system), then x3 and x4.
    return None


def linearization(p, x0):
    """A (1/s) and B (m/(V s)) of the tanks at the levels x0, from d/dx a sqrt(2 g x) = a g / sqrt(2 g x)."""
    # TODO (task 2): the Jacobians of the four level equations with respect to the levels and the pumps.
    return None


class MyScheduledTanks:
    """LQ on a Kalman observer, designed on the model linearized at the operating point the reference asks for."""

    def __init__(self, lab):
        self.p = lab.params  # nominal values
        # Until tasks 1 and 2 are done: the lab's own operating point x0 (for the pumps at pump1_op,
        # pump2_op) and the lab's linearization there, whatever the reference.
        self.lab_point = (lab.plant.u0, lab.plant.x0)
        self.lab_model = lab.linearize("x0")
        self.sample_time = self.p.control_period  # s
        self.C = np.eye(4)[:2]  # x1, x2 are measured
        self.low, self.high = lab.input_limits
        self.reset()

    def reset(self):
        self.reference = None  # the reference the design is for, m
        self.x_predicted_absolute = None  # the observer's prediction of the four levels, m

    def redesign(self, r):
        """Linearize at the operating point that holds the lower levels at r, and design there."""
        p, h = self.p, self.sample_time
        self.u0, self.x0 = operating_point(p, r) or self.lab_point
        A, B = linearization(p, self.x0) or (np.asarray(self.lab_model.A), np.asarray(self.lab_model.B))
        plant = control.ss(A, B, self.C, np.zeros((2, 2)))
        self.Ad, self.Bd = zoh(plant, h)
        self.L = sampled_lq(plant, p.q_level * np.eye(2), p.q_pump * np.eye(2), h, M=self.C).gain
        self.Lr = static_prefilter(control.ss(self.Ad, self.Bd, self.C, 0, h), self.L, M=self.C)
        noise_variance = p.noise_width**2 / 12  # m^2
        self.M = sampled_kalman(plant, R1=p.process_noise * np.eye(4), R2=noise_variance * np.eye(2), dt=h).filter_gain
        self.reference = np.array(r, dtype=float)

    def step(self, t, y, r):
        if self.reference is None or not np.array_equal(r, self.reference):
            self.redesign(r)  # a new reference: a new operating point, a new linear model, a new design
        if self.x_predicted_absolute is None:
            self.x_predicted_absolute = self.x0.copy()
        x_predicted = self.x_predicted_absolute - self.x0  # deviation from this design's operating point
        x_hat = x_predicted + self.M @ (y - self.x0[:2] - self.C @ x_predicted)
        self.state_estimate = self.x0 + x_hat
        u = np.clip(self.u0 - self.L @ x_hat + self.Lr @ (r - self.x0[:2]), self.low, self.high)
        self.x_predicted_absolute = self.x0 + self.Ad @ x_hat + self.Bd @ (u - self.u0)
        return u
