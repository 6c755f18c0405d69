"""Exercise: feedforward from a reference model (thesis Lab 2) -- the template.

Fill in the parts marked TODO, then check it:

    reglab run feedforward --controller exercises/feedforward/two_degrees.py:MyFeedforward
"""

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
        # TODO (task 1): the reference model Gm (natural frequency p.wm rad/s, damping p.zeta_m).
        Gm = control.tf([1.0], [1.0])  # for now the loop follows r itself
        # TODO (task 1): the feedforward Ff from Gm and G.
        Ff = 0 * G  # for now no feedforward: the PID alone
        # Each block in state space, sampled with its input held (exact when the input is r, which is).
        self.F, self.Gm, self.Ff = (SampledBlock(control.ss(b), h) for b in (F, Gm, Ff))
        self.low, self.high = (float(v[0]) for v in lab.input_limits)

    def reset(self):
        for block in (self.F, self.Gm, self.Ff):
            block.reset()

    def step(self, t, y, r):
        reference = float(r[0])
        ym = self.Gm.step_scalar(reference)  # the output the loop should have
        # TODO (task 2): the plant holds u over the whole sample; what should Ff contribute to it?
        u = self.F.step_scalar(ym - float(y[0])) + self.Ff.step_scalar(reference)
        return np.array([min(max(u, self.low), self.high)])
