"""A lab's parameters: a typed, frozen declaration with unit, range, description and group per field.

Each lab declares its parameters as a frozen dataclass whose fields are made by :func:`quantity`
(a number with unit and accepted range) or :func:`choice` (one of a few words)::

    @dataclass(frozen=True)
    class PendulumParameters(Parameters):
        m: float = quantity(1.0, "kg", "pendulum mass", group="plant", low=1e-6, high=1e4)
        g: float = quantity(1.0, "m/s^2", "gravitational acceleration", group="plant", low=0.0, high=100.0)

Lab code reads ``lab.params.m`` (a misspelt name is an AttributeError that the type checker reports
before anything runs); the declaration drives ``--set NAME=VALUE``, ``reglab list`` and validation.
Every value is checked when a parameter object is made, and :meth:`Parameters.check` adds the checks
that involve several parameters.  The groups say what a parameter is: ``plant`` (the physics),
``controller`` (the default controller's design), ``scenario`` (what the scenarios do) and
``numerics`` (time steps, sample times).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, Self

from reglab.errors import ReglabError
from reglab.validation import interval, number

__all__ = ["GROUPS", "Group", "NoParameters", "ParameterInfo", "Parameters", "choice", "quantity"]

Group = Literal["plant", "controller", "scenario", "numerics"]
#: The parameter groups, in the order they are listed.
GROUPS: tuple[Group, ...] = ("plant", "controller", "scenario", "numerics")
_KEY = "reglab"


@dataclass(frozen=True)
class ParameterInfo:
    """What one parameter is: its unit, accepted values, description and group."""

    name: str
    default: float | str
    unit: str
    description: str
    group: Group
    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    finite: bool = True
    choices: tuple[str, ...] | None = None

    def accepted(self) -> str:
        """The accepted values in words, e.g. ``"a number in [0, 10] V"`` or ``"one of plugin, native"``."""
        if self.choices is not None:
            return "one of " + ", ".join(self.choices)
        return interval(self.low, self.high, low_open=self.low_open, high_open=self.high_open, unit=self.unit)

    def parse(self, value: Any) -> float | str:
        """``value`` (a number, or text from the command line) checked and typed; ReglabError otherwise."""
        if self.choices is not None:
            if not isinstance(value, str) or value not in self.choices:
                raise ReglabError(f"parameter {self.name} = {value!r} is not accepted; use {self.accepted()}")
            return value
        return number(
            value,
            f"parameter {self.name}",
            low=self.low,
            high=self.high,
            low_open=self.low_open,
            high_open=self.high_open,
            unit=self.unit,
            finite=self.finite,
        )

    def to_dict(self) -> dict[str, Any]:
        """For ``reglab list --json``."""
        return {
            "name": self.name,
            "default": self.default,
            "unit": self.unit,
            "description": self.description,
            "group": self.group,
            "accepted": self.accepted(),
            **({"choices": list(self.choices)} if self.choices is not None else {"low": self.low, "high": self.high}),
        }


def quantity(
    default: float,
    unit: str,
    description: str,
    *,
    group: Group,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
    finite: bool = True,
) -> Any:
    """A numeric parameter field: ``default`` in ``unit``, accepted in ``[low, high]`` (ends open where asked)."""
    info = ParameterInfo("", float(default), unit, description, group, low, high, low_open, high_open, finite)
    return dataclasses.field(default=float(default), metadata={_KEY: info})


def choice(default: str, choices: Sequence[str], description: str, *, group: Group) -> Any:
    """A parameter field that is one of ``choices`` (words, no unit)."""
    if default not in tuple(choices):
        raise ValueError(f"choice default {default!r} is not among {choices}")
    info = ParameterInfo("", default, "", description, group, choices=tuple(choices))
    return dataclasses.field(default=default, metadata={_KEY: info})


class Parameters:
    """Base class of a lab's parameter declaration (subclass it as a frozen dataclass; see the module docstring)."""

    #: Filled in for each subclass: the declaration of every field, by name.
    _declaration: ClassVar[dict[str, ParameterInfo]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        # The dataclass decorator runs after this: collect the fields lazily (see declaration()).
        cls._declaration = {}

    @classmethod
    def declaration(cls) -> dict[str, ParameterInfo]:
        """Every parameter's :class:`ParameterInfo`, by name, in declaration order."""
        if not cls._declaration:
            if not dataclasses.is_dataclass(cls):
                raise TypeError(f"{cls.__name__} must be a frozen dataclass")
            out = {}
            for f in dataclasses.fields(cls):
                info = f.metadata.get(_KEY)
                if info is None:
                    raise TypeError(f"{cls.__name__}.{f.name} must be made with quantity() or choice()")
                out[f.name] = dataclasses.replace(info, name=f.name)
            cls._declaration = out
        return cls._declaration

    def __post_init__(self) -> None:
        for name, info in self.declaration().items():
            object.__setattr__(self, name, info.parse(getattr(self, name)))
        self.check()

    def check(self) -> None:
        """Checks across parameters; a subclass raises ReglabError naming the parameters and what is accepted."""

    @classmethod
    def resolve(cls, *sources: Mapping[str, Any], owner: str = "") -> Self:
        """The defaults with each mapping of ``sources`` applied in turn (names and values checked)."""
        declared = cls.declaration()
        values: dict[str, Any] = {}
        for source in sources:
            for key, value in source.items():
                if key not in declared:
                    where = f" for lab {owner}" if owner else ""
                    raise ReglabError(f"unknown parameter {key!r}{where}; use one of {', '.join(declared)}")
                values[key] = declared[key].parse(value)
        return cls(**values)

    def as_dict(self) -> dict[str, float | str]:
        """Every value by name (for JSON and for display)."""
        return {name: getattr(self, name) for name in self.declaration()}

    def replace(self, **changes: Any) -> Self:
        """A copy with ``changes`` applied (each checked)."""
        return self.resolve(self.as_dict(), changes)


@dataclass(frozen=True)
class NoParameters(Parameters):
    """The declaration of a lab without parameters."""
