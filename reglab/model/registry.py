"""The labs reglab knows, by name; each is imported only when asked for."""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import Any

from reglab.errors import ReglabError
from reglab.model.lab import Lab

__all__ = ["LABS", "as_lab", "lab_class", "lab_names", "load_lab"]

#: Lab name -> "module:class".  One lab = one MJCF file in assets/mjcf + one module in labs/.
LABS: dict[str, str] = {
    "dc_motor": "reglab.labs.dc_motor:DCMotorLab",  # Lab 1
    "feedforward": "reglab.labs.feedforward:FeedforwardLab",  # Lab 2 (a python-control LTI plant, no MuJoCo model)
    "pendulum": "reglab.labs.pendulum:PendulumLab",  # Lab 3
    "tanks": "reglab.labs.tanks:TanksLab",  # Lab 4
    "fivebar": "reglab.labs.fivebar:FiveBarLab",  # Lab 5
    "furuta": "reglab.labs.furuta:FurutaLab",  # Lab 6
    "belt_drive": "reglab.labs.belt_drive:BeltDriveLab",  # thesis 2.3: a belt transmission as a joint equality
    "two_masses": "reglab.labs.two_masses:TwoMassesLab",  # thesis 2.4: two masses and a spring, acausally
}


def lab_names() -> list[str]:
    """The registered labs' names."""
    return list(LABS)


def lab_class(name: str) -> type[Lab[Any]]:
    """The Lab subclass registered as ``name``."""
    if not isinstance(name, str) or name not in LABS:
        raise ReglabError(f"unknown lab {name!r}; use one of {', '.join(LABS)}")
    module_name, _, class_name = LABS[name].partition(":")
    cls: type[Lab[Any]] = getattr(importlib.import_module(module_name), class_name)
    return cls


def load_lab(name: str, parameter_set: str | None = None, overrides: Mapping[str, Any] | None = None) -> Lab[Any]:
    """An instance of lab ``name`` with parameter set ``parameter_set`` and ``overrides`` applied."""
    return lab_class(name)(parameter_set, overrides)


def check_overrides(overrides: Any) -> None:
    """A ReglabError unless ``overrides`` is None or a mapping of parameter names to values."""
    if overrides is not None and not isinstance(overrides, Mapping):
        raise ReglabError(
            "overrides must be a mapping of parameter names to values, e.g. {'m': 2.0}; "
            f"got {type(overrides).__name__}"
        )


def as_lab(lab: str | Lab[Any], parameter_set: str | None, overrides: Mapping[str, Any] | None) -> Lab[Any]:
    """``lab`` itself when it is an instance (then without a set or overrides), else :func:`load_lab` of it."""
    check_overrides(overrides)
    if isinstance(lab, Lab):
        if parameter_set is not None or overrides:
            raise ReglabError("pass params and overrides when the lab is given by name, not with a Lab instance")
        return lab
    return load_lab(lab, parameter_set, overrides)
