"""Energy swing-up of a rotary (Furuta) pendulum, and the supervisor that hands over to a balancing law.

The thesis's strategy (Hagernäs 2009, section 3.7.1) pumps energy into the
pendulum with a bang-bang input: the largest allowed input, one sign per
half-swing, until the pendulum comes near the top, where a linear balancing
controller takes over.  Its parameters, named as in the thesis:

``switchvalue``
    the first energy level to reach (J); the input is on at full magnitude
    while the energy is below the current level;
``energymultiplier``
    the factor by which the level grows at each reversal of the input;
``upperElevel``, ``lowerElevel``
    an energy guard: once the energy reaches ``upperElevel`` the pumping
    stops until the energy has fallen below ``lowerElevel`` (J);
``controllerswitchvalue``
    the pendulum's angle from upright (rad) below which the supervisor
    switches to the balancing controller.

Where this differs from the letter of 3.7.1, and why
----------------------------------------------------
Taken literally -- push at the limit while the total energy (3.18) is below
switchvalue, reverse when the potential energy exceeds switchvalue, stop at
upperElevel of total energy -- the strategy does not swing a rotary pendulum
up (``tests/test_furuta.py`` runs it on both of the lab's parameter sets):
the first push puts most of its energy into the turning arm, so the total
energy reaches switchvalue while the pendulum's potential energy is still far
below it; the input stops, the potential energy never exceeds switchvalue,
and the input never reverses.  :class:`EnergySwingUp` keeps the parameters
and their roles, with two changes:

* **the energy is the part the pendulum can use** (``measure="available"``).
  The input changes the apparatus's angular momentum about the vertical,
  ``H = M11(x2) x3 + c cos(x2) x4`` (``dH/dt = u`` without friction);
  whatever the pendulum does, the kinetic energy ``H^2 / (2 J0)`` of
  everything turning rigidly with that momentum stays locked in the rotation
  (``J0`` = the inertia about the vertical with the pendulum upright).  The
  rest, ``E_available = E - H^2 / (2 J0)``, with E the total energy (3.18)
  measured from hanging at rest, is conserved while the input is off (both E
  and H are), is zero hanging at rest, and equals ``Er = 2 m g l`` with the
  pendulum at rest upright; the pendulum can reach the top exactly when
  ``E_available >= Er``.  For an arm whose friction stops it within a swing
  (the QUBE-Servo 2's motor and bearing slow its arm with a time constant of
  0.3 s, half the pendulum's period) the arm cannot store
  momentum, and the right energy is the pendulum's own in the arm's frame,
  ``J_B x4^2 / 2 + m g l (1 + cos x2)`` (``measure="pendulum"``; Åström and
  Furuta, "Swinging up a pendulum by energy control", Automatica 36, 2000).
* **the input reverses when its effect on that energy does**:
  ``dE_available/dt = u (x3 - H / J0)``, so the pumping input is
  ``u_max sign(x3 - H / J0)`` (for the pendulum's own energy
  ``u_max sign(-x4 cos x2)``).  With the arm at rest both are the sign of
  ``-x4 cos(x2)``: a reversal at each turning point of the swing, where the
  potential energy peaks (the thesis's instant, "when the potential energy
  exceeds switchvalue"), and when the pendulum crosses the horizontal, which
  the thesis's description does not consider.  The level is multiplied at a
  reversal when the energy reached it during the half-swing just ended.

The guard stops the pumping at ``upperElevel`` and waits for the energy to
fall below ``lowerElevel``, as the thesis says.  ``E_available`` on a
frictionless arm never falls, so there an energy above ``upperElevel`` (after
a fall from a hard push) is braked at the input limit back down to it:
a pendulum that passes the top too fast cannot be caught, and waiting would
never end.

``EnergySwingUp(..., literal=True)`` runs the literal reading, for comparison.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from reglab.controllers.base import ControllerBase

from reglab.checks import number
from reglab.errors import ReglabError

__all__ = [
    "EnergySwingUp",
    "LinearStateFeedback",
    "RotaryPendulumEnergy",
    "SwingUpSupervisor",
    "wrap_angle",
]

#: Supervisor modes, as recorded in the ``mode`` signal.
SWING_UP, BALANCE = 0, 1


def wrap_angle(angle: float) -> float:
    """``angle`` (rad) wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _positive(value: Any, name: str, owner: str, *, allow_zero: bool = False) -> float:
    return number(value, f"{owner} {name}", low=0.0, low_open=not allow_zero)


def _index(value, name: str, owner: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
        raise ReglabError(f"{owner} {name} must be a non-negative integer index; got {value!r}")
    return int(value)


@dataclass(frozen=True)
class RotaryPendulumEnergy:
    """The energies of a rotary pendulum from its four states ``y = [x1, x2, x3, x4, ...]``.

    With x2 from the upward vertical, ``M11(x2) = J0 + Jc sin^2 x2`` the
    inertia about the vertical, the kinetic energy is
    ``(M11 x3^2 + 2 c cos(x2) x3 x4 + J_B x4^2) / 2`` and the potential
    energy ``m g l (1 + cos x2)`` (zero hanging).

    Parameters
    ----------
    upright_inertia : float
        J0, kg m^2: everything that turns about the vertical, with the
        pendulum upright (column, arm, the pendulum's mass at the arm's end,
        the pendulum about its own axis).
    pivot_inertia : float
        J_B, kg m^2: the pendulum about its hinge (J3 + m3 l^2).
    axial_inertia : float
        kg m^2: the pendulum about its own axis.
    coupling : float
        c = m3 L2 l, kg m^2.
    mgl : float
        m3 g l, N m.
    """

    upright_inertia: float
    pivot_inertia: float
    axial_inertia: float
    coupling: float
    mgl: float
    measure: str = "available"

    def __post_init__(self):
        if self.measure not in ("available", "pendulum"):
            raise ReglabError(
                f"RotaryPendulumEnergy measure = {self.measure!r} is not accepted; use 'available' or 'pendulum'"
            )
        owner = "RotaryPendulumEnergy"
        for name in ("upright_inertia", "pivot_inertia", "coupling", "mgl"):
            _positive(getattr(self, name), name, owner)
        _positive(self.axial_inertia, "axial_inertia", owner, allow_zero=True)
        if self.axial_inertia > self.pivot_inertia:
            raise ReglabError(f"{owner} axial_inertia must not exceed pivot_inertia")

    @property
    def reference_energy(self) -> float:
        """Er = 2 m g l, J: the pendulum upright at rest, measured from hanging at rest."""
        return 2.0 * self.mgl

    def evaluate(self, y: np.ndarray) -> tuple[float, float, float, float, float]:
        """``(V, E, H, E_available, pumping)`` at outputs ``y``.

        V and E (J): the pendulum's potential energy and the total energy;
        H (kg m^2/s): the angular momentum about the vertical; E_available
        = E - H^2 / (2 J0) (J); pumping = x3 - H / J0 (rad/s), the rate at
        which a unit input raises E_available.
        """
        angle, w1, w2 = float(y[1]), float(y[2]), float(y[3])
        s, c = math.sin(angle), math.cos(angle)
        across = self.pivot_inertia - self.axial_inertia
        m11 = self.upright_inertia + across * s * s
        m12 = self.coupling * c
        potential = self.mgl * (1.0 + c)
        total = 0.5 * (m11 * w1 * w1 + self.pivot_inertia * w2 * w2) + m12 * w1 * w2 + potential
        momentum = m11 * w1 + m12 * w2
        if self.measure == "pendulum":
            return potential, total, momentum, 0.5 * self.pivot_inertia * w2 * w2 + potential, -w2 * c
        available = total - momentum * momentum / (2.0 * self.upright_inertia)
        return potential, total, momentum, available, w1 - momentum / self.upright_inertia


class EnergySwingUp(ControllerBase):
    """Bang-bang energy pumping (thesis 3.7.1, reglab's reading; see the module docstring).

    Parameters
    ----------
    energy : RotaryPendulumEnergy
        The plant's energy model.
    u_max : float
        The input's magnitude while pumping or braking (the input limit).
    switchvalue : float
        First energy level, J.
    energymultiplier : float
        Growth of the level per reversal (``>= 1``).
    upper_level, lower_level : float
        The thesis's ``upperElevel`` and ``lowerElevel``, J (``lower_level < upper_level``).
    sample_time : float, optional
        s; the lab's control period when omitted.
    literal : bool
        Run the thesis's text literally instead: reverse when the potential
        energy exceeds the level, push while the total energy is below it,
        guard on the total energy, no braking.
    """

    signal_names = ("switchvalue", "potential_energy", "swingup_energy", "total_energy", "guard", "reversals")
    signal_units: Mapping[str, str] = MappingProxyType(
        {
            "switchvalue": "J",
            "potential_energy": "J",
            "swingup_energy": "J",
            "total_energy": "J",
        }
    )

    def __init__(
        self,
        energy: RotaryPendulumEnergy,
        u_max: float,
        switchvalue: float,
        energymultiplier: float,
        upper_level: float,
        lower_level: float,
        *,
        sample_time: float | None = None,
        literal: bool = False,
    ):
        owner = "EnergySwingUp"
        if not isinstance(energy, RotaryPendulumEnergy):
            raise ReglabError(f"{owner} energy must be a RotaryPendulumEnergy; got {type(energy).__name__}")
        self.energy = energy
        self.u_max = _positive(u_max, "u_max", owner)
        self.switchvalue = _positive(switchvalue, "switchvalue", owner)
        self.energymultiplier = number(energymultiplier, f"{owner} energymultiplier", low=1.0)
        self.upper_level = _positive(upper_level, "upper_level", owner)
        self.lower_level = _positive(lower_level, "lower_level", owner, allow_zero=True)
        if not self.lower_level < self.upper_level:
            raise ReglabError(
                f"{owner} lower_level = {lower_level:g} J must be below upper_level = {upper_level:g} J "
                "(the guard waits for the energy to fall from upper to lower)"
            )
        self.sample_time = None if sample_time is None else _positive(sample_time, "sample_time", owner)
        self.literal = bool(literal)
        self.reset()

    @property
    def reference_energy(self) -> float:
        """Er, J."""
        return self.energy.reference_energy

    def reset(self) -> None:
        """Start over: the first level, guard off, no reversal yet."""
        self.level = self.switchvalue
        self.guard = False
        self.reached = False
        self.reversals = 0
        self.sign = 1.0
        self._values = (0.0, 0.0, 0.0, 0.0, 0.0)

    def observe(self, y: np.ndarray) -> tuple[float, float, float, float, float]:
        """Update the recorded energies from ``y`` without acting (the supervisor calls it while balancing)."""
        self._values = self.energy.evaluate(y)
        return self._values

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> np.ndarray:
        potential, total, _, available, pumping = self.observe(y)
        if self.literal:
            return self._literal_step(potential, total)
        sign = 1.0 if pumping >= 0.0 else -1.0
        if sign != self.sign:
            self.sign = sign
            self.reversals += 1
            if self.reached:
                self.level *= self.energymultiplier
            self.reached = False
        self.reached |= available >= self.level
        if available >= self.upper_level:
            self.guard = True
        elif self.guard and available < self.lower_level:
            self.guard = False
        if self.guard:
            # E_available is conserved on a frictionless arm: above the guard's
            # level, brake, where the thesis waits for friction to take it down.
            braking = self.energy.measure == "available" and available > self.upper_level
            return np.array([-sign * self.u_max]) if braking else np.zeros(1)
        if available >= self.level:
            return np.zeros(1)
        return np.array([sign * self.u_max])

    def _literal_step(self, potential: float, total: float) -> np.ndarray:
        if potential > self.level:
            self.sign = -self.sign
            self.reversals += 1
            self.level *= self.energymultiplier
        if total >= self.upper_level:
            self.guard = True
        elif self.guard and total < self.lower_level:
            self.guard = False
        if self.guard or total >= self.level:
            return np.zeros(1)
        return np.array([self.sign * self.u_max])

    def signals(self) -> np.ndarray:
        potential, total, _, available, _ = self._values
        return np.array([self.level, potential, available, total, float(self.guard), float(self.reversals)])

    @property
    def design(self) -> dict[str, Any]:
        return {
            "method": "bang-bang energy swing-up" + (" (the thesis's text, literally)" if self.literal else ""),
            "u_max": self.u_max,
            "switchvalue": self.switchvalue,
            "energymultiplier": self.energymultiplier,
            "upperElevel": self.upper_level,
            "lowerElevel": self.lower_level,
            "reference_energy": self.reference_energy,
        }


class LinearStateFeedback(ControllerBase):
    """``u = u0 - L (x - x0)`` on measured states, angle differences wrapped into [-pi, pi).

    Parameters
    ----------
    gain : array_like
        L, shape ``(nu, n)``.
    x0 : array_like, optional
        The operating point's state (zeros by default); the first ``n``
        measured outputs are the state.
    u0 : array_like, optional
        The input at the operating point (zeros by default).
    wrap : sequence of int
        State indices that are angles: ``x - x0`` is wrapped there, so a
        pendulum upright after a full turn is upright.
    sample_time : float, optional
        s; the lab's control period when omitted.
    info : mapping, optional
        How the gain was designed (weights, poles), reported in ``design``.  A value that is a
        function of no arguments is called when ``design`` is asked for (a comparison that costs
        more than the design itself, which a sweep's members never report).
    """

    def __init__(
        self,
        gain,
        x0=None,
        u0=None,
        *,
        wrap: Sequence[int] = (),
        sample_time: float | None = None,
        info: Mapping[str, Any] | None = None,
    ):
        L = np.array(gain, dtype=float)
        if L.ndim == 1:
            L = L.reshape(1, -1)
        if L.ndim != 2 or not np.all(np.isfinite(L)):
            raise ReglabError(f"LinearStateFeedback gain must be a finite (nu, n) matrix; got shape {L.shape}")
        nu, n = L.shape
        self.L = L
        self.x0 = np.zeros(n) if x0 is None else np.array(x0, dtype=float).ravel()
        self.u0 = np.zeros(nu) if u0 is None else np.array(u0, dtype=float).ravel()
        if self.x0.shape != (n,) or self.u0.shape != (nu,):
            raise ReglabError(
                f"LinearStateFeedback x0 needs {n} entries and u0 {nu}; got {self.x0.size} and {self.u0.size}"
            )
        self.wrap = tuple(_index(i, "wrap index", "LinearStateFeedback") for i in wrap)
        if any(i >= n for i in self.wrap):
            raise ReglabError(f"LinearStateFeedback wrap indices must be below the state size {n}; got {self.wrap}")
        self.sample_time = None if sample_time is None else _positive(sample_time, "sample_time", "LinearStateFeedback")
        self.info = dict(info or {})

    def command(self, y: np.ndarray) -> np.ndarray:
        """The input for outputs ``y`` (whose first n entries are the state), unclamped."""
        dx = np.asarray(y[: self.x0.size], dtype=float) - self.x0
        for i in self.wrap:
            dx[i] = wrap_angle(dx[i])
        return self.u0 - self.L @ dx

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> np.ndarray:
        return self.command(y)

    @property
    def design(self) -> dict[str, Any]:
        info = {}
        for key, value in self.info.items():
            try:
                info[key] = value() if callable(value) else value
            except ReglabError as exc:  # asked for after a run, which must not be lost for it
                info[key] = f"none: {exc}"
        return {"L": self.L, "x0": self.x0, "u0": self.u0, **info}


class SwingUpSupervisor(ControllerBase):
    """Swing up, catch, balance; swing up again if the pendulum falls.

    The supervisor starts in swing-up (mode 0) unless the pendulum is already
    within the capture angle, and switches to balance (mode 1) when the
    pendulum is within ``capture_angle`` of upright **and** the balancing law's
    command is within ``input_limit`` (so that the linear law starts
    unsaturated, where its design holds).  It falls back to swing-up when the
    angle exceeds ``fall_angle`` (> ``capture_angle``: the hysteresis keeps
    the mode from chattering at the border).  At each capture the states in
    ``hold`` (the arm angle, whose value does not matter to the pendulum) are
    set to their current values in the balancing law's operating point.

    The input it returns is the command, not clamped: the actuator's range
    clamps it, and ``u_command`` in the signals is what was asked for, so a
    spec can check that the balancing law stayed within the limit.

    Parameters
    ----------
    swing_up : EnergySwingUp
    balance : LinearStateFeedback
    capture_angle : float
        The thesis's ``controllerswitchvalue``, rad.
    fall_angle : float
        rad, larger than ``capture_angle``.
    angle_index : int
        Where the pendulum's angle from upright is in the outputs.
    input_limit : float, optional
        Bound on ``|balance command|`` for a capture (None: no bound).
    hold : sequence of int
        State indices of the balance operating point set at each capture.
    sample_time : float, optional
        s; the lab's control period when omitted.
    input_unit : str
        The input's unit, for the recorded ``u_command``.
    """

    #: The controllers it is made of (``ControllerBase.for_lab`` finds them).
    parts = ("swing_up", "balance")

    def __init__(
        self,
        swing_up: EnergySwingUp,
        balance: LinearStateFeedback,
        capture_angle: float,
        fall_angle: float,
        *,
        angle_index: int = 1,
        input_limit: float | None = None,
        hold: Sequence[int] = (),
        sample_time: float | None = None,
        input_unit: str = "",
    ):
        owner = "SwingUpSupervisor"
        if not callable(getattr(swing_up, "step", None)) or not callable(getattr(balance, "command", None)):
            raise ReglabError(f"{owner} needs a swing-up controller with step() and a balance law with command()")
        self.swing_up, self.balance = swing_up, balance
        self.capture_angle = _positive(capture_angle, "capture_angle", owner)
        self.fall_angle = _positive(fall_angle, "fall_angle", owner)
        if not self.capture_angle < self.fall_angle <= math.pi:
            raise ReglabError(
                f"{owner} needs capture_angle < fall_angle <= pi (hysteresis); "
                f"got {capture_angle:g} rad and {fall_angle:g} rad"
            )
        self.angle_index = _index(angle_index, "angle_index", owner)
        self.input_limit = None if input_limit is None else _positive(input_limit, "input_limit", owner)
        self.hold = tuple(_index(i, "hold index", owner) for i in hold)
        self.sample_time = sample_time if sample_time is not None else getattr(swing_up, "sample_time", None)
        self._x0 = balance.x0.copy()
        self.signal_names = ("mode", "u_command", *swing_up.signal_names)
        self.signal_units = {"u_command": str(input_unit), **dict(getattr(swing_up, "signal_units", {}))}
        self.reset()

    def reset(self) -> None:
        self.swing_up.reset()
        self.balance.x0[:] = self._x0
        self.mode = SWING_UP
        self.captures = self.falls = 0
        self.u = np.zeros(1)

    def _capturable(self, y: np.ndarray) -> bool:
        if abs(wrap_angle(float(y[self.angle_index]))) >= self.capture_angle:
            return False
        saved = self.balance.x0.copy()
        for i in self.hold:
            self.balance.x0[i] = y[i]
        u = self.balance.command(y)
        if self.input_limit is not None and np.any(np.abs(u) > self.input_limit):
            self.balance.x0[:] = saved
            return False
        return True

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> np.ndarray:
        if self.mode == BALANCE and abs(wrap_angle(float(y[self.angle_index]))) > self.fall_angle:
            self.mode = SWING_UP
            self.falls += 1
            self.swing_up.reset()
            self.balance.x0[:] = self._x0
        if self.mode == SWING_UP and self._capturable(y):
            self.mode = BALANCE
            self.captures += 1
        if self.mode == BALANCE:
            self.swing_up.observe(y)
            self.u = self.balance.command(y)
        else:
            self.u = np.asarray(self.swing_up.step(t, y, r), dtype=float)
        return self.u

    def signals(self) -> np.ndarray:
        return np.concatenate([[float(self.mode), float(self.u[0])], self.swing_up.signals()])

    @classmethod
    def batched(cls, members: Sequence[SwingUpSupervisor]) -> BatchedSwingUpSupervisor | None:
        """One object stepping all ``members`` (just reset; reglab's own swing-up and balance law) at once."""
        for m in members:
            if type(m) is not cls or type(m.swing_up) is not EnergySwingUp or m.swing_up.literal:
                return None
            if type(m.balance) is not LinearStateFeedback or m.captures or m.falls:
                return None
            if m.balance.L.shape != members[0].balance.L.shape or m.hold != members[0].hold:
                return None
            if m.angle_index != members[0].angle_index or m.balance.wrap != members[0].balance.wrap:
                return None
        return BatchedSwingUpSupervisor(members)

    @property
    def design(self) -> dict[str, Any]:
        return {
            "swing_up": self.swing_up.design,
            "balance": self.balance.design,
            "controllerswitchvalue": self.capture_angle,
            "fall_angle": self.fall_angle,
            "capture_input_limit": self.input_limit,
        }


def _wrap(angle: np.ndarray) -> np.ndarray:
    """:func:`wrap_angle` of every entry (numpy's ``%`` on floats is Python's: the same bits)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class BatchedSwingUpSupervisor:
    """B :class:`SwingUpSupervisor` controllers stepped together: ``step_batch(t, Y, R) -> U``.

    The modes, the swing-up's levels, guards and reversals, and the balance law's operating points are
    arrays; each branch of the scalar code is a mask.  Every member's input and signals are bit for bit
    its scalar supervisor's (tested): the energies' sin and cos are Python's (libm's), one member at a
    time, since numpy's vectorized sin need not round the same; the rest is the same IEEE operations in
    the same order, the balance law's ``L @ dx`` one BLAS call per member.  Made by
    :meth:`SwingUpSupervisor.batched` from members that were just reset.
    """

    def __init__(self, members: Sequence[SwingUpSupervisor]):
        def column(values: Sequence[float]) -> np.ndarray:
            return np.array([float(v) for v in values])

        swing = [m.swing_up for m in members]
        energy = [s.energy for s in swing]
        first = members[0]
        self.angle_index, self.hold, self.wrap = first.angle_index, list(first.hold), list(first.balance.wrap)
        self.capture = column([m.capture_angle for m in members])
        self.fall = column([m.fall_angle for m in members])
        self.limit = column([math.inf if m.input_limit is None else m.input_limit for m in members])
        self.limited = np.array([m.input_limit is not None for m in members])
        self.L = np.stack([m.balance.L for m in members])
        self.u0 = np.stack([m.balance.u0 for m in members])
        self.x0_start = np.stack([m._x0 for m in members])
        self.x0 = np.stack([m.balance.x0 for m in members])
        # The swing-up's settings and state.
        self.u_max = column([s.u_max for s in swing])
        self.switchvalue = column([s.switchvalue for s in swing])
        self.multiplier = column([s.energymultiplier for s in swing])
        self.upper = column([s.upper_level for s in swing])
        self.lower = column([s.lower_level for s in swing])
        self.level = column([s.level for s in swing])
        self.guard = np.array([s.guard for s in swing])
        self.reached = np.array([s.reached for s in swing])
        self.reversals = column([s.reversals for s in swing])
        self.sign = column([s.sign for s in swing])
        # The energy model.
        self.upright = column([e.upright_inertia for e in energy])
        self.pivot = column([e.pivot_inertia for e in energy])
        self.axial = column([e.axial_inertia for e in energy])
        self.coupling = column([e.coupling for e in energy])
        self.mgl = column([e.mgl for e in energy])
        self.own_energy = np.array([e.measure == "pendulum" for e in energy])
        self.mode = np.full(len(members), SWING_UP)
        self.u = np.zeros((len(members), first.balance.u0.size))
        self.values = np.zeros((len(members), 5))  # potential, total, momentum, swing-up energy, pumping

    def _command(self, Y: np.ndarray, x0: np.ndarray, rows: np.ndarray | slice = slice(None)) -> np.ndarray:
        """The balance law (:meth:`LinearStateFeedback.command`) of the members ``rows`` (Y and x0 theirs)."""
        dx = Y[:, : x0.shape[1]] - x0
        for i in self.wrap:
            dx[:, i] = _wrap(dx[:, i])
        return self.u0[rows] - np.matmul(self.L[rows], dx[:, :, None])[:, :, 0]

    def _energies(self, Y: np.ndarray) -> np.ndarray:
        """:meth:`RotaryPendulumEnergy.evaluate` of every row: (B, 5)."""
        angle, w1, w2 = Y[:, 1], Y[:, 2], Y[:, 3]
        s = np.array([math.sin(a) for a in angle.tolist()])
        c = np.array([math.cos(a) for a in angle.tolist()])
        across = self.pivot - self.axial
        m11 = self.upright + across * s * s
        m12 = self.coupling * c
        potential = self.mgl * (1.0 + c)
        total = 0.5 * (m11 * w1 * w1 + self.pivot * w2 * w2) + m12 * w1 * w2 + potential
        momentum = m11 * w1 + m12 * w2
        available = total - momentum * momentum / (2.0 * self.upright)
        pumping = w1 - momentum / self.upright
        own = 0.5 * self.pivot * w2 * w2 + potential
        swing = np.where(self.own_energy, own, available)
        pump = np.where(self.own_energy, -w2 * c, pumping)
        return np.stack([potential, total, momentum, swing, pump], axis=1)

    def step_batch(self, t: float, Y: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Every member's sample: ``Y`` (B, outputs), ``R`` unused; the commands (B, inputs), unclamped."""
        angle = np.abs(_wrap(Y[:, self.angle_index]))
        fell = (self.mode == BALANCE) & (angle > self.fall)
        if fell.any():
            self.mode[fell] = SWING_UP
            self.level[fell], self.guard[fell], self.reached[fell] = self.switchvalue[fell], False, False
            self.reversals[fell], self.sign[fell] = 0.0, 1.0
            self.values[fell] = 0.0
            self.x0[fell] = self.x0_start[fell]
        near = (self.mode == SWING_UP) & ~(angle >= self.capture)
        if near.any():
            trial = self.x0.copy()
            for i in self.hold:
                trial[near, i] = Y[near, i]
            u = self._command(Y, trial)
            caught = near & ~(self.limited & (np.abs(u) > self.limit[:, None]).any(axis=1))
            self.x0[caught] = trial[caught]
            self.mode[caught] = BALANCE
        self.values = self._energies(Y)
        swing_energy, pumping = self.values[:, 3], self.values[:, 4]
        balance = self.mode == BALANCE
        out = np.zeros_like(self.u)
        if balance.any():
            out[balance] = self._command(Y[balance], self.x0[balance], balance)
        up = ~balance
        if up.any():
            sign = np.where(pumping >= 0.0, 1.0, -1.0)
            turned = up & (sign != self.sign)
            self.sign[turned] = sign[turned]
            self.reversals[turned] += 1
            grow = turned & self.reached
            self.level[grow] *= self.multiplier[grow]
            self.reached[turned] = False
            self.reached[up] |= swing_energy[up] >= self.level[up]
            on = up & (swing_energy >= self.upper)
            self.guard[on] = True
            self.guard[up & ~on & self.guard & (swing_energy < self.lower)] = False
            braking = self.guard & ~self.own_energy & (swing_energy > self.upper)
            push = np.where(
                self.guard,
                np.where(braking, -sign * self.u_max, 0.0),
                np.where(swing_energy >= self.level, 0.0, sign * self.u_max),
            )
            out[up, 0] = push[up]
        self.u = out
        return out

    def signals_batch(self) -> np.ndarray:
        """Every member's mode, command and swing-up signals (level, energies, guard, reversals)."""
        potential, total, _, swing, _ = self.values.T
        return np.stack(
            [
                self.mode.astype(float),
                self.u[:, 0],
                self.level,
                potential,
                swing,
                total,
                self.guard.astype(float),
                self.reversals,
            ],
            axis=1,
        )
