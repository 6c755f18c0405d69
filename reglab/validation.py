"""Argument checks shared by every package (python-control's style: every argument checked, by name).

One number-in-range validator (:func:`number`), and the checks built on it: a sample time, a seed, a
matrix.  Each raises :class:`reglab.ReglabError` with one line that names the argument, what it got and
what is accepted.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np

from reglab.errors import ReglabError

__all__ = ["as_matrix", "interval", "number", "real_part", "sample_time", "seed"]


def interval(low: float, high: float, *, low_open: bool = False, high_open: bool = False, unit: str = "") -> str:
    """The accepted values as words: ``"a number in [0, 10] V"``, ``"a number > 0 s"``, ``"a number"``."""
    unit = f" {unit}" if unit else ""
    if math.isinf(low) and math.isinf(high):
        return "a number"
    if math.isinf(high):
        return f"a number {'>' if low_open else '>='} {low:g}{unit}"
    if math.isinf(low):
        return f"a number {'<' if high_open else '<='} {high:g}{unit}"
    return f"a number in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}{unit}"


def number(
    value: Any,
    name: str,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
    finite: bool = True,
) -> float:
    """``value`` as a float inside ``[low, high]`` (an end excluded where ``*_open``), or a ReglabError naming ``name``.

    Strings are parsed (they come from the command line); booleans are refused (``True`` is not a
    gain).  NaN is never accepted; infinity only with ``finite=False`` and inside the range.
    """
    accepted = interval(low, high, low_open=low_open, high_open=high_open, unit=unit)
    if isinstance(value, bool) or value is None:
        raise ReglabError(f"{name} must be {accepted}; got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ReglabError(f"{name} must be {accepted}; got {value!r}") from None
    inside = (low < x if low_open else low <= x) and (x < high if high_open else x <= high)
    if math.isnan(x) or (finite and math.isinf(x)) or not inside:
        raise ReglabError(f"{name} = {value!r} is not accepted; use {accepted}")
    return x


def sample_time(value: Any, name: str = "dt", *, high: float = math.inf) -> float:
    """``value`` as a positive, finite number of seconds (at most ``high``)."""
    return number(value, name, low=0.0, low_open=True, high=high, unit="s")


def seed(value: Any, name: str = "seed") -> int:
    """``value`` as a non-negative integer seed (an integral float such as ``3.0`` is accepted; ``1.7`` is not)."""
    if isinstance(value, bool):
        raise ReglabError(f"{name} must be a non-negative integer; got {value!r}")
    if isinstance(value, int | np.integer):
        number_ = int(value)
    else:
        try:
            as_float = float(value)
        except (TypeError, ValueError):
            raise ReglabError(f"{name} must be a non-negative integer; got {value!r}") from None
        if not (math.isfinite(as_float) and as_float.is_integer()):
            raise ReglabError(f"{name} must be a non-negative integer; got {value!r}")
        number_ = int(as_float)
    if number_ < 0:
        raise ReglabError(f"{name} must be a non-negative integer; got {value!r}")
    return number_


def real_part(value: Any, name: str, entries: str = "entries") -> Any:
    """``value``, or its real part when it is complex with a zero imaginary part (``np.linalg.eigvals``
    of real poles); a complex ``value`` with a nonzero one is refused, naming ``name`` (numpy would drop
    it with only a ComplexWarning).  What is not an array at all passes unchanged: the conversion after
    this names the argument.
    """
    try:
        complex_ = np.iscomplexobj(value)
    except (TypeError, ValueError):  # ragged lists and the like
        return value
    if not complex_:
        return value
    imaginary = np.abs(np.imag(value))
    if imaginary.size and float(imaginary.max()) > 0:
        raise ReglabError(
            f"{name} must be real; it has complex {entries} (imaginary parts up to {float(imaginary.max()):.3g})"
        )
    return np.real(value)


def as_matrix(
    value: Any,
    name: str,
    *,
    vector: Literal["column", "row", "diag"] | None = None,
    error: type[ReglabError] = ReglabError,
) -> np.ndarray:
    """``value`` as a finite 2-D float array.

    Scalars become 1x1.  A 1-D array becomes a column (``vector="column"``), a
    row (``"row"``) or a diagonal matrix (``"diag"``, for weights written as
    ``diag(...)``); with ``vector=None`` a 1-D array is an error.

    The error (``error``, a ReglabError subclass) names the matrix, so a caller
    passing six matrices learns which one is wrong.
    """
    if value is None:
        raise error(f"{name} must be a real matrix; got None")
    try:
        complex_ = np.iscomplexobj(value)
    except (TypeError, ValueError):  # ragged lists and the like: the conversion below words it
        complex_ = False
    if complex_:
        # float() of a complex array drops the imaginary part with only a warning: refuse it instead.
        raise error(f"{name} must be a real matrix; got complex values")
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} must be a real matrix; got {type(value).__name__}") from None
    if array.ndim == 0:
        array = array.reshape(1, 1)
    elif array.ndim == 1:
        if vector == "column":
            array = array.reshape(-1, 1)
        elif vector == "row":
            array = array.reshape(1, -1)
        elif vector == "diag":
            array = np.diag(array)
        else:
            raise error(f"{name} must be a 2-D matrix; got a 1-D array of length {array.size}")
    elif array.ndim != 2:
        raise error(f"{name} must be a 2-D matrix; got {array.ndim} dimensions")
    if not np.all(np.isfinite(array)):
        raise error(f"{name} must be finite; it contains NaN or Inf")
    return array
