"""A linearization's report: poles, zeros, static gain, controllability and observability, traps.

Plain functions on python-control ``StateSpace`` objects::

    from reglab.analysis import linear_report, bode_figure
    report = linear_report(lab.linearize("rest"), input_units=["V"], output_units=["rad/s"])
    print(report.text())
    bode_figure(lab.linearize("rest"), "bode.png")

The numbers come from the kernel, :mod:`reglab.analysis.structure` (staircase, PBH margins,
Rosenbrock pencil, modal truncation, all without slycot); this module puts them together per pole
and per zero and writes the notes; :mod:`reglab.analysis.report_text` formats the text,
:mod:`reglab.analysis.bode` draws the Bode plot.

Two traps are looked for in the model itself: a position state that is a pure
integrator of a velocity state and that no output sees (it adds a pole at
``s = 0`` that is unobservable), and poles far faster than the rest, or matching
a soft MuJoCo equality constraint's own dynamics (its ``solref``,
:mod:`reglab.analysis.constraints`): the constraint's stabilization, not the
mechanism's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from reglab.analysis.constraints import ConstraintModes
from reglab.analysis.report_text import format_values, report_lines
from reglab.analysis.structure import (
    RANK_RTOL,
    ReducedModel,
    Subspace,
    classify,
    complex_dict,
    continuous_equivalent,
    decomposition,
    drop_modes,
    invariant_zeros,
    match_values,
    matrices,
    minimal_from,
    origin_tolerance,
    sample_time,
    sorted_values,
)

from reglab.errors import ReglabError

__all__ = [
    "CONSTRAINT_MATCH",
    "FAST_SPREAD",
    "WEAK_MARGIN",
    "FastModes",
    "LinearReport",
    "Pole",
    "Zero",
    "linear_report",
    "port_units",
    "ratio_unit",
]

# A PBH margin below the rank tolerance, on a mode the staircase keeps, is shown as "weakly" controllable
# (observable): a perturbation at the linearization's noise level would lose it.
WEAK_MARGIN = RANK_RTOL
# The spread that makes poles "very fast": their smallest |s| over the median |s| of the others.
FAST_SPREAD = 100.0
# How close a pole must come to a soft constraint's predicted pole to be attributed to it, relative.
CONSTRAINT_MATCH = 0.25


# ----------------------------------------------------------------------------------------- data classes
def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass(frozen=True)
class Pole:
    """One eigenvalue of A.

    ``value`` is s (continuous) or z (discrete); ``s`` is the continuous pole, or the equivalent
    ``log(z) / dt`` (``-inf`` for z = 0).  ``damping`` and ``natural_frequency`` (rad/s) are of ``s``,
    None at s = 0.  ``stability`` is ``"stable"``, ``"marginal"`` (on the imaginary axis, the unit
    circle) or ``"unstable"``; ``at_origin`` marks s = 0 (z = 1).  ``controllable`` and ``observable``
    come from the staircase; the margins are PBH's ``sigma_min([A - lambda I, B]) / ||[A, B]||`` (and
    its dual) on the balanced model: near 0, the mode is barely reached (seen).
    """

    value: complex
    s: complex
    damping: float | None
    natural_frequency: float | None
    stability: str
    at_origin: bool
    controllable: bool
    observable: bool
    controllability_margin: float
    observability_margin: float

    def to_dict(self) -> dict[str, Any]:
        return {
            **complex_dict(self.value),
            "s": complex_dict(self.s) if np.isfinite(self.s) else None,
            "damping": self.damping,
            "natural_frequency": self.natural_frequency,
            "stability": self.stability,
            "at_origin": self.at_origin,
            "controllable": self.controllable,
            "observable": self.observable,
            "controllability_margin": self.controllability_margin,
            "observability_margin": self.observability_margin,
        }


@dataclass(frozen=True)
class Zero:
    """An invariant zero: ``value`` (s or z) and its continuous equivalent ``s``.

    ``right_half_plane``: Re s > 0 (|z| > 1), a non-minimum-phase zero.  ``transmission``: also a zero
    of the minimal realization; otherwise a decoupling zero (an uncontrollable or unobservable mode that
    the pencil's rank drop shows, not a zero of the transfer function); ``decoupling`` then says which
    (``"unobservable"``, ``"uncontrollable"``, ``"uncontrollable and unobservable"``), when it can tell.
    """

    value: complex
    s: complex
    right_half_plane: bool
    at_origin: bool
    transmission: bool
    decoupling: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {
            **complex_dict(self.value),
            "s": complex_dict(self.s) if np.isfinite(self.s) else None,
            "right_half_plane": self.right_half_plane,
            "at_origin": self.at_origin,
            "transmission": self.transmission,
            "decoupling": self.decoupling or None,
        }


@dataclass(frozen=True)
class FastModes:
    """Poles far faster than the rest (``spread``: their smallest |s| over the others' median |s|, None
    when the others are all at s = 0), the soft constraint they match (if any), and the model without
    them (``slow``, a modal truncation of the minimal realization)."""

    poles: tuple[complex, ...]
    spread: float | None
    constraint: ConstraintModes | None
    controllability_margin: float
    observability_margin: float
    slow: ReducedModel | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "poles": [complex_dict(z) for z in self.poles],
            "spread": self.spread,
            "constraint": None
            if self.constraint is None
            else {"name": self.constraint.name, "description": self.constraint.description},
            "controllability_margin": self.controllability_margin,
            "observability_margin": self.observability_margin,
        }


@dataclass(frozen=True)
class LinearReport:
    """Everything :func:`linear_report` found; :meth:`to_dict` for JSON, :meth:`text` for people."""

    dt: float | None
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    state_units: tuple[str, ...]
    input_units: tuple[str, ...]
    output_units: tuple[str, ...]
    poles: tuple[Pole, ...]
    stability: str
    zeros: tuple[Zero, ...]
    transmission_zeros: tuple[complex, ...]
    dc_gain: tuple[tuple[float, ...], ...] | None
    dc_gain_note: str
    controllability: Subspace
    observability: Subspace
    minimal: ReducedModel
    fast_modes: FastModes | None
    notes: tuple[str, ...]
    origin_tolerance: float

    @property
    def discrete(self) -> bool:
        return self.dt is not None

    def to_dict(self) -> dict[str, Any]:
        """Plain data (the keys ``reglab linearize --json`` adds); complex numbers as ``{"re", "im"}``."""
        return {
            "poles": [p.to_dict() for p in self.poles],
            "stability": self.stability,
            "zeros": [z.to_dict() for z in self.zeros],
            "transmission_zeros": [complex_dict(z) for z in self.transmission_zeros],
            "dc_gain": None if self.dc_gain is None else [list(row) for row in self.dc_gain],
            "dc_gain_units": [[ratio_unit(o, i) for i in self.input_units] for o in self.output_units],
            "dc_gain_note": self.dc_gain_note,
            "controllability": {
                **self.controllability.to_dict(),
                "stabilizable": self.controllability.stable_complement,
            },
            "observability": {**self.observability.to_dict(), "detectable": self.observability.stable_complement},
            "minimal_realization": self.minimal.to_dict(),
            "fast_modes": None if self.fast_modes is None else self.fast_modes.to_dict(),
            "slow_model": None
            if self.fast_modes is None or self.fast_modes.slow is None
            else self.fast_modes.slow.to_dict(),
            "notes": list(self.notes),
            "origin_tolerance": self.origin_tolerance,
        }

    def text(self, *, reduced: bool = False) -> str:
        """The report as lines of text; ``reduced`` adds the reduced models' matrices."""
        return "\n".join(report_lines(self, reduced))


# ------------------------------------------------------------------------------------------- the report
def ratio_unit(out: str, inp: str) -> str:
    """The unit of a gain from an input in ``inp`` to an output in ``out``: ``"out per inp"``."""
    if not inp:
        return out
    return f"{out or '1'} per {inp}"


def port_units(given: Sequence[str] | None, labels: Sequence[str], what: str) -> tuple[str, ...]:
    """One unit per label (``""`` each when ``given`` is None); a ReglabError naming ``what`` if the count is wrong."""
    if given is None:
        return ("",) * len(labels)
    if len(given) != len(labels):
        raise ReglabError(f"{what} has {len(given)} entries; the system has {len(labels)} ({', '.join(labels)})")
    return tuple(str(u) for u in given)


def _pure_integrators(sys: Any) -> list[tuple[int, list[int]]]:
    """(i, js): state i integrates states js, feeds no other state and no output sees it.

    Its column of A (of A - I in discrete time) and of C is zero, so e_i is an unobservable mode at
    s = 0 (z = 1); js are the states its row integrates (those within 1 % of the largest entry).
    """
    A, _, C, _ = matrices(sys)
    n = A.shape[0]
    step = A - np.eye(n) if sample_time(sys) is not None else A
    tol = 1e-9 * max(1.0, float(np.abs(step).max()) if n else 0.0)
    found = []
    for i in range(n):
        if np.abs(step[:, i]).max() > tol or (C.size and np.abs(C[:, i]).max() > tol):
            continue
        row = np.abs(step[i])
        if row.max() <= tol:
            continue
        found.append((i, [j for j in np.argsort(-row) if j != i and row[j] >= 1e-2 * row.max()]))
    return found


def linear_report(
    sys: Any,
    *,
    input_units: Sequence[str] | None = None,
    output_units: Sequence[str] | None = None,
    state_units: Sequence[str] | None = None,
    constraints: Sequence[ConstraintModes] = (),
    rtol: float = RANK_RTOL,
) -> LinearReport:
    """Poles, zeros, static gain, controllability and observability of ``sys``, and notes on its traps.

    Parameters
    ----------
    sys : control.StateSpace
        A linearization, continuous or discrete (numeric ``dt``), with state, input and output labels.
    input_units, output_units, state_units : sequence of str, optional
        One unit per input, output, state ("" for none); the gain's units are output unit per input unit.
    constraints : sequence of ConstraintModes
        Soft constraints of the model (:func:`soft_constraint_modes`), to attribute fast poles to them.
    rtol : float
        Relative rank tolerance of the staircase (see :func:`minimal_realization`).

    Returns
    -------
    LinearReport

    Raises
    ------
    ReglabError
        A unit list of the wrong length, or a discrete system without a numeric sample time.
    """
    if not isinstance(sys, control.StateSpace):
        raise ReglabError(f"linear_report needs a control.StateSpace; got {type(sys).__name__}")
    dt = sample_time(sys)
    A, B, C, _ = matrices(sys)
    n = A.shape[0]
    states, inputs, outputs = (tuple(sys.state_labels), tuple(sys.input_labels), tuple(sys.output_labels))
    u_in = port_units(input_units, inputs, "input_units")
    u_out = port_units(output_units, outputs, "output_units")
    u_x = port_units(state_units, states, "state_units")
    tol = origin_tolerance(A, dt)
    parts = decomposition(sys, rtol)
    eig = parts["eig"]
    order = np.lexsort((-eig.imag, np.round(-eig.real, 12), np.round(np.abs(continuous_equivalent(eig, dt)), 9)))
    # The missing modes come from a projected matrix: a defective cluster at 0 moves by up to the origin tolerance.
    controllable = np.array(match_values(list(eig), list(parts["uncontrollable"]), 1e-6, tol)) == 0
    observable = np.array(match_values(list(eig), list(parts["unobservable"]), 1e-6, tol)) == 0
    poles = []
    for k in order:
        s = complex(continuous_equivalent(eig[k : k + 1], dt)[0])
        stability, at_origin = classify(s, tol)
        finite = np.isfinite(s) and not at_origin
        poles.append(
            Pole(
                complex(eig[k]),
                s,
                _finite(-s.real / abs(s)) if finite else None,
                _finite(abs(s)) if finite else None,
                stability,
                at_origin,
                bool(controllable[k]),
                bool(observable[k]),
                parts["ctrb_margin"][k],
                parts["obsv_margin"][k],
            )
        )
    if any(p.stability == "unstable" for p in poles):
        stability = "unstable"
    elif any(p.stability == "marginal" for p in poles):
        stability = "not asymptotically stable (poles on the " + ("unit circle)" if dt else "imaginary axis)")
    else:
        stability = "asymptotically stable"

    minimal = minimal_from(sys, parts)
    zeros_full = invariant_zeros(sys)
    zeros_min = invariant_zeros(minimal.sys)
    is_transmission = match_values(list(zeros_full), list(zeros_min), 1e-5, 1e-9)
    zeros = []
    for z, transmission in zip(zeros_full, is_transmission, strict=True):
        s = complex(continuous_equivalent(np.array([z]), dt)[0])
        kind, at_origin = classify(s, tol)
        lost = [
            what
            for what, modes in (("uncontrollable", parts["uncontrollable"]), ("unobservable", parts["unobservable"]))
            if not transmission and match_values([z], list(modes), 1e-5, tol)[0]
        ]
        zeros.append(Zero(complex(z), s, kind == "unstable", at_origin, transmission, " and ".join(lost)))

    def stable(modes: np.ndarray) -> bool:
        return all(classify(complex(s), tol)[0] == "stable" for s in continuous_equivalent(modes, dt))

    ctrb = Subspace(
        parts["V"].shape[1],
        _matrix_rank(control.ctrb(A, B)) if n else 0,
        n,
        tuple(complex(z) for z in parts["uncontrollable"]),
        stable(parts["uncontrollable"]),
    )
    obsv = Subspace(
        parts["W"].shape[1],
        _matrix_rank(control.obsv(A, C)) if n else 0,
        n,
        tuple(complex(z) for z in parts["unobservable"]),
        stable(parts["unobservable"]),
    )

    gain, gain_note = _static_gain(minimal, poles, dt, tol)
    fast = _fast_modes(poles, minimal, constraints, dt, tol)
    notes = _notes(sys, poles, minimal, fast, u_x, dt, tol, ctrb, obsv)
    return LinearReport(
        dt,
        states,
        inputs,
        outputs,
        u_x,
        u_in,
        u_out,
        tuple(poles),
        stability,
        tuple(zeros),
        tuple(complex(z) for z in zeros_min),
        gain,
        gain_note,
        ctrb,
        obsv,
        minimal,
        fast,
        tuple(notes),
        tol,
    )


def _matrix_rank(M: np.ndarray) -> int:
    return int(np.linalg.matrix_rank(M)) if M.size else 0


def _static_gain(
    minimal: ReducedModel, poles: Sequence[Pole], dt: float | None, tol: float
) -> tuple[tuple[tuple[float, ...], ...] | None, str]:
    """G(0) (G(1) discrete) of the minimal realization: a pole at the origin it cannot see does not count."""
    where = "z = 1" if dt is not None else "s = 0"
    A, B, C, D = matrices(minimal.sys)
    k = A.shape[0]
    kept = continuous_equivalent(np.linalg.eigvals(A), dt) if k else np.zeros(0, complex)
    if any(classify(complex(s), tol)[1] for s in kept):
        return None, f"not defined (pole at {where})"
    if k == 0:
        G = D
    elif dt is None:
        G = D - C @ np.linalg.solve(A, B)
    else:
        G = D + C @ np.linalg.solve(np.eye(k) - A, B)
    notes = []
    if any(p.at_origin for p in poles):
        notes.append(
            f"the full model's pole at {where} is uncontrollable or unobservable; this is the input-output gain"
        )
    if any(p.stability != "stable" for p in poles if p.controllable and p.observable):
        notes.append("formal: the system is not asymptotically stable, so no steady state is reached")
    return tuple(tuple(float(x) for x in row) for row in G), "; ".join(notes)


def _fast_modes(
    poles: Sequence[Pole], minimal: ReducedModel, constraints: Sequence[ConstraintModes], dt: float | None, tol: float
) -> FastModes | None:
    """Poles far faster than the others, or matching a soft constraint's own dynamics while the others are slower."""
    timed = [p for p in poles if np.isfinite(p.s) and not p.at_origin]
    if not timed:
        return None
    mags = np.array([abs(p.s) for p in timed])
    order = np.argsort(mags)
    fast_set: set[int] = set()
    spread = None
    if len(timed) >= 2:
        ratios = mags[order][1:] / mags[order][:-1]
        cut = int(np.argmax(ratios)) + 1
        rest = mags[order][:cut]
        ratio = float(mags[order][cut] / np.median(rest))
        if ratio >= FAST_SPREAD:
            fast_set = {int(i) for i in order[cut:]}
            spread = ratio
    match = None
    for c in constraints:
        hits = {
            i for i, p in enumerate(timed) if min(abs(p.s - q) for q in c.poles) <= CONSTRAINT_MATCH * abs(c.poles[0])
        }
        others = np.array([mags[i] for i in range(len(timed)) if i not in hits])
        if fast_set and not hits & fast_set:
            continue
        if hits and (others.size == 0 or min(mags[i] for i in hits) >= 10 * float(np.median(others))):
            match = c
            if not fast_set:
                fast_set = hits
            break
    if not fast_set:
        return None
    chosen = [timed[i] for i in sorted(fast_set, key=lambda i: mags[i])]
    if spread is not None and len(fast_set) < len(timed):
        spread = float(
            min(abs(p.s) for p in chosen) / np.median([mags[i] for i in range(len(timed)) if i not in fast_set])
        )
    elif len(fast_set) == len(timed):
        spread = None
    threshold_low = max((mags[i] for i in range(len(timed)) if i not in fast_set), default=0.0)
    threshold_high = min(abs(p.s) for p in chosen)
    threshold = math.sqrt(threshold_low * threshold_high) if threshold_low > 0 else threshold_high / 10

    def is_fast(s: complex) -> bool:
        return bool(np.isfinite(s)) and abs(s) >= threshold

    slow = drop_modes(minimal, is_fast, dt, "fast modes removed (modal truncation: the slow poles stay exact)")
    if slow is None and all(not (p.controllable and p.observable) for p in chosen):
        slow = minimal
    return FastModes(
        tuple(p.value for p in chosen),
        spread,
        match,
        max(p.controllability_margin for p in chosen),
        max(p.observability_margin for p in chosen),
        slow,
    )


def _notes(
    sys: Any,
    poles: Sequence[Pole],
    minimal: ReducedModel,
    fast: FastModes | None,
    units: Sequence[str],
    dt: float | None,
    tol: float,
    ctrb: Subspace,
    obsv: Subspace,
) -> list[str]:
    """Notes on the model's traps, each a few sentences joined by newlines."""
    names = list(sys.state_labels)
    where = "z = 1" if dt is not None else "s = 0"
    origin = (tol, dt)
    notes = []

    def states_of(model: ReducedModel) -> str:
        return f" ({', '.join(model.sys.state_labels)})" if model.labelled and model.sys.nstates else ""

    for i, js in _pure_integrators(sys):
        what = f"{names[i]} [{units[i]}]" if units[i] else names[i]
        of = ", ".join(f"{names[j]} [{units[j]}]" if units[j] else names[j] for j in js)
        notes.append(
            f"state {what} is a pure integrator of {of} that no output sees: it is unobservable and adds a pole "
            f"at {where}.\nThe reduced model without it (the minimal realization) has {minimal.sys.nstates} states"
            f"{states_of(minimal)}, poles {format_values(list(minimal.poles), 5, origin)}; --reduce prints it."
        )
    for sub, what, matrix in (
        (ctrb, "controllability", "[B AB ... A^(n-1)B]"),
        (obsv, "observability", "[C; CA; ...]"),
    ):
        if sub.matrix_rank != sub.dimension:
            notes.append(
                f"the {what} matrix {matrix} has numerical rank {sub.matrix_rank} where the staircase finds "
                f"{sub.dimension}: its columns' sizes span many decades (powers of ||A||), so its rank is not to "
                "be trusted here; the staircase and the PBH margins are."
            )
    if fast is not None:
        values = format_values([complex(z) for z in sorted_values(np.array(fast.poles, dtype=complex))], 4)
        per = "1/s" if dt is None else f"(z, dt = {dt:g} s)"
        fast_set = set(fast.poles)
        others = [p for p in poles if p.value not in fast_set]
        at_zero = [p for p in others if p.at_origin]
        if fast.spread is not None:
            median = float(np.median([abs(p.s) for p in others if not p.at_origin and np.isfinite(p.s)]))
            lines = [
                f"poles {values} {per} are {fast.spread:.0f} times faster than the median of the rest "
                f"(|s| = {median:.3g} 1/s)."
            ]
        elif others and len(at_zero) == len(others):
            big = max(abs(p.s) for p in at_zero)
            lines = [
                f"poles {values} {per} are the only ones with a time scale: the other {len(others)} are at {where} "
                f"(|s| <= {big:.2g} 1/s, within the linearization's resolution), so no spread can be measured."
            ]
        else:
            lines = [f"poles {values} {per} are the fastest."]
        if fast.constraint is not None:
            lines.append(
                f"They match the {fast.constraint.description}: most likely the equality constraint's "
                "stabilization (solref), not the mechanism's dynamics."
            )
        else:
            lines.append("No soft constraint of the model explains them: a stiff mode of the physics itself.")
        reach = "barely " if fast.controllability_margin <= WEAK_MARGIN else ""
        see = "barely " if fast.observability_margin <= WEAK_MARGIN else ""
        lines.append(
            f"The inputs {reach}reach them (PBH margin {fast.controllability_margin:.1e}), the outputs {see}see them "
            f"({fast.observability_margin:.1e})."
        )
        if fast.slow is not None:
            slow = fast.slow
            lines.append(
                f"The reduced model without them has {slow.sys.nstates} states{states_of(slow)}, poles "
                f"{format_values(list(slow.poles), 4, origin)}; --reduce prints it."
            )
        notes.append("\n".join(lines))
    return notes
