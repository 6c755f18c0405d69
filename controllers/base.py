"""The controller protocol: what the lab runner calls, what it checks when it connects, what it records.

A controller is any object with a ``step`` method::

    class MyController:
        sample_time = 0.01                       # s; optional (the lab's control period otherwise)
        outputs = ("theta",)                     # optional: the lab outputs step() reads, in this order
        references = ("theta_ref",)              # optional: likewise for the references
        inputs = ("torque",)                     # optional: the lab inputs step() returns, in this order

        def __init__(self, lab):                 # optional argument: the Lab being run
            self.gain = 10.0

        def reset(self):                         # optional: called once before a run
            pass

        def step(self, t, y, r):                 # time (s), measured outputs, references
            return self.gain * (r[0] - y[0])     # the inputs: a float, or one number per input

The runner holds ``step``'s result constant until the next sample (zero-order hold).  ``y`` and ``r``
are read-only arrays, valid during the call, in the order of the lab's ports (``lab.outputs.names``,
``lab.references.names``) unless the controller names the ones it reads: then it gets exactly those,
in its order, whatever order the lab or its MJCF file keeps them in.  The names are checked once,
when the controller is connected, against the lab's ports; a name the lab does not have is a
one-line error listing the ones it has.  ``inputs`` may name a subset: the others hold the operating
point's input.

A controller class is made from the lab: ``cls(lab)`` when its constructor takes one argument,
``cls()`` when it takes none; reglab's own controllers, whose constructors take a design, are made by
their class method ``for_lab(lab, scenario)``, which takes its defaults from the lab.

Optional members the runner records when present:

* ``signal_names`` (sequence of str) and ``signals()`` (their values after the latest ``step``):
  any internal signal worth plotting; ``signal_units`` (mapping of name to unit);
* ``state_estimate``: an array in the lab's state order (an observer's output), updated by each
  ``step``; give it a value in ``__init__`` or ``reset`` (a controller whose ``state_estimate`` is
  missing or None when the run starts records no estimates);
* ``design``: a dict of every gain and the weights that produced it (printed by ``reglab run --json``).

Many members at once (optional)
-------------------------------
A sweep or a check runs hundreds of members of one lab in lock-step.  A student's controller runs there
as one object per member, each stepped with ``step``.  A controller may instead offer to step every
member at once, over a leading *member* axis::

    @classmethod
    def stack(cls, members):                 # the members' controllers (each just made): one object, or None
        ...
    def step_batch(self, t, Y, R):           # Y (members, outputs), R (members, references) -> (members, inputs)
        ...
    def signals_batch(self):                 # (members, signals), when it declares signal_names
        ...
    state_estimates                          # (members, states), or None

reglab's own controllers are written that way, once: :class:`MemberLaw` is their base, and one
controller is the stack of one member (``step`` is ``step_batch`` on a single row), so the law a student
reads in ``controllers/pid.py`` is the one every member of a sweep runs.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Protocol, Self, runtime_checkable

import numpy as np

from reglab.errors import ReglabError

if TYPE_CHECKING:
    from reglab.model.lab import Lab
    from reglab.model.scenario import Scenario

__all__ = ["Controller", "ControllerBase", "MemberLaw", "as_jsonable"]


@runtime_checkable
class Controller(Protocol):
    """The one method every controller has; see the module docstring for the optional ones."""

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> np.ndarray | float:
        """Inputs to hold until the next sample, from time ``t`` (s), measurements ``y`` and references ``r``."""
        ...


class ControllerBase:
    """Convenience base with the optional members filled in; subclasses implement ``step``."""

    sample_time: float | None = None
    #: Names of the lab ports this controller connects to (None: all of them, in the lab's order).
    outputs: Sequence[str] | None = None
    references: Sequence[str] | None = None
    inputs: Sequence[str] | None = None
    signal_names: Sequence[str] = ()
    signal_units: Mapping[str, str] = MappingProxyType({})
    state_estimate: np.ndarray | None = None

    def reset(self) -> None:
        """Forget everything from a previous run."""

    def signals(self) -> Sequence[float] | np.ndarray:
        return ()

    @property
    def design(self) -> dict[str, Any]:
        return {}

    @classmethod
    def for_lab(cls, lab: Lab, scenario: Scenario) -> Self:
        """This controller with the lab's own defaults for ``scenario``.

        By default: the scenario's own controller, when it is one of this class.  A subclass that
        can do more (a PID for any single-input lab) overrides it.
        """
        own = scenario.controller(lab)
        if isinstance(own, cls):
            return own
        found = [type(c).__name__ for c in _parts(own)]
        for part in _parts(own):
            if isinstance(part, cls):
                return part
        raise ReglabError(
            f"{cls.__name__} has no defaults for lab {lab.name}'s scenario {scenario.name} (the lab's own "
            f"controller is {', '.join(found)}); construct it yourself in a controller file"
        )


class MemberLaw(ControllerBase):
    """Base of a control law written over a leading member axis (see the module docstring).

    Its state and settings are arrays whose first axis is the member (one controller: one member).  A
    subclass implements :meth:`step_batch` (and :meth:`signals_batch` when it has signals), names in
    ``member_arrays`` its attributes with a member axis, and may override :meth:`stackable` (whether
    another member can share its object) and :meth:`stack` (for laws made of laws).
    """

    #: The attributes that hold one row per member (stacked by :meth:`stack`).
    member_arrays: tuple[str, ...] = ()
    #: How many members this object steps.
    size: int = 1

    def step_batch(self, t: float, Y: np.ndarray, R: np.ndarray) -> np.ndarray:
        """Every member's inputs, (members, inputs), from ``Y`` (members, outputs) and ``R`` (members, references)."""
        raise NotImplementedError

    def signals_batch(self) -> np.ndarray:
        """Every member's signals after the latest sample, (members, signals)."""
        return np.zeros((self.size, 0))

    #: Every member's state estimate, (members, states), or None.
    state_estimates: np.ndarray | None = None

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> np.ndarray:
        """One member's sample: :meth:`step_batch` on one row."""
        return self.step_batch(t, np.asarray(y, dtype=float)[None, :], np.asarray(r, dtype=float)[None, :])[0]

    def signals(self) -> np.ndarray:
        return self.signals_batch()[0]

    @property
    def state_estimate(self) -> np.ndarray | None:  # type: ignore[override]
        estimates = self.state_estimates
        return None if estimates is None else estimates[0]

    def stackable(self, other: Any) -> bool:
        """Whether ``other`` (just made, like this one) can be a member of this object's stack."""
        return type(other) is type(self) and other.size == 1

    @classmethod
    def stack(cls, members: Sequence[Any]) -> Any:
        """One object stepping every member (each just made or reset), or None when they cannot share one.

        A stack of one member is that member itself.
        """
        first = members[0]
        if not all(first.stackable(m) for m in members):
            return None
        if len(members) == 1:
            return first
        out = copy.copy(first)
        for name in cls.member_arrays:
            setattr(out, name, np.concatenate([getattr(m, name) for m in members]))
        out.size = len(members)
        return out


def one_member(value: np.ndarray) -> Any:
    """A member array of one member as a plain number (for ``design``), else the array."""
    array = np.asarray(value)
    return array[0].item() if array.shape[:1] == (1,) and array.ndim == 1 else array


def _parts(controller: Any) -> list[Any]:
    """A controller and the controllers it is made of (a supervisor's swing-up and balance laws)."""
    parts = [controller]
    for attribute in getattr(controller, "parts", ()):
        parts += _parts(getattr(controller, attribute))
    return parts


def as_jsonable(value: Any) -> Any:
    """Arrays, complex numbers and numpy scalars as JSON-ready lists, dicts and floats; other objects as text."""
    if isinstance(value, Mapping):
        return {str(k): as_jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray) or isinstance(value, list | tuple):
        array = np.asarray(value)
        if np.iscomplexobj(array):
            if np.all(array.imag == 0):
                return array.real.tolist()
            return {"real": array.real.tolist(), "imag": array.imag.tolist()}
        if array.dtype.kind in "biuf":
            return array.tolist()
        return [as_jsonable(v) for v in value]
    if isinstance(value, complex | np.complexfloating):
        return {"real": float(value.real), "imag": float(value.imag)}
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, bool | int | float | str):
        return value
    # Anything else a design holds (a StateSpace, a function) is reported by its text: a report must never
    # fail after the run it reports on has finished.
    return str(value)
