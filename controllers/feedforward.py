"""Feedforward from the reference (thesis 3.3): a PID on a reference model's error, plus ``Ff r``.

    u = F (Gm r - y) + Ff r,      Ff = Gm / G

Each block is a continuous state-space model run by :class:`SampledBlock` at the controller's
sample time: zero-order hold, exact for Gm and Ff (their input, a piecewise-constant reference, is
held between samples) and a first-order accurate emulation of F (whose input, the error, is not).
No block ever differentiates its input: a biproper Ff passes a step through its direct term.
Lab 2's blocks, why they work and what they measure: docs/labs/feedforward.md.
"""

from __future__ import annotations

import math
from typing import Any

import control
import numpy as np
from reglab.controllers.base import ControllerBase

from reglab.errors import ReglabError

__all__ = ["ReferenceFeedforward", "SampledBlock"]


class SampledBlock:
    """A continuous state-space block inside a controller sampled every ``h`` s.

    The block is discretized once (``control.c2d`` with ``method``, default ``"zoh"``: exact when the
    block's input is held between samples, as a piecewise-constant reference is).  Each sample,
    :meth:`step` returns the output ``C x + D u`` for this sample's input and advances the state.
    """

    def __init__(self, system: control.StateSpace, h: float, method: str = "zoh"):
        if not isinstance(system, control.StateSpace) or system.isdtime(strict=True):
            raise ReglabError("SampledBlock needs a continuous control.StateSpace")
        discrete = control.c2d(system, h, method=method)
        self.A, self.B = np.asarray(discrete.A, dtype=float), np.asarray(discrete.B, dtype=float)
        self.C, self.D = np.asarray(discrete.C, dtype=float), np.asarray(discrete.D, dtype=float)
        self.h = float(h)
        self.siso = system.ninputs == 1 and system.noutputs == 1
        # SISO fast path (the hot loop of a controller): vectors and a float instead of matrices.
        self._b, self._c, self._d = self.B[:, 0].copy(), self.C[0].copy(), float(self.D[0, 0])
        self.x = np.zeros(self.A.shape[0])

    def reset(self, x0: np.ndarray | None = None) -> None:
        self.x = np.zeros(self.A.shape[0]) if x0 is None else np.asarray(x0, dtype=float).copy()

    def step(self, u: Any) -> np.ndarray:
        """Output for this sample's input ``u``, then advance one sample."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        y = self.C @ self.x + self.D @ u
        self.x = self.A @ self.x + self.B @ u
        return y

    def step_scalar(self, u: float) -> float:
        """:meth:`step` for a SISO block with a float in and a float out."""
        y = float(self._c @ self.x) + self._d * u
        self.x = self.A @ self.x + self._b * u
        return y


class ReferenceFeedforward(ControllerBase):
    """PID ``F`` on the reference model's error, plus the feedforward ``Ff r``.

    ``u = F (Gm r - y) + Ff r``; with ``feedforward=False``, the PID alone, ``u = F (r - y)``.

    Parameters
    ----------
    F, Gm, Ff : control.StateSpace
        Continuous realizations of the PID, the reference model and the feedforward.
    sample_time : float
        Controller period, s.
    feedforward : bool
        Use Gm and Ff (True) or the PID alone (False).
    input_limits : (float, float)
        The plant input is clamped to them.  F's integrator has no anti-windup: keep the limits
        above what the loop needs (a reference step passes at once through Ff's direct term, or F's
        for the PID alone).
    """

    sample_time: float

    signal_names = ("model_output", "error", "feedback", "feedforward")

    def __init__(
        self,
        F: control.StateSpace,
        Gm: control.StateSpace,
        Ff: control.StateSpace,
        sample_time: float,
        *,
        feedforward: bool = True,
        input_limits: tuple[float, float] = (-math.inf, math.inf),
    ):
        self.sample_time = float(sample_time)
        self.systems = {"F": F, "Gm": Gm, "Ff": Ff}
        self.F, self.Gm, self.Ff = (SampledBlock(s, self.sample_time) for s in (F, Gm, Ff))
        self.use_feedforward = bool(feedforward)
        self.low, self.high = float(input_limits[0]), float(input_limits[1])
        self.reset()

    def reset(self) -> None:
        for block in (self.F, self.Gm, self.Ff):
            block.reset()
        self._last = (0.0, 0.0, 0.0, 0.0)

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> float:
        reference = float(r[0])
        if self.use_feedforward:
            model_output = self.Gm.step_scalar(reference)
            feedforward = self.Ff.step_scalar(reference)
        else:
            model_output, feedforward = reference, 0.0
        error = model_output - float(y[0])
        feedback = self.F.step_scalar(error)
        self._last = (model_output, error, feedback, feedforward)
        return min(max(feedback + feedforward, self.low), self.high)

    def signals(self) -> tuple[float, float, float, float]:
        """Gm r (r itself without feedforward), the error fed to F, F's output and Ff r."""
        return self._last

    @property
    def design(self) -> dict[str, Any]:
        design: dict[str, Any] = {
            "sample_time": self.sample_time,
            "discretization": "zoh",
            "feedforward": self.use_feedforward,
        }
        for name, system in self.systems.items():
            tf = control.tf(system)
            design[name] = {
                "num": np.asarray(tf.num[0][0], dtype=float),
                "den": np.asarray(tf.den[0][0], dtype=float),
                "A": np.asarray(system.A),
                "B": np.asarray(system.B),
                "C": np.asarray(system.C),
                "D": np.asarray(system.D),
            }
        return design
