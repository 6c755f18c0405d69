"""Which labs there are, and how a lab given by text, class or instance becomes a lab.

A lab is known by name when an installed package registers it under the entry-point group
``reglab.labs`` (reglab registers its own eight that way, in its ``pyproject.toml``)::

    [project.entry-points."reglab.labs"]
    mass_spring = "my_labs.mass_spring:MassSpringLab"

Anywhere a lab is asked for -- every command's ``LAB``, every API function's ``lab`` -- it may also be
given as ``FILE.py:CLASS`` (or ``FILE.py`` when the file defines one lab), ``MODULE:CLASS``, a
:class:`~reglab.model.lab.Lab` subclass or, where the function makes no lab of its own, an instance.
"""

from __future__ import annotations

import importlib.metadata
import inspect
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypeAlias

from reglab.errors import ReglabError
from reglab.imports import load_class, looks_like_class_text, only_class, source_file
from reglab.model.lab import Lab

__all__ = [
    "ENTRY_POINT_GROUP",
    "LabLike",
    "LabRecipe",
    "as_lab",
    "lab_class",
    "lab_names",
    "lab_recipe",
    "lab_reference",
    "load_lab",
]

#: The entry-point group under which packages register labs.
ENTRY_POINT_GROUP = "reglab.labs"

#: What a caller may pass as a lab.
LabLike: TypeAlias = "str | type[Lab[Any]] | Lab[Any]"

_found: tuple[tuple[str, ...], dict[str, importlib.metadata.EntryPoint]] | None = None


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    """The registered labs by name, found again when ``sys.path`` changes."""
    global _found
    key = tuple(sys.path)
    if _found is not None and _found[0] == key:
        return _found[1]
    found: dict[str, importlib.metadata.EntryPoint] = {}
    owners: dict[str, str] = {}
    for point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        owner = point.dist.name if point.dist is not None else "?"
        if point.name in found and found[point.name].value != point.value:
            raise ReglabError(
                f"two installed packages register a lab named {point.name!r}: {owners[point.name]} "
                f"({found[point.name].value}) and {owner} ({point.value}); uninstall one of them"
            )
        found.setdefault(point.name, point)
        owners.setdefault(point.name, owner)
    _found = (key, found)
    return found


def lab_names() -> list[str]:
    """The registered labs' names (entry points of the group :data:`ENTRY_POINT_GROUP`)."""
    return list(_entry_points())


def _is_lab_class(value: Any) -> bool:
    return inspect.isclass(value) and issubclass(value, Lab) and "name" in vars(value)


def lab_class(lab: str | type[Lab[Any]]) -> type[Lab[Any]]:
    """The Lab subclass ``lab`` names: a registered name, ``FILE.py[:CLASS]``, ``MODULE:CLASS``, or the class."""
    if _is_lab_class(lab):
        return lab  # type: ignore[return-value]
    if not isinstance(lab, str):
        raise ReglabError(
            f"a lab must be a registered name, 'FILE.py:CLASS', 'MODULE:CLASS', a Lab subclass or a Lab; "
            f"got {type(lab).__name__}"
        )
    if looks_like_class_text(lab):
        text = f"{lab}:{only_class(lab, 'lab', _is_lab_class, reuse=True)}" if lab.endswith(".py") else lab
        cls = load_class(text, "lab", reuse=True)
        if not _is_lab_class(cls):
            raise ReglabError(f"{text!r} is not a lab: a lab is a subclass of reglab.Lab with a name")
        return cls
    points = _entry_points()
    if lab not in points:
        raise ReglabError(
            f"unknown lab {lab!r}; use one of {', '.join(points)}, or FILE.py:CLASS for a lab of your own"
        )
    point = points[lab]
    try:
        cls = point.load()
    except Exception as exc:
        raise ReglabError(
            f"lab {lab!r} is registered as {point.value}, which does not load: {type(exc).__name__}: {exc}"
        ).caused_by(exc) from None
    if not _is_lab_class(cls):
        raise ReglabError(f"lab {lab!r} is registered as {point.value}, which is not a reglab.Lab subclass")
    if cls.name != lab:
        raise ReglabError(
            f"lab {lab!r} is registered as {point.value}, whose name is {cls.name!r}: make the two the same"
        )
    return cls


def lab_reference(cls: type[Lab[Any]]) -> str | None:
    """Text any process turns back into ``cls`` with :func:`lab_class`: its registered name, the file it
    came from (``/abs/path.py:CLASS``) or ``MODULE:CLASS``; None for a class made in a notebook."""
    point = _entry_points().get(cls.name)
    if point is not None and point.value == f"{cls.__module__}:{cls.__qualname__}":
        return cls.name
    source = source_file(cls)
    if source is not None:
        return f"{source}:{cls.__qualname__}"
    if cls.__module__ in ("__main__", "__mp_main__") or "<locals>" in cls.__qualname__:
        return None
    return f"{cls.__module__}:{cls.__qualname__}"


def load_lab(lab: str | type[Lab[Any]], parameter_set: str | None = None, overrides: Mapping[str, Any] | None = None):
    """An instance of ``lab`` (see :func:`lab_class`) with parameter set ``parameter_set`` and ``overrides``."""
    check_overrides(overrides)
    return lab_class(lab)(parameter_set, overrides)


def check_overrides(overrides: Any) -> None:
    """A ReglabError unless ``overrides`` is None or a mapping of parameter names to values."""
    if overrides is not None and not isinstance(overrides, Mapping):
        raise ReglabError(
            "overrides must be a mapping of parameter names to values, e.g. {'m': 2.0}; "
            f"got {type(overrides).__name__}"
        )


def as_lab(lab: LabLike, parameter_set: str | None, overrides: Mapping[str, Any] | None) -> Lab[Any]:
    """``lab`` itself when it is an instance (then without a set or overrides), else :func:`load_lab` of it."""
    check_overrides(overrides)
    if isinstance(lab, Lab):
        if parameter_set is not None or overrides:
            raise ReglabError("pass params and overrides when the lab is given by name or class, not with a Lab")
        return lab
    return load_lab(lab, parameter_set, overrides)


@dataclass(frozen=True)
class LabRecipe:
    """How to make a lab again, in this process or another: its class, parameter set and overrides."""

    cls: type[Lab[Any]]
    parameter_set: str | None
    overrides: Mapping[str, Any]

    @property
    def name(self) -> str:
        return self.cls.name

    def portable(self, what: str) -> str:
        """What a worker process is sent: the class's :func:`lab_reference`; a ReglabError if it has none."""
        reference = lab_reference(self.cls)
        if reference is None:
            raise ReglabError(
                f"lab class {self.cls.__qualname__} is defined where other processes cannot import it (a "
                f"notebook or a function); put it in a .py file, or run {what} with workers=1"
            )
        return reference


def lab_recipe(lab: LabLike, parameter_set: str | None, overrides: Mapping[str, Any] | None) -> LabRecipe:
    """What each run of a sweep makes its lab from.  An instance gives its class, set and overrides."""
    check_overrides(overrides)
    if isinstance(lab, Lab):
        if parameter_set is not None or overrides:
            raise ReglabError("pass params and overrides when the lab is given by name or class, not with a Lab")
        if set(lab.scenarios) != set(lab.scenarios_made):
            added = ", ".join(sorted(set(lab.scenarios) ^ set(lab.scenarios_made)))
            raise ReglabError(
                f"each member's lab is made again from {type(lab).__name__}, which does not have the scenarios "
                f"added to (or removed from) this instance ({added}); make them in the task's make_scenarios"
            )
        return LabRecipe(type(lab), lab.parameter_set, dict(lab.overrides))
    cls = lab_class(lab)
    cls.resolve(parameter_set, overrides)  # an unknown set or a bad value is refused here, before any member
    return LabRecipe(cls, parameter_set, dict(overrides or {}))
