"""Making a controller and connecting it to a lab: the checks that run once, before the first sample.

:func:`make_controller` turns what a user gives (nothing, ``"file.py:Class"``, ``"module:Class"``, a
class, an instance) into a controller.  :func:`connect` checks it against the lab's ports once --
its sample time, the port names it declares, the signals the lab's own panels expect of the lab's own
controller -- and returns a :class:`Connection`, which tells the runner how to feed it: which outputs
and references it reads, in its order, and where its inputs go.  Nothing of this is checked again
in the hot loop.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from reglab.errors import ReglabError, code_location
from reglab.imports import load_class, only_class
from reglab.model.lab import Lab
from reglab.model.ports import Ports
from reglab.model.scenario import Scenario
from reglab.validation import number

__all__ = [
    "Connection",
    "connect",
    "design_report",
    "load_controller_class",
    "make_controller",
    "only_controller_class",
    "sample_steps",
]


def load_controller_class(spec: str) -> type:
    """The class named by ``"path/to/file.py:ClassName"`` or ``"package.module:ClassName"``."""
    return load_class(spec, "controller")


def only_controller_class(path_text: str) -> str:
    """The name of the one controller class (a class with ``step``) the file defines; a ReglabError otherwise."""
    return only_class(path_text, "controller", lambda cls: callable(getattr(cls, "step", None)))


def make_controller(lab: Lab, controller: Any, scenario: Scenario) -> Any:
    """A controller from None (the scenario's own), ``"FILE:CLASS"``, ``"MODULE:CLASS"``, a class or an instance.

    A class whose constructor takes one argument is made with ``cls(lab)``, one that takes none with
    ``cls()``; one that needs more (reglab's own controllers, built from a design) with
    ``cls.for_lab(lab, scenario)``, which takes its defaults from the lab.
    """
    if controller is None:
        return _lab_controller(lab, scenario)
    if isinstance(controller, str):
        controller = load_controller_class(controller)
    if inspect.isclass(controller):
        cls: Any = controller
        required = _required_arguments(cls)
        for_lab = getattr(cls, "for_lab", None)
        try:
            if required is not None and required <= 1:
                call = f"{cls.__name__}({'lab' if required else ''})"
                controller = cls(lab) if required else cls()
            elif callable(for_lab):
                call = f"{cls.__name__}.for_lab(lab, scenario)"
                controller = for_lab(lab, scenario)
            else:
                raise ReglabError(
                    f"controller {cls.__name__}'s constructor takes {required} arguments; give it none or one "
                    "(the lab), or a class method for_lab(lab, scenario)"
                )
        except ReglabError:
            raise
        except (Exception, SystemExit) as exc:
            where = code_location(exc, cls)
            raise ReglabError(f"controller {call} failed: {type(exc).__name__}: {exc}{where}").caused_by(exc) from None
    if not callable(getattr(controller, "step", None)):
        raise ReglabError(
            f"controller {type(controller).__name__} has no step(t, y, r) method; see reglab.controllers.Controller"
        )
    return controller


def _lab_controller(lab: Lab, scenario: Scenario) -> Any:
    """The scenario's own controller; a design that fails for in-range parameters says which ones are set."""
    try:
        return scenario.controller(lab)
    except (ReglabError, ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
        # The parameters passed their own checks when the lab was made: whatever fails now is the design.
        failure: Exception = exc
    declared = lab.parameter_type.declaration()
    base = {**{k: i.default for k, i in declared.items()}, **lab.parameter_sets[lab.parameter_set]}
    changed = {k: v for k, v in lab.params.as_dict().items() if base.get(k) != v}
    given = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in changed.items())
    where = f" with {given}" if given else ""
    raise ReglabError(
        f"lab {lab.name}'s controller cannot be designed for parameter set {lab.parameter_set}{where}: "
        f"{type(failure).__name__}: {failure}; move those parameters toward the set's values"
    ).caused_by(failure) from None


def _required_arguments(cls: type) -> int | None:
    """How many arguments without a default ``cls(...)`` needs (None when its signature cannot be read)."""
    try:
        parameters = inspect.signature(cls).parameters.values()
    except (TypeError, ValueError):
        return None
    kinds = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return sum(1 for p in parameters if p.kind in kinds and p.default is p.empty)


@dataclass(frozen=True)
class Connection:
    """How a controller is wired to a lab, decided once when it connects.

    Attributes
    ----------
    controller : object
        The controller.
    sample_time : float
        Its sample time, s: a whole number ``nstep`` of physics steps.
    nstep : int
    output_index, reference_index : ndarray or None
        The lab outputs (references) ``step`` receives, in the controller's order; None: all, in the
        lab's order.
    input_index : ndarray or None
        Where the entries ``step`` returns go among the lab's inputs; None: all, in order.
    n_returned : int
        How many inputs ``step`` returns.
    own : bool
        Whether it is the scenario's own controller (its signals are then checked against the lab's panels).
    """

    controller: Any
    sample_time: float
    nstep: int
    output_index: np.ndarray | None
    reference_index: np.ndarray | None
    input_index: np.ndarray | None
    n_returned: int
    own: bool

    @property
    def name(self) -> str:
        return type(self.controller).__name__

    def signal_names(self) -> list[str]:
        """The controller's own signals (``signal_names``), as text."""
        return [str(n) for n in getattr(self.controller, "signal_names", ()) or ()]


def _declared(controller: Any, attribute: str, ports: Ports[Any], lab: Lab, *, verb: str) -> np.ndarray | None:
    """The positions of the ports ``controller.<attribute>`` names (None when it names none)."""
    names = getattr(controller, attribute, None)
    if names is None:
        return None
    if isinstance(names, str) or not isinstance(names, Sequence):
        raise ReglabError(
            f"controller {type(controller).__name__}.{attribute} must be a sequence of {ports.kind} names; "
            f"got {names!r}"
        )
    names = [str(n) for n in names]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ReglabError(f"controller {type(controller).__name__}.{attribute} names {', '.join(twice)} twice")
    missing = [n for n in names if n not in ports]
    if missing:
        raise ReglabError(
            f"controller {type(controller).__name__} {verb} {ports.kind} {', '.join(map(repr, missing))}, which lab "
            f"{lab.name} does not have; its {ports.kind}s are {', '.join(ports.names) or 'none'}"
        )
    index = np.array(ports.indices(names), dtype=int)
    return None if np.array_equal(index, np.arange(len(ports))) else index


def design_report(controller: Any) -> dict[str, Any]:
    """The controller's ``design`` (a mapping of names to numbers), or {} when it has none."""
    design = getattr(controller, "design", None)
    if design is None:
        return {}
    if not isinstance(design, Mapping):
        raise ReglabError(
            f"controller {type(controller).__name__}.design must be a dict of the design's numbers; "
            f"got {type(design).__name__}"
        )
    return dict(design)


def sample_steps(lab: Lab, sample_time: Any, what: str) -> tuple[float, int]:
    """``(Ts, k)``: a sample time (s) that is a whole number ``k`` of the lab's physics steps, or a ReglabError."""
    ts = number(sample_time, what, low=0.0, low_open=True, unit="s")
    dt = lab.plant.plant_timestep()
    k = round(ts / dt)
    if k < 1 or abs(k * dt - ts) > 1e-9 * ts:
        raise ReglabError(f"{what} {ts:g} s is not a whole multiple of the physics time step {dt:g} s")
    return k * dt, k


def connect(lab: Lab, controller: Any, scenario: Scenario, *, own: bool = False) -> Connection:
    """Check ``controller`` against ``lab`` once and say how the runner feeds it (see :class:`Connection`)."""
    name = type(controller).__name__
    declared = getattr(controller, "sample_time", None)
    ts, k = sample_steps(lab, lab.control_period if declared is None else declared, f"controller {name} sample_time")
    outputs = _declared(controller, "outputs", lab.outputs, lab, verb="reads")
    references = _declared(controller, "references", lab.references, lab, verb="reads")
    inputs = _declared(controller, "inputs", lab.inputs, lab, verb="writes")
    declared_inputs = getattr(controller, "inputs", None)
    signal_names = getattr(controller, "signal_names", None)
    if signal_names is not None:
        if isinstance(signal_names, str) or not isinstance(signal_names, Sequence):
            raise ReglabError(
                f"controller {name}.signal_names must be a sequence of names (a tuple of str); got {signal_names!r}"
            )
        if len(signal_names) and not callable(getattr(controller, "signals", None)):
            raise ReglabError(
                f"controller {name} declares signal_names but has no signals() method; add signals() returning one "
                "value per name, or drop signal_names"
            )
    if callable(getattr(type(controller), "design", None)):
        raise ReglabError(
            f"controller {name}.design is a method; reglab reads design as a dict of the design's numbers "
            "(printed by reglab run --json): rename the method, or make design a dict or a property"
        )
    n_returned = len(lab.inputs) if declared_inputs is None else len(declared_inputs)
    if own:
        signals = [str(n) for n in getattr(controller, "signal_names", ()) or ()]
        for what, column in lab.signal_columns(scenario):
            if column.partition(".")[2] not in signals:
                raise RuntimeError(
                    f"lab {lab.name}, scenario {scenario.name}: {what} names {column!r}, which its controller "
                    f"{name} does not report; it reports {', '.join(signals) or 'no signals'}"
                )
    return Connection(controller, ts, k, outputs, references, inputs, n_returned, own)
