"""The controller protocol: what the lab runner calls, and what it records.

A controller is any object with a ``step`` method::

    class MyController:
        sample_time = 0.01                       # s; optional (the lab's control_period otherwise)

        def __init__(self, lab):                 # optional argument: the Lab being run
            self.gain = 10.0

        def reset(self):                         # optional: called once before a run
            pass

        def step(self, t, y, r):                 # time (s), measured outputs, references
            return self.gain * (r[0] - y[0])     # the inputs, one per lab input

The runner holds ``step``'s result constant until the next sample (zero-order
hold).  ``y`` and ``r`` are read-only views, valid during the call.  Optional
members the runner records when present:

* ``signal_names`` (sequence of str) and ``signals()`` (their values after the
  latest ``step``): any internal signal worth plotting;
* ``signal_units`` (mapping of name to unit);
* ``state_estimate``: an array in the lab's state order (an observer's
  output), updated by each ``step``; give it a value in ``__init__`` or
  ``reset`` (a controller whose ``state_estimate`` is missing or None when the
  run starts records no estimates);
* ``design``: a dict of every gain and the weights that produced it (printed
  by ``reglab run --json``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Controller", "ControllerBase", "as_jsonable"]


@runtime_checkable
class Controller(Protocol):
    """The one method every controller has; see the module docstring for the optional ones."""

    def step(self, t: float, y: np.ndarray, r: np.ndarray) -> np.ndarray | float:
        """Inputs to hold until the next sample, from time ``t`` (s), measurements ``y`` and references ``r``."""
        ...


class ControllerBase:
    """Convenience base with the optional members filled in; subclasses implement ``step``."""

    sample_time: float | None = None
    signal_names: Sequence[str] = ()
    signal_units: Mapping[str, str] = {}
    state_estimate: np.ndarray | None = None

    def reset(self) -> None:
        """Forget everything from a previous run."""

    def signals(self) -> Sequence[float]:
        return ()

    @property
    def design(self) -> dict[str, Any]:
        return {}


def as_jsonable(value: Any) -> Any:
    """Arrays, complex numbers and numpy scalars as JSON-ready lists, dicts and floats."""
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
    return value
