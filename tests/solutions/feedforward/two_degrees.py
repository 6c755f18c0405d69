"""Exercise: feedforward from a reference model (thesis Lab 2) -- a worked solution."""

import control
import numpy as np
from reglab.controllers import SampledBlock


class MyFeedforward:
    """u = F (Gm r - y) + Ff r: the PID F works only on the error from the reference model Gm."""

    def __init__(self, lab):
        p = lab.params
        self.sample_time = h = p.control_period  # s
        s = control.tf("s")
        G = lab.task.design_model()  # the model: (10 s + 20) / (s^3 + 5 s^2 + 14 s + 24)
        F = p.kp + p.ki / s + p.kd * s / (p.tf * s + 1)  # the thesis's PID
        # Task 1: the reference model, a critically damped second-order step of wm rad/s.
        Gm = p.wm**2 / (s**2 + 2 * p.zeta_m * p.wm * s + p.wm**2)
        # Task 1: the feedforward Ff = Gm / G, so that Ff G = Gm and the loop sees no error on the model.
        # It is proper because Gm's relative degree (2) covers G's (2), stable because G's zero (-2) is.
        Ff = control.minreal(Gm / G, verbose=False)
        # Task 2: the plant holds u over each sample, so hand it the *average* of the continuous Ff r over
        # the sample rather than its value at the start: sample Ff / s, whose output is the integral of
        # Ff r, and difference it.  The reference is held between samples, so this is exact and causal.
        self.F, self.Gm, self.Ff_integral = (SampledBlock(control.ss(b), h) for b in (F, Gm, Ff / s))
        self.h = h
        self.low, self.high = (float(v[0]) for v in lab.input_limits)

    def reset(self):
        for block in (self.F, self.Gm, self.Ff_integral):
            block.reset()

    def step(self, t, y, r):
        reference = float(r[0])
        ym = self.Gm.step_scalar(reference)  # the output the loop should have
        block = self.Ff_integral
        start = block.step_scalar(reference)  # the integral of Ff r up to this sample
        end = float(block.C[0] @ block.x) + float(block.D[0, 0]) * reference  # ... and up to the next one
        u = self.F.step_scalar(ym - float(y[0])) + (end - start) / self.h
        return np.array([min(max(u, self.low), self.high)])
