"""A discrete PID controller with the features a real loop needs.

    u = kp (b r - y) + ki integral(r - y) dt + kd d/dt (c r - y)_f,     clamped to [u_min, u_max]

* **setpoint weighting** ``b`` (proportional) and ``c`` (derivative): with the
  default ``c = 0`` the derivative acts on the measurement only, so a
  reference step gives no derivative kick;
* **derivative filter**: the derivative term passes a first-order low-pass of
  time constant ``tf`` (s), i.e. ``kd s / (tf s + 1)``; it is discretized by
  the backward difference, which is stable for every ``tf >= 0``;
* **anti-windup** by back-calculation (Åström & Hägglund): the integrator is
  driven by ``kt (u_applied - u_unclamped)`` as well as by the error, so it
  stops growing while the output saturates; ``kt`` defaults to ``1 / sqrt(Ti Td)``
  (or ``1 / Ti`` for PI), the usual choice;
* **output saturation** at ``[u_min, u_max]``;
* **bumpless reset**: ``reset(u0=...)`` sets the integrator so that the next
  output equals ``u0`` exactly, for switching a loop on, or from another
  controller, without a jump.

The integral uses forward Euler (the integral of the error over a sample is
``h e[k]``), as in Åström & Murray, *Feedback Systems*, section 10.5.  One
``PID`` is one channel; ``update(r, y)`` is the core used by other
controllers (the five-bar arm runs two of them); ``step(t, y, r)`` makes a
single ``PID`` a controller for a SISO lab.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Self

import numpy as np
from reglab.controllers.base import ControllerBase

from reglab.checks import number
from reglab.errors import ReglabError

if TYPE_CHECKING:
    from reglab.lab import Lab
    from reglab.scenario import Scenario

__all__ = ["PID"]


class PID(ControllerBase):
    """One discrete PID channel.

    Parameters
    ----------
    kp, ki, kd : float
        Proportional (unit of u per unit of y), integral (per s) and
        derivative (times s) gains.
    sample_time : float
        h, the controller's period in s.
    tf : float
        Time constant of the derivative filter in s (0: no filter).
    b, c : float
        Setpoint weights on the proportional and derivative terms.
    u_min, u_max : float
        Output limits (unit of u).
    kt : float, optional
        Anti-windup tracking gain in 1/s; see the module docstring.
    """

    sample_time: float

    def __init__(
        self,
        kp: float,
        ki: float = 0.0,
        kd: float = 0.0,
        *,
        sample_time: float,
        tf: float = 0.0,
        b: float = 1.0,
        c: float = 0.0,
        u_min: float = -math.inf,
        u_max: float = math.inf,
        kt: float | None = None,
    ):
        self.kp = number(kp, "PID kp")
        self.ki = number(ki, "PID ki", low=0.0)
        self.kd = number(kd, "PID kd", low=0.0)
        self.sample_time = number(sample_time, "PID sample_time", low=0.0, low_open=True, unit="s")
        self.tf = number(tf, "PID tf", low=0.0)
        self.b = number(b, "PID b")
        self.c = number(c, "PID c")
        self.u_min, self.u_max = float(u_min), float(u_max)
        if not self.u_min < self.u_max:
            raise ReglabError(f"PID u_min = {u_min} must be below u_max = {u_max}")
        if kt is None:
            if self.ki > 0 and self.kd > 0 and self.kp > 0:
                kt = 1.0 / math.sqrt((self.kp / self.ki) * (self.kd / self.kp))  # 1 / sqrt(Ti Td)
            elif self.ki > 0 and self.kp > 0:
                kt = self.ki / self.kp  # 1 / Ti
            else:
                kt = 1.0 / self.sample_time
        self.kt = number(kt, "PID kt", low=0.0)
        h, tf = self.sample_time, self.tf
        # Backward difference of kd s / (tf s + 1): D[k] = ad D[k-1] + bd (e_d[k] - e_d[k-1]).
        self._ad = tf / (tf + h)
        self._bd = self.kd / (tf + h)
        self.signal_names = ("p", "i", "d", "u_unclamped")
        self.reset()

    @classmethod
    def for_lab(cls, lab: Lab, scenario: Scenario) -> Self:
        """The lab's own PID; else a PID on a single-channel lab with its gains (``kp``, ``ki``, ``kd``, ``tf``).

        The sample time is the lab's control period, the output limits the input's range.
        """
        try:
            return super().for_lab(lab, scenario)
        except ReglabError:
            pass
        if not len(lab.outputs) == len(lab.inputs) == len(lab.references) == 1:
            raise ReglabError(
                f"a PID is one channel, and lab {lab.name} has {len(lab.outputs)} outputs, {len(lab.inputs)} inputs "
                f"and {len(lab.references)} references; write a controller that picks its channels"
            )
        gains = {k: float(getattr(lab.params, k)) for k in ("kp", "ki", "kd", "tf") if hasattr(lab.params, k)}
        if "kp" not in gains:
            raise ReglabError(
                f"lab {lab.name} has no PID gains among its parameters; make one in a controller file: "
                "PID(kp, ki, kd, sample_time=lab.control_period)"
            )
        low, high = lab.input_limits
        return cls(**gains, sample_time=lab.control_period, u_min=float(low[0]), u_max=float(high[0]))

    def reset(self, u0: float | None = None, y0: float | None = None, r0: float | None = None) -> None:
        """Clear the state; with ``u0`` the next output is ``u0`` (bumpless), given ``y0`` and ``r0``.

        ``y0`` and ``r0`` (the measurement and reference at the switch) also
        seed the derivative's memory so it does not kick on the first sample.
        """
        self.integral = 0.0
        self.derivative = 0.0
        self._last_ed = None if y0 is None else self.c * (0.0 if r0 is None else r0) - y0
        self._last = (0.0, 0.0, 0.0, 0.0)
        self._bumpless = None if u0 is None else (float(u0), y0, r0)

    def update(self, r: float, y: float) -> float:
        """One sample: the (clamped) output for reference ``r`` and measurement ``y``."""
        e = r - y
        ed = self.c * r - y
        if self._last_ed is None:
            self._last_ed = ed
        self.derivative = self._ad * self.derivative + self._bd * (ed - self._last_ed)
        self._last_ed = ed
        p = self.kp * (self.b * r - y)
        if self._bumpless is not None:
            # Choose the integrator so this very output equals u0.
            self.integral = self._bumpless[0] - p - self.derivative
            self._bumpless = None
        v = p + self.integral + self.derivative
        u = min(max(v, self.u_min), self.u_max)
        self._last = (p, self.integral, self.derivative, v)
        self.integral += self.sample_time * (self.ki * e + self.kt * (u - v))
        return u

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> float:
        return self.update(float(r[0]), float(y[0]))

    def signals(self) -> tuple[float, float, float, float]:
        """The P, I and D terms and the unclamped output of the latest sample."""
        return self._last

    @classmethod
    def batched(cls, members: Sequence[PID]) -> BatchedPID | None:
        """One object stepping all ``members`` (just reset, without a bumpless start) at once; else None."""
        if any(type(m) is not cls or m._bumpless is not None or m._last_ed is not None for m in members):
            return None
        return BatchedPID(members)

    @property
    def design(self) -> dict[str, Any]:
        return {
            "kp": self.kp,
            "ki": self.ki,
            "kd": self.kd,
            "tf": self.tf,
            "b": self.b,
            "c": self.c,
            "kt": self.kt,
            "u_min": self.u_min,
            "u_max": self.u_max,
            "sample_time": self.sample_time,
        }


class BatchedPID:
    """B :class:`PID` channels stepped together: ``step_batch(t, Y, R) -> U`` with one column each.

    The same IEEE operations as :meth:`PID.update`, in the same order, on arrays of the members'
    gains and states, so each member's output and signals are bit for bit its scalar PID's (tested).
    Made by :meth:`PID.batched` from members that were just reset.
    """

    def __init__(self, members: Sequence[PID]):
        def column(name: str) -> np.ndarray:
            return np.array([float(getattr(m, name)) for m in members])

        self.kp, self.ki, self.b, self.c, self.kt = (column(k) for k in ("kp", "ki", "b", "c", "kt"))
        self.h, self.u_min, self.u_max = column("sample_time"), column("u_min"), column("u_max")
        self._ad, self._bd = column("_ad"), column("_bd")
        self.integral, self.derivative = column("integral"), column("derivative")
        self._last_ed: np.ndarray | None = None
        self._signals = np.zeros((len(members), 4))

    def step_batch(self, t: float, Y: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Every member's sample: ``Y`` (B, 1) and ``R`` (B, 1) to the outputs (B, 1)."""
        r, y = R[:, 0], Y[:, 0]
        e = r - y
        ed = self.c * r - y
        if self._last_ed is None:
            self._last_ed = ed
        self.derivative = self._ad * self.derivative + self._bd * (ed - self._last_ed)
        self._last_ed = ed
        p = self.kp * (self.b * r - y)
        v = p + self.integral + self.derivative
        u = np.minimum(np.maximum(v, self.u_min), self.u_max)
        self._signals = np.stack([p, self.integral, self.derivative, v], axis=1)
        self.integral = self.integral + self.h * (self.ki * e + self.kt * (u - v))
        return u[:, None]

    def signals_batch(self) -> np.ndarray:
        """Every member's P, I and D terms and unclamped output, (B, 4)."""
        return self._signals
