"""Task-space PD through the TRANSPOSE of the closed-chain Jacobian: tau = J^T (Kp e - Kd v_tip).

Fill in the parts marked TODO (see exercises/fivebar/README.md), then run
    reglab check fivebar exercises/fivebar/jacobian_transpose.py --task reach
"""

import numpy as np
from reglab.controllers.task_space import closed_chain_jacobian
from reglab.labs.fivebar import loop_points, reduced_inertia


class JacobianTranspose:
    """A spring Kp and a damper Kd pulling the tip to the target, their force mapped to torques by J^T."""

    outputs = ("x1", "y1", "x2", "y2", "x3", "y3")  # elbow 1, elbow 2, tip; m
    references = ("x_ref", "y_ref")  # tip target, m
    inputs = ("M1", "M2")  # driven-link torques, N m
    signal_names = ("Fx", "Fy", "vx", "vy", "s_min")  # tip force (N), tip velocity (m/s), J's smaller gain (m/rad)

    def __init__(self, lab):
        self.signal_units = {"Fx": "N", "Fy": "N", "vx": "m/s", "vy": "m/s", "s_min": "m/rad"}
        p = lab.params  # NOMINAL values: reglab check varies the plant behind the controller's back
        self.sample_time = lab.control_period  # s
        # Task-space inertia Lambda = (J M^-1 J^T)^-1 (kg) at the home pose (the reach's start): the mass
        # the tip "feels" in each direction there.
        qpos = lab.plant.qpos_at_tip(p.start_x, p.start_y)  # rad
        pts = loop_points(qpos, p.L1, p.L2)
        J = closed_chain_jacobian(np.concatenate([pts["p1"], pts["p2"], pts["tip1"]]))  # m/rad
        M = reduced_inertia(qpos, p.L1, p.L2, p.width, p.density)  # kg m^2
        Lam = np.linalg.inv(J @ np.linalg.solve(M, J.T))  # kg
        self.heaviest = float(np.linalg.eigvalsh(Lam)[-1])  # kg
        # TODO (task 1): choose the tip stiffness and damping from self.heaviest and a bandwidth omega (rad/s)
        # that settles well inside p.time_bound; compute them from p, not as numbers, so task 3 works too.
        self.Kp = 0.0  # N/m
        self.Kd = 0.0  # N s/m
        self.Ki = 0.0  # N/(m s): optional integral (there is no gravity and no friction here)
        self.Tf = 2.0 * self.sample_time  # s: low-pass on the differenced tip velocity
        self.reset()

    def reset(self):
        self.previous = None  # the last measured tip, m
        self.v_tip = np.zeros(2)  # filtered tip velocity, m/s
        self.integral = np.zeros(2)  # integral of the tip error, m s
        self._signals = (0.0,) * 5

    def step(self, t, y, r):
        tip = np.asarray(y[4:6], dtype=float)  # m
        if self.previous is not None:
            raw = (tip - self.previous) / self.sample_time  # m/s
            a = self.Tf / (self.Tf + self.sample_time)
            self.v_tip = a * self.v_tip + (1.0 - a) * raw
        self.previous = tip
        e = np.asarray(r, dtype=float) - tip  # tip error, m
        self.integral += e * self.sample_time
        F = self.Kp * e - self.Kd * self.v_tip + self.Ki * self.integral  # N: the force wanted at the tip
        J = closed_chain_jacobian(np.asarray(y, dtype=float))  # m/rad, from the measured points
        self._signals = (F[0], F[1], self.v_tip[0], self.v_tip[1], np.linalg.svd(J, compute_uv=False)[-1])
        # TODO (task 1): map the tip force F (N) to the two driven torques (N m) through J (virtual work).
        tau = np.zeros(2)  # N m
        return tau

    def signals(self):
        return self._signals

    @property
    def design(self):
        return {
            "Lambda_heaviest": self.heaviest,  # kg
            "Kp": self.Kp,  # N/m
            "Kd": self.Kd,  # N s/m
            "Ki": self.Ki,  # N/(m s)
            "Tf": self.Tf,  # s
            "sample_time": self.sample_time,  # s
        }
