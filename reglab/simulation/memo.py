"""Set-up work done once per sweep: designs reused across members.

A sweep's members often differ only where a design does not look: a gain sweep changes the LQ weights
but not the plant, so every member designs the same Kalman filter for the same plant (the plant model
and its linearization are shared by the set-up itself, :class:`reglab.simulation.run.SetupCache`).
Inside :func:`design_memo` (the engine opens one per call of
:func:`reglab.simulation.engine.run_members`), the functions decorated with :func:`memoized` remember
their results by the exact values of their arguments (arrays and models by their bytes) and hand each
caller a deep copy.  The functions are deterministic (one BLAS thread), so a remembered result is the
one a new computation would give, bit for bit; outside a memo, nothing changes.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any, ParamSpec, TypeVar

import numpy as np

P = ParamSpec("P")
R = TypeVar("R")

_store: ContextVar[dict[Any, Any] | None] = ContextVar("reglab_design_memo", default=None)


class _UnkeyableError(TypeError):
    """An argument whose value cannot be a key: the call is computed, not remembered."""


@contextmanager
def design_memo() -> Iterator[dict[Any, Any]]:
    """Remember the decorated functions' results inside the block (nested blocks share the outer one)."""
    if _store.get() is not None:
        yield _store.get()  # type: ignore[misc]
        return
    store: dict[Any, Any] = {}
    token = _store.set(store)
    try:
        yield store
    finally:
        _store.reset(token)


def value_key(value: Any) -> Any:
    """A hashable key equal for equal values (arrays and models by their bytes); a TypeError when there is none."""
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return ("f", value.hex())  # -0.0 and 0.0 differ; NaN is NaN
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            raise _UnkeyableError
        return ("a", value.dtype.str, value.shape, hashlib.blake2b(np.ascontiguousarray(value).tobytes()).digest())
    if isinstance(value, np.generic):
        return value_key(value.item())
    if isinstance(value, tuple | list):
        return (type(value).__name__, tuple(value_key(v) for v in value))
    if isinstance(value, dict):
        return ("d", tuple(sorted((str(k), value_key(v)) for k, v in value.items())))
    import control

    if isinstance(value, control.StateSpace):
        return (
            "ss",
            value_key(value.A),
            value_key(value.B),
            value_key(value.C),
            value_key(value.D),
            value_key(value.dt),
        )
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (
            type(value).__qualname__,
            tuple((f.name, value_key(getattr(value, f.name))) for f in dataclasses.fields(value)),
        )
    raise _UnkeyableError


def memoized(function: Callable[P, R]) -> Callable[P, R]:
    """Remember ``function``'s results inside :func:`design_memo` (see the module docstring)."""

    @functools.wraps(function)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        store = _store.get()
        if store is None:
            return function(*args, **kwargs)
        try:
            key = (function.__module__, function.__qualname__, value_key(args), value_key(kwargs))
        except _UnkeyableError:
            return function(*args, **kwargs)
        if key not in store:
            store[key] = function(*args, **kwargs)
        return copy.deepcopy(store[key])

    return wrapper
