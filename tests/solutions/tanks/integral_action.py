"""Exercise: integral action for the four-tank process (thesis Lab 4) -- a worked solution."""

import control
import numpy as np
from reglab.analysis import discrete_lq, sampled_cost, sampled_kalman, static_prefilter, zoh


class MyTankControl:
    """LQ state feedback with integral action on a Kalman observer, around the operating point x0."""

    def __init__(self, lab):
        p = lab.params  # nominal values only: under `reglab check` the true tanks differ
        h = self.sample_time = p.control_period  # s
        self.x0, self.u0 = lab.plant.x0, lab.plant.u0  # operating point: levels (m), pump voltages (V)
        plant = lab.linearize("x0")  # deviations from (x0, u0): 4 levels, 2 pumps, 2 measured levels
        self.Ad, self.Bd = zoh(plant, h)
        self.C = np.asarray(plant.C)
        n, ny = 4, 2

        # The observer: a discrete Kalman filter, random inflows on every level, the sensors' variance.
        noise_variance = p.noise_width**2 / 12  # m^2, uniform noise of width w
        kalman = sampled_kalman(plant, R1=p.process_noise * np.eye(n), R2=noise_variance * np.eye(ny), dt=h)
        self.M = kalman.filter_gain

        # Task 1: the plant augmented with the integrated level errors q[k+1] = q[k] + h (r - y), and the
        # sampled LQ cost on levels and pumps plus h * Wi on q.
        Qd, Q2d, Nd = sampled_cost(plant, p.q_level * np.eye(ny), p.q_pump * np.eye(2), h, M=self.C)
        Wi = 0.1 * np.eye(ny)  # 1/(m^2 s^2): slow enough that the pumps stay inside their range
        Aa = np.block([[self.Ad, np.zeros((n, ny))], [-h * self.C, np.eye(ny)]])
        Ba = np.vstack([self.Bd, np.zeros((ny, 2))])
        gain = discrete_lq(
            Aa,
            Ba,
            np.block([[Qd, np.zeros((n, ny))], [np.zeros((ny, n)), h * Wi]]),
            Q2d,
            N=np.vstack([Nd, np.zeros((ny, 2))]),
            dt=h,
        ).gain
        self.L, self.Li = gain[:, :n], gain[:, n:]
        # The prefilter of the level feedback alone: the integrators then only remove what is left.
        self.Lr = static_prefilter(control.ss(self.Ad, self.Bd, self.C, 0, h), self.L, M=self.C)
        self.low, self.high = lab.input_limits
        self.reset()

    def reset(self):
        self.x_predicted = np.zeros(4)  # deviation from x0, m
        self.q = np.zeros(2)  # integrated level error, m s

    def step(self, t, y, r):
        dy = y - self.x0[:2]
        x_hat = self.x_predicted + self.M @ (dy - self.C @ self.x_predicted)
        self.state_estimate = self.x0 + x_hat
        unclamped = self.u0 - self.L @ x_hat - self.Li @ self.q + self.Lr @ (r - self.x0[:2])
        u = np.clip(unclamped, self.low, self.high)
        # Integrate the measured error only while no pump is at a limit (conditional integration).
        if np.array_equal(u, unclamped):
            self.q += self.sample_time * (r - y)
        self.x_predicted = self.Ad @ x_hat + self.Bd @ (u - self.u0)
        return u
