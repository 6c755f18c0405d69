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
  ``E_available >= Er``.  For an arm whose friction takes its momentum
  within about a swing (the Furuta lab's QUBE-Servo 2) the arm cannot store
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

The Furuta lab's values of the parameters, its two parameter sets' numbers
and what the literal reading does on them: docs/labs/furuta.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from reglab.controllers.base import MemberLaw

from reglab.errors import ReglabError
from reglab.validation import number

__all__ = [
    "EnergySwingUp",
    "LinearStateFeedback",
    "RotaryPendulumEnergy",
    "SwingUpSupervisor",
    "rotary_pendulum_energies",
    "wrap_angle",
]

#: Supervisor modes, as recorded in the ``mode`` signal.
SWING_UP, BALANCE = 0, 1


def wrap_angle(angle: Any) -> Any:
    """``angle`` (rad) wrapped into [-pi, pi): a number, or every entry of an array (numpy's ``%`` on
    floats is Python's, so the two round alike)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _sin_cos(angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Python's (libm's) sin and cos of every entry: numpy's vectorized ones need not round the same, and a
    member of a sweep must compute what its single run does."""
    values = angle.tolist()
    return np.array([math.sin(a) for a in values]), np.array([math.cos(a) for a in values])


def rotary_pendulum_energies(
    angle: np.ndarray,
    w1: np.ndarray,
    w2: np.ndarray,
    *,
    upright_inertia: Any,
    pivot_inertia: Any,
    axial_inertia: Any,
    coupling: Any,
    mgl: Any,
) -> dict[str, np.ndarray]:
    """A rotary pendulum's energies at pendulum angles ``angle`` (rad, from upright) and the arm's and the
    pendulum's rates ``w1``, ``w2`` (rad/s), all arrays of one shape; the parameters as
    :class:`RotaryPendulumEnergy`'s (numbers, or arrays of that shape).

    Returns ``potential`` (J, zero hanging), ``kinetic`` and ``total`` (J), ``momentum`` (the angular
    momentum about the vertical, kg m^2/s), ``available`` (``total - momentum^2 / (2 J0)``, J) with
    ``pumping_available`` (its rate per unit input, rad/s), and ``pendulum`` (the pendulum's own energy in
    the arm's frame, J) with ``pumping_pendulum``.  The Furuta lab's derived energies and the swing-up's
    energy model both come from here.
    """
    s, c = _sin_cos(np.asarray(angle, dtype=float).ravel())
    s, c = s.reshape(np.shape(angle)), c.reshape(np.shape(angle))
    across = pivot_inertia - axial_inertia
    m11 = upright_inertia + across * s * s
    m12 = coupling * c
    potential = mgl * (1.0 + c)
    kinetic = 0.5 * (m11 * w1 * w1 + pivot_inertia * w2 * w2) + m12 * w1 * w2
    total = kinetic + potential
    momentum = m11 * w1 + m12 * w2
    return {
        "potential": potential,
        "kinetic": kinetic,
        "total": total,
        "momentum": momentum,
        "available": total - momentum * momentum / (2.0 * upright_inertia),
        "pumping_available": w1 - momentum / upright_inertia,
        "pendulum": 0.5 * pivot_inertia * w2 * w2 + potential,
        "pumping_pendulum": -w2 * c,
    }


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
    energy ``m g l (1 + cos x2)`` (zero hanging); :func:`rotary_pendulum_energies` computes them.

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
    measure : {"available", "pendulum"}
        Which energy the swing-up pumps (see the module docstring).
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

    def parameters(self) -> np.ndarray:
        """``[J0, J_B, axial inertia, c, m g l]``: one member's row of :class:`EnergySwingUp`'s energy model."""
        return np.array([self.upright_inertia, self.pivot_inertia, self.axial_inertia, self.coupling, self.mgl])

    def evaluate(self, y: np.ndarray) -> tuple[float, float, float, float, float]:
        """``(V, E, H, E_swing, pumping)`` at outputs ``y``.

        V and E (J): the pendulum's potential energy and the total energy;
        H (kg m^2/s): the angular momentum about the vertical; E_swing the energy the swing-up pumps
        (``E - H^2 / (2 J0)``, or the pendulum's own); pumping the rate at which a unit input raises it.
        """
        rows = np.asarray(y, dtype=float)[None, :]
        values = _energy_rows(rows, self.parameters()[None, :], np.array([self.measure == "pendulum"]))
        v, e, h, swing, pumping = values[0].tolist()
        return v, e, h, swing, pumping


def _energy_rows(Y: np.ndarray, parameters: np.ndarray, own: np.ndarray) -> np.ndarray:
    """Each member's ``(V, E, H, E_swing, pumping)`` (members, 5) from its outputs and its energy model's row."""
    energies = rotary_pendulum_energies(
        Y[:, 1],
        Y[:, 2],
        Y[:, 3],
        upright_inertia=parameters[:, 0],
        pivot_inertia=parameters[:, 1],
        axial_inertia=parameters[:, 2],
        coupling=parameters[:, 3],
        mgl=parameters[:, 4],
    )
    swing = np.where(own, energies["pendulum"], energies["available"])
    pumping = np.where(own, energies["pumping_pendulum"], energies["pumping_available"])
    return np.stack([energies["potential"], energies["total"], energies["momentum"], swing, pumping], axis=1)


class EnergySwingUp(MemberLaw):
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
    member_arrays = (
        "u_maxes",
        "switchvalues",
        "multipliers",
        "uppers",
        "lowers",
        "energies",
        "own",
        "level",
        "guard",
        "reached",
        "reversals",
        "sign",
        "values",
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
        # Per member (one row each): the settings and the energy model.
        self.u_maxes, self.switchvalues = np.array([self.u_max]), np.array([self.switchvalue])
        self.multipliers = np.array([self.energymultiplier])
        self.uppers, self.lowers = np.array([self.upper_level]), np.array([self.lower_level])
        self.energies = energy.parameters()[None, :]
        self.own = np.array([energy.measure == "pendulum"])
        self.reset()

    @property
    def reference_energy(self) -> float:
        """Er, J."""
        return self.energy.reference_energy

    def reset(self) -> None:
        """Start over: the first level, guard off, no reversal yet."""
        self.reset_members(np.ones(self.size, dtype=bool))

    def reset_members(self, rows: np.ndarray) -> None:
        """Start over for the members ``rows`` (a mask): a supervisor's swing-up after a fall."""
        if not hasattr(self, "level"):
            B = self.size
            self.level, self.guard, self.reached = np.zeros(B), np.zeros(B, bool), np.zeros(B, bool)
            self.reversals, self.sign, self.values = np.zeros(B), np.zeros(B), np.zeros((B, 5))
        self.level[rows] = self.switchvalues[rows]
        self.guard[rows], self.reached[rows] = False, False
        self.reversals[rows], self.sign[rows] = 0.0, 1.0
        self.values[rows] = 0.0

    def observe(self, Y: np.ndarray) -> np.ndarray:
        """Every member's energies ``(V, E, H, E_swing, pumping)`` from its outputs, recorded without acting
        (the supervisor calls it while balancing)."""
        self.values = _energy_rows(Y, self.energies, self.own)
        return self.values

    def step_batch(self, t: float, Y: np.ndarray, R: np.ndarray) -> np.ndarray:
        self.observe(Y)
        return self.push(np.ones(self.size, dtype=bool))[:, None]

    def push(self, up: np.ndarray) -> np.ndarray:
        """The input of the members ``up`` (a mask; 0 for the others) from the energies just observed."""
        potential, total, _, swing, pumping = self.values.T
        if self.literal:
            turn = up & (potential > self.level)
            self.sign[turn] = -self.sign[turn]
            self.reversals[turn] += 1
            self.level[turn] *= self.multipliers[turn]
            on = up & (total >= self.uppers)
            self.guard[on] = True
            self.guard[up & ~on & self.guard & (total < self.lowers)] = False
            out = np.where(self.guard | (total >= self.level), 0.0, self.sign * self.u_maxes)
            return np.where(up, out, 0.0)
        sign = np.where(pumping >= 0.0, 1.0, -1.0)
        turned = up & (sign != self.sign)
        self.sign[turned] = sign[turned]
        self.reversals[turned] += 1
        grow = turned & self.reached
        self.level[grow] *= self.multipliers[grow]
        self.reached[turned] = False
        self.reached[up] |= swing[up] >= self.level[up]
        on = up & (swing >= self.uppers)
        self.guard[on] = True
        self.guard[up & ~on & self.guard & (swing < self.lowers)] = False
        # E_available is conserved on a frictionless arm: above the guard's level, brake, where the
        # thesis waits for friction to take it down.
        braking = self.guard & ~self.own & (swing > self.uppers)
        out = np.where(
            self.guard,
            np.where(braking, -sign * self.u_maxes, 0.0),
            np.where(swing >= self.level, 0.0, sign * self.u_maxes),
        )
        return np.where(up, out, 0.0)

    def signals_batch(self) -> np.ndarray:
        potential, total, _, swing, _ = self.values.T
        return np.stack(
            [self.level, potential, swing, total, self.guard.astype(float), self.reversals.astype(float)], axis=1
        )

    def stackable(self, other: Any) -> bool:
        return (
            super().stackable(other)
            and other.literal == self.literal
            and other.sample_time == self.sample_time
            and not (self.reversals.any() or other.reversals.any())
        )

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


class LinearStateFeedback(MemberLaw):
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

    member_arrays = ("gains", "x0_rows", "u0_rows")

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
        # Per member (one row each); x0_rows is this object's own x0 (a supervisor moves it at a capture).
        self.gains, self.u0_rows = L[None], self.u0[None, :]
        self.x0_rows = self.x0[None, :]
        self.x0 = self.x0_rows[0]

    def command_batch(self, Y: np.ndarray, x0: np.ndarray | None = None, rows: Any = slice(None)) -> np.ndarray:
        """The inputs for outputs ``Y`` (members, outputs) whose first n entries are the state, unclamped;
        ``x0`` and ``rows`` when ``Y`` holds only the members ``rows`` (their own operating points)."""
        x0 = self.x0_rows[rows] if x0 is None else x0
        dx = Y[:, : x0.shape[1]] - x0
        for i in self.wrap:
            dx[:, i] = wrap_angle(dx[:, i])
        return self.u0_rows[rows] - np.matmul(self.gains[rows], dx[:, :, None])[:, :, 0]

    def command(self, y: np.ndarray) -> np.ndarray:
        """The input for outputs ``y`` (whose first n entries are the state), unclamped: one member."""
        return self.command_batch(np.asarray(y, dtype=float)[None, :])[0]

    def step_batch(self, t: float, Y: np.ndarray, R: np.ndarray) -> np.ndarray:
        return self.command_batch(Y)

    def stackable(self, other: Any) -> bool:
        return super().stackable(other) and other.L.shape == self.L.shape and other.wrap == self.wrap

    @property
    def design(self) -> dict[str, Any]:
        info = {}
        for key, value in self.info.items():
            try:
                info[key] = value() if callable(value) else value
            except ReglabError as exc:  # asked for after a run, which must not be lost for it
                info[key] = f"none: {exc}"
        return {"L": self.L, "x0": self.x0, "u0": self.u0, **info}


class SwingUpSupervisor(MemberLaw):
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
    member_arrays = ("captures_at", "falls_at", "limits", "limited", "x0_start", "mode", "u", "captures", "falls")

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
        if not isinstance(swing_up, EnergySwingUp) or not isinstance(balance, LinearStateFeedback):
            raise ReglabError(f"{owner} needs an EnergySwingUp to swing up and a LinearStateFeedback to balance")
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
        self.signal_names = ("mode", "u_command", *swing_up.signal_names)
        self.signal_units = {"u_command": str(input_unit), **dict(getattr(swing_up, "signal_units", {}))}
        # Per member (one row each).
        self.captures_at, self.falls_at = np.array([self.capture_angle]), np.array([self.fall_angle])
        self.limits = np.array([math.inf if self.input_limit is None else self.input_limit])
        self.limited = np.array([self.input_limit is not None])
        self.x0_start = balance.x0_rows.copy()
        self.reset()

    def reset(self) -> None:
        B = self.size
        self.swing_up.reset()
        self.balance.x0_rows[:] = self.x0_start
        self.mode = np.full(B, SWING_UP)
        self.captures, self.falls = np.zeros(B, dtype=int), np.zeros(B, dtype=int)
        self.u = np.zeros((B, self.balance.u0_rows.shape[1]))

    def step_batch(self, t: float, Y: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Every member's command, (members, inputs), unclamped; ``R`` unused."""
        balance, swing_up = self.balance, self.swing_up
        angle = np.abs(wrap_angle(Y[:, self.angle_index]))
        fell = (self.mode == BALANCE) & (angle > self.falls_at)
        if fell.any():
            self.mode[fell] = SWING_UP
            self.falls[fell] += 1
            swing_up.reset_members(fell)
            balance.x0_rows[fell] = self.x0_start[fell]
        near = (self.mode == SWING_UP) & ~(angle >= self.captures_at)
        if near.any():
            # A capture holds the arm where it is: the balance law's operating point takes its angle.
            trial = balance.x0_rows.copy()
            for i in self.hold:
                trial[near, i] = Y[near, i]
            u = balance.command_batch(Y, trial)
            caught = near & ~(self.limited & (np.abs(u) > self.limits[:, None]).any(axis=1))
            balance.x0_rows[caught] = trial[caught]
            self.mode[caught] = BALANCE
            self.captures[caught] += 1
        swing_up.observe(Y)
        balancing = self.mode == BALANCE
        out = np.zeros_like(self.u)
        if balancing.any():
            out[balancing] = balance.command_batch(Y[balancing], balance.x0_rows[balancing], balancing)
        up = ~balancing
        if up.any():
            out[:, 0] = np.where(up, swing_up.push(up), out[:, 0])
        self.u = out
        return out

    def signals_batch(self) -> np.ndarray:
        """Every member's mode, command and swing-up signals (level, energies, guard, reversals)."""
        return np.concatenate([self.mode.astype(float)[:, None], self.u[:, :1], self.swing_up.signals_batch()], axis=1)

    def stackable(self, other: Any) -> bool:
        return (
            super().stackable(other)
            and other.angle_index == self.angle_index
            and other.hold == self.hold
            and other.sample_time == self.sample_time
            and not (self.captures.any() or other.captures.any())
            and self.swing_up.stackable(other.swing_up)
            and self.balance.stackable(other.balance)
        )

    @classmethod
    def stack(cls, members: Sequence[Any]) -> Any:
        out = super().stack(members)
        if out is not None and len(members) > 1:
            out.swing_up = EnergySwingUp.stack([m.swing_up for m in members])
            out.balance = LinearStateFeedback.stack([m.balance for m in members])
        return out

    @property
    def design(self) -> dict[str, Any]:
        return {
            "swing_up": self.swing_up.design,
            "balance": self.balance.design,
            "controllerswitchvalue": self.capture_angle,
            "fall_angle": self.fall_angle,
            "capture_input_limit": self.input_limit,
        }
