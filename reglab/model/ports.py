"""A lab's named ports: its states, inputs, measured outputs and references, with units and ranges.

The ports are the lab's contract with a controller.  A controller's ``step(t, y, r)`` receives the
outputs ``y`` and the references ``r`` and returns the inputs, each in the order of the lab's ports;
a controller asks for a channel by name (``lab.outputs.index("theta")``) or declares the names it
reads and writes (``outputs = ("theta",)``, see :mod:`reglab.controllers.base`), and the runner then
hands it exactly those, in its order, whatever order the lab or its MJCF file keeps them in.

* :class:`StatePort`: an entry of the state ``[qpos, qvel, act]``; its range is where the state is
  valid (outside it the run has diverged).
* :class:`InputPort`: an actuator's control; its range is the actuator's (``ctrlrange``), and it is
  either ``absolute`` or a ``deviation`` from the operating point's value (the runner adds it).
* :class:`OutputPort`: a measurement (a MuJoCo sensor, or a state read directly) plus seeded
  uniform noise; ``wrap`` folds an angle into ``[-pi, pi)``.
* :class:`ReferencePort`: a reference the controller is given; its range is what the lab's
  scenarios may ask for.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, Literal, TypeVar, overload

from reglab.errors import ReglabError

__all__ = ["InputPort", "OutputPort", "Port", "Ports", "ReferencePort", "StatePort", "range_text"]


def range_text(low: float, high: float, unit: str = "", *, wrap: bool = False) -> str:
    """``[-20, 20] N m``, ``>= 0 V``, ``any``: a port's range in words."""
    unit = f" {unit}" if unit else ""
    if wrap:
        return f"[-pi, pi){unit}"
    if math.isinf(low) and math.isinf(high):
        return "any"
    if math.isinf(high):
        return f">= {low:g}{unit}"
    if math.isinf(low):
        return f"<= {high:g}{unit}"
    return f"[{low:g}, {high:g}]{unit}"


@dataclass(frozen=True)
class Port:
    """A named signal with its unit, a description and its range ``[low, high]``."""

    name: str
    unit: str
    description: str = ""
    low: float = -math.inf
    high: float = math.inf

    kind: ClassVar[str] = "port"

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("_", "a").isalnum():
            raise ValueError(f"port name {self.name!r} must be a non-empty identifier")
        if not self.low <= self.high:
            raise ValueError(f"port {self.name}: low = {self.low} must not exceed high = {self.high}")

    @property
    def range(self) -> str:
        return range_text(self.low, self.high, self.unit)

    def to_dict(self) -> dict[str, Any]:
        """The port as plain data (``reglab list LAB --json``); infinite bounds as None."""
        return {
            "name": self.name,
            "unit": self.unit,
            "low": self.low if math.isfinite(self.low) else None,
            "high": self.high if math.isfinite(self.high) else None,
            "range": self.range,
            "description": self.description,
        }


@dataclass(frozen=True)
class StatePort(Port):
    """An entry of the plant's state; outside ``[low, high]`` the run has diverged.

    A MuJoCo plant's state is ``[qpos, qvel, act]``; each port says which entry it is by name:
    ``joint`` with ``quantity`` ``"position"`` or ``"velocity"`` (a hinge's or slide's), or ``actuator``
    with ``entry`` (the actuator's activation, ``act``, entry 0 unless it has several).  The lab's state
    ports must then come in the order of those entries: a reordered list is refused when the lab is made.
    """

    joint: str = ""
    quantity: Literal["position", "velocity"] = "position"
    actuator: str = ""
    entry: int = 0
    kind: ClassVar[str] = "state"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.joint and self.actuator:
            raise ValueError(f"state {self.name}: give a joint or an actuator, not both")
        if self.quantity not in ("position", "velocity"):
            raise ValueError(f"state {self.name}: quantity must be 'position' or 'velocity'")

    @property
    def element(self) -> str:
        """What the port names in the model, in words: ``joint hinge's velocity``, ``actuator motor's act[0]``."""
        if self.joint:
            return f"joint {self.joint}'s {self.quantity}"
        if self.actuator:
            return f"actuator {self.actuator}'s act[{self.entry}]"
        return "nothing"


@dataclass(frozen=True)
class InputPort(Port):
    """An actuator's control: its range is the actuator's, ``variable`` says what the controller's value means.

    ``actuator`` names the MuJoCo actuator (the port's own name when empty): the runner writes each
    input into ``ctrl`` by that name.  ``absolute``: the value is applied as it is.  ``deviation``:
    the value is a deviation from ``operating_value``, which the runner adds before the actuator sees it.
    """

    actuator: str = ""
    variable: Literal["absolute", "deviation"] = "absolute"
    operating_value: float = 0.0
    kind: ClassVar[str] = "input"

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.variable not in ("absolute", "deviation"):
            raise ValueError(f"input {self.name}: variable must be 'absolute' or 'deviation'")

    @property
    def meaning(self) -> str:
        """``absolute``, or ``deviation from 1 V``."""
        if self.variable == "absolute":
            return "absolute"
        return f"deviation from {self.operating_value:g}{f' {self.unit}' if self.unit else ''}"

    def to_dict(self) -> dict[str, Any]:
        return {
            **super().to_dict(),
            "actuator": self.actuator or self.name,
            "variable": self.variable,
            "operating_value": self.operating_value,
        }


@dataclass(frozen=True)
class OutputPort(Port):
    """A measured output: a MuJoCo ``sensor`` (``"name[j]"`` picks entry j) or a ``state`` read directly.

    Uniform noise of width ``noise_width`` (in ``[-w/2, w/2]``, the thesis's choice; variance
    ``w**2 / 12``) is added at every sample.  ``wrap`` folds the reading into ``[-pi, pi)`` (an
    angle that may turn many times).
    """

    sensor: str = ""
    state: str = ""
    noise_width: float = 0.0
    wrap: bool = False
    kind: ClassVar[str] = "output"

    def __post_init__(self) -> None:
        super().__post_init__()
        if bool(self.sensor) == bool(self.state):
            raise ValueError(f"output {self.name}: give exactly one of sensor= and state=")
        if not (math.isfinite(self.noise_width) and self.noise_width >= 0):
            raise ValueError(f"output {self.name}: noise_width must be finite and >= 0")

    @property
    def noise_variance(self) -> float:
        """Variance of one sample of the noise, ``noise_width**2 / 12``."""
        return self.noise_width**2 / 12.0

    @property
    def range(self) -> str:
        return range_text(self.low, self.high, self.unit, wrap=self.wrap)

    def to_dict(self) -> dict[str, Any]:
        source = {"sensor": self.sensor} if self.sensor else {"state": self.state}
        return {**super().to_dict(), **source, "noise_width": self.noise_width, "wrap": self.wrap}


@dataclass(frozen=True)
class ReferencePort(Port):
    """A reference signal; ``[low, high]`` is what the lab's scenarios may ask for."""

    kind: ClassVar[str] = "reference"


P = TypeVar("P", bound=Port)


class Ports(Generic[P]):
    """The ports of one kind, in order, addressed by position or by name.

    ``ports.index("theta")`` is the position of the port named ``theta`` (a ReglabError naming
    every port when there is none); ``ports["theta"]`` is the port itself.
    """

    def __init__(self, kind: str, ports: Iterable[P]):
        self.kind = kind
        self._ports: tuple[P, ...] = tuple(ports)
        self._index = {p.name: i for i, p in enumerate(self._ports)}
        if len(self._index) != len(self._ports):
            names = [p.name for p in self._ports]
            twice = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f"{kind} names must be unique; {', '.join(twice)} appear twice")

    def __len__(self) -> int:
        return len(self._ports)

    def __iter__(self) -> Iterator[P]:
        return iter(self._ports)

    @overload
    def __getitem__(self, key: int | str) -> P: ...
    @overload
    def __getitem__(self, key: slice) -> tuple[P, ...]: ...
    def __getitem__(self, key: int | str | slice) -> P | tuple[P, ...]:
        if isinstance(key, str):
            return self._ports[self.index(key)]
        return self._ports[key]

    def __contains__(self, name: object) -> bool:
        return name in self._index

    def __repr__(self) -> str:
        return f"Ports({self.kind}: {', '.join(self.names) or 'none'})"

    @property
    def names(self) -> list[str]:
        return [p.name for p in self._ports]

    @property
    def units(self) -> list[str]:
        return [p.unit for p in self._ports]

    def index(self, name: str) -> int:
        """The position of the port ``name``."""
        if name not in self._index:
            raise ReglabError(f"no {self.kind} named {name!r}; the {self.kind}s are {', '.join(self.names) or 'none'}")
        return self._index[name]

    def indices(self, names: Sequence[str]) -> list[int]:
        """The positions of ``names``, in that order."""
        return [self.index(n) for n in names]
