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
single ``PID`` a controller for a SISO lab.  The law is written once, over
the members of a sweep (arrays with one entry per member; numpy broadcasts
every line below): one PID is one member.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Self

import numpy as np
from reglab.controllers.base import MemberLaw, one_member

from reglab.errors import ReglabError
from reglab.validation import number

if TYPE_CHECKING:
    from reglab.model.lab import Lab
    from reglab.model.scenario import Scenario

__all__ = ["PID"]


class PID(MemberLaw):
    """Discrete PID channels, one per member (one PID: one member).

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

    Every setting and every state is an array with one entry per member (:meth:`stack` makes a PID of
    many members from many PIDs), so the law below is one channel's PID, and also every member's at once.
    """

    sample_time: float
    signal_names = ("p", "i", "d", "u_unclamped")
    member_arrays = (
        "kp",
        "ki",
        "kd",
        "tf",
        "b",
        "c",
        "u_min",
        "u_max",
        "kt",
        "h",
        "ad",
        "bd",
        "integral",
        "derivative",
    )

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
        kp, ki, kd = number(kp, "PID kp"), number(ki, "PID ki", low=0.0), number(kd, "PID kd", low=0.0)
        h = number(sample_time, "PID sample_time", low=0.0, low_open=True, unit="s")
        tf, b, c = number(tf, "PID tf", low=0.0), number(b, "PID b"), number(c, "PID c")
        if not float(u_min) < float(u_max):
            raise ReglabError(f"PID u_min = {u_min} must be below u_max = {u_max}")
        if kt is None:
            if ki > 0 and kd > 0 and kp > 0:
                kt = 1.0 / math.sqrt((kp / ki) * (kd / kp))  # 1 / sqrt(Ti Td)
            elif ki > 0 and kp > 0:
                kt = ki / kp  # 1 / Ti
            else:
                kt = 1.0 / h
        kt = number(kt, "PID kt", low=0.0)
        self.sample_time = h

        def one(value: float) -> np.ndarray:
            return np.array([float(value)])

        self.kp, self.ki, self.kd, self.tf, self.b, self.c = one(kp), one(ki), one(kd), one(tf), one(b), one(c)
        self.u_min, self.u_max, self.kt, self.h = one(u_min), one(u_max), one(kt), one(h)
        # Backward difference of kd s / (tf s + 1): D[k] = ad D[k-1] + bd (e_d[k] - e_d[k-1]).
        self.ad = one(tf / (tf + h))
        self.bd = one(kd / (tf + h))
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

    def reset(self, u0: Any = None, y0: Any = None, r0: Any = None) -> None:
        """Clear the state; with ``u0`` the next output is ``u0`` (bumpless), given ``y0`` and ``r0``.

        ``y0`` and ``r0`` (the measurement and reference at the switch) also
        seed the derivative's memory so it does not kick on the first sample.
        """
        zeros = np.zeros(self.size)
        self.integral = zeros.copy()
        self.derivative = zeros.copy()
        self._last_ed = None if y0 is None else self.c * (0.0 if r0 is None else np.asarray(r0, float)) - y0
        self._last = np.zeros((self.size, 4))
        self._bumpless = None if u0 is None else zeros + u0

    def update(self, r: Any, y: Any) -> Any:
        """One sample: the (clamped) outputs for references ``r`` and measurements ``y``, one per member.

        Numbers in, a number out, for one PID; arrays over the members otherwise.
        """
        single = np.ndim(r) == 0 and np.ndim(y) == 0
        r, y = np.asarray(r, dtype=float), np.asarray(y, dtype=float)
        e = r - y
        ed = self.c * r - y
        if self._last_ed is None:
            self._last_ed = ed
        self.derivative = self.ad * self.derivative + self.bd * (ed - self._last_ed)
        self._last_ed = ed
        p = self.kp * (self.b * r - y)
        if self._bumpless is not None:
            # Choose the integrator so this very output equals u0.
            self.integral = self._bumpless - p - self.derivative
            self._bumpless = None
        v = p + self.integral + self.derivative
        u = np.minimum(np.maximum(v, self.u_min), self.u_max)
        self._last = np.stack([p, self.integral, self.derivative, v], axis=1)
        # Back-calculation: the integrator also sees how far the clamp cut the output.
        self.integral = self.integral + self.h * (self.ki * e + self.kt * (u - v))
        return float(u[0]) if single and self.size == 1 else u

    def step_batch(self, t: float, Y: np.ndarray, R: np.ndarray) -> np.ndarray:
        return self.update(R[:, 0], Y[:, 0])[:, None]

    def signals_batch(self) -> np.ndarray:
        """The P, I and D terms and the unclamped output of the latest sample, (members, 4)."""
        return self._last

    def stackable(self, other: Any) -> bool:
        # Members start together: none may be midway through a run or owe a bumpless start.
        fresh = all(m._last_ed is None and m._bumpless is None for m in (self, other))
        return super().stackable(other) and fresh and other.sample_time == self.sample_time

    @property
    def design(self) -> dict[str, Any]:
        names = ("kp", "ki", "kd", "tf", "b", "c", "kt", "u_min", "u_max")
        return {**{k: one_member(getattr(self, k)) for k in names}, "sample_time": self.sample_time}
