"""Set-up work done once per sweep: designs and linearizations reused across members.

A sweep's members often differ only where a design does not look: a gain sweep changes the LQ
weights but not the plant, so every member linearizes the same model at the same operating point
and designs the same Kalman filter.  Inside :func:`design_memo` (the engine opens one per call of
:func:`reglab.simulation.engine.run_members`), the functions decorated with :func:`memoized` remember their
results by the exact values of their arguments (arrays and models by their bytes) and hand each
caller a deep copy.  The functions are deterministic (one BLAS thread), so a remembered result is
the one a new computation would give, bit for bit; outside a memo, nothing changes.
:func:`made_once` does the same for what a lab makes from its own parameters (its compiled model,
its definition), keyed by the values of the parameters it was seen to read.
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


def active() -> dict[Any, Any] | None:
    """The memo's store while a :func:`design_memo` block is open, else None."""
    return _store.get()


class ReadRecorder:
    """Stands in for a parameters object and notes which of them are read.

    Anything but a parameter (``as_dict``, ``replace``, a method of the parameters' class) could read
    any of them, so it counts as reading all of them (``everything``).  A recorder may stand in for
    another: both note the read.
    """

    def __init__(self, params: Any):
        fields = params._fields if isinstance(params, ReadRecorder) else type(params).declaration()
        object.__setattr__(self, "_params", params)
        object.__setattr__(self, "_fields", fields)
        object.__setattr__(self, "names", set())
        object.__setattr__(self, "everything", False)

    def __getattr__(self, name: str) -> Any:
        if name in object.__getattribute__(self, "_fields"):
            self.names.add(name)
        else:
            object.__setattr__(self, "everything", True)
        return getattr(object.__getattribute__(self, "_params"), name)


_MISSING = object()


def made_once(owner: Any, what: tuple[Any, ...], make: Callable[[], R]) -> R:
    """``make()``; inside a memo, its result remembered for equal values of the parameters it reads.

    ``make`` is a function of ``owner.params`` (a lab's parameters): it runs under a
    :class:`ReadRecorder` standing in for them, so the parameters it reads are known, and equal values
    of one of its recorded read sets mean the same path through it, the same reads and the same result.
    Results are remembered per ``(type(owner), *what)``; ``make`` may itself call :func:`made_once`.
    """
    store = _store.get()
    if store is None:
        return make()
    traces = (type(owner), what, "parameters read")

    def key(names: tuple[str, ...]) -> tuple[Any, ...]:
        return (type(owner), *what, tuple((n, repr(getattr(owner.params, n))) for n in names))

    for names in store.get(traces, ()):
        found = store.get(key(names), _MISSING)
        if found is not _MISSING:
            return found
    params, recorder = owner.params, ReadRecorder(owner.params)
    owner.params = recorder
    try:
        value = make()
    finally:
        owner.params = params
    declared = tuple(type(owner).parameter_type.declaration())
    names = declared if recorder.everything else tuple(n for n in declared if n in recorder.names)
    if names not in store.setdefault(traces, []):
        store[traces].append(names)
    store[key(names)] = value
    return value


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
    import mujoco

    if isinstance(value, control.StateSpace):
        return (
            "ss",
            value_key(value.A),
            value_key(value.B),
            value_key(value.C),
            value_key(value.D),
            value_key(value.dt),
        )
    if isinstance(value, mujoco.MjModel):
        # Serializing a model costs more than the linearization it keys is worth remembering for, and
        # inside a memo a model is not edited (its members share it: see Lab.build_model), so its key is
        # kept by identity; the entry holds the model, so the id is not reused while the entry lives.
        store = _store.get()
        kept = None if store is None else store.get(("model key", id(value)))
        if kept is not None and kept[0] is value:
            return kept[1]
        size = mujoco.mj_sizeModel(value)
        buffer = np.empty(size, dtype=np.uint8)
        mujoco.mj_saveModel(value, None, buffer)
        key = ("model", hashlib.blake2b(buffer.tobytes()).digest())
        if store is not None:
            store[("model key", id(value))] = (value, key)
        return key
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
