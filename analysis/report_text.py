"""The linearization report as text: number formatting, tables, and :meth:`LinearReport.text`'s lines.

Formatting only: every number comes from :mod:`reglab.analysis.report` (and the kernel,
:mod:`reglab.analysis.structure`).  :func:`format_number`, :func:`format_complex` and
:func:`format_values` are shared by the report's notes, the soft-constraint descriptions and the
Bode plot's labels (:func:`with_units`); :func:`report_lines` is the whole report.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from reglab.analysis.structure import ReducedModel, classify, continuous_equivalent

if TYPE_CHECKING:
    from reglab.analysis.report import LinearReport, Zero

__all__ = ["format_complex", "format_number", "format_values", "report_lines", "with_units"]


def format_number(x: float, digits: int = 5) -> str:
    """``x`` to ``digits`` significant digits (``%g``); "0" below 1e-300."""
    if abs(x) < 1e-300:
        return "0"
    return f"{x:.{digits}g}"


def format_complex(z: complex, digits: int = 5) -> str:
    """``a + bj`` (``a``, ``bj``, ``-inf``), parts below 1e-12 of ``|z|`` dropped."""
    if not np.isfinite(z):
        return "-inf" if np.isneginf(z.real) else str(z)
    scale = max(abs(z), 1e-300)
    re = z.real if abs(z.real) > 1e-12 * scale else 0.0
    im = z.imag if abs(z.imag) > 1e-12 * scale else 0.0
    if im == 0.0:
        return format_number(re, digits)
    sign = "+" if im > 0 else "-"
    return (
        f"{format_number(re, digits)} {sign} {format_number(abs(im), digits)}j"
        if re
        else f"{sign if im < 0 else ''}{format_number(abs(im), digits)}j"
    )


def format_values(values: Sequence[complex], digits: int = 5, origin: tuple[float, float | None] | None = None) -> str:
    """Conjugate pairs once, as ``a +- bj``; with ``origin = (tol, dt)``, values at s = 0 (z = 1) as ``~0`` (``~1``)."""
    out = []
    skip = False
    vals = list(values)
    for i, z in enumerate(vals):
        if skip:
            skip = False
            continue
        if origin is not None and classify(complex(continuous_equivalent(np.array([z]), origin[1])[0]), origin[0])[1]:
            out.append("~0" if origin[1] is None else "~1")
            continue
        if z.imag > 0 and i + 1 < len(vals) and abs(vals[i + 1] - np.conj(z)) <= 1e-9 * max(1.0, abs(z)):
            re = format_number(z.real, digits) if abs(z.real) > 1e-12 * abs(z) else "0"
            out.append(f"{re} +- {format_number(z.imag, digits)}j")
            skip = True
        else:
            out.append(format_complex(z, digits))
    return ", ".join(out) if out else "none"


def _columns(rows: Sequence[Sequence[str]], indent: str = "  ") -> list[str]:
    width = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return [(indent + "  ".join(f"{c:<{w}}" for c, w in zip(r, width, strict=True))).rstrip() for r in rows]


def with_units(names: Sequence[str], units: Sequence[str]) -> list[str]:
    """``name [unit]`` for each name, ``name`` alone where the unit is ""."""
    return [f"{n} [{u}]" if u else n for n, u in zip(names, units, strict=True)]


def _matrix_lines(name: str, M: np.ndarray, rows: Sequence[str], cols: Sequence[str]) -> list[str]:
    with np.printoptions(precision=6, suppress=True, linewidth=120):
        return [f"{name}  (rows: {', '.join(rows)}; columns: {', '.join(cols)})", str(np.asarray(M))]


def _reduced_lines(title: str, model: ReducedModel, origin: tuple[float, float | None]) -> list[str]:
    sys = model.sys
    lines = [
        f"{title}: {sys.nstates} state{'' if sys.nstates == 1 else 's'}, {model.why}"
        + (f"; without {format_values(list(model.dropped), 5, origin)}" if model.dropped else "")
        + f"; poles {format_values(list(model.poles), 5, origin)}"
    ]
    if not model.labelled:
        lines.append("  (its states z1, z2, ... are combinations of the original ones)")
    if sys.nstates == 0:
        return [*lines, *_matrix_lines("D", sys.D, sys.output_labels, sys.input_labels)]
    st, ins, outs = list(sys.state_labels), list(sys.input_labels), list(sys.output_labels)
    return [
        *lines,
        *_matrix_lines("A", sys.A, st, st),
        *_matrix_lines("B", sys.B, st, ins),
        *_matrix_lines("C", sys.C, outs, st),
        *_matrix_lines("D", sys.D, outs, ins),
    ]


def _yes(flag: bool, margin: float, weak: float) -> str:
    if flag and margin <= weak:
        return f"weakly ({margin:.1e})"
    return f"{'yes' if flag else 'NO'} ({margin:.1e})"


def report_lines(r: LinearReport, reduced: bool) -> list[str]:
    """The lines of :meth:`LinearReport.text` (``reduced``: with the reduced models' matrices)."""
    # At call time, not at import: reglab.analysis.report imports this module.
    from reglab.analysis.report import WEAK_MARGIN, ratio_unit

    discrete = r.dt is not None
    where = "z = 1" if discrete else "s = 0"
    origin = (r.origin_tolerance, r.dt)
    head = ["pole z", "s = log(z)/dt (1/s)"] if discrete else ["pole (1/s)"]
    rows = [[*head, "damping", "w_n (rad/s)", "stability", "controllable (PBH)", "observable (PBH)"]]
    for p in r.poles:
        damping = "-" if p.damping is None else f"{p.damping if abs(p.damping) > 1e-9 else 0.0:.4g}"
        rows.append(
            [
                format_complex(p.value),
                *([format_complex(p.s)] if discrete else []),
                damping,
                "-" if p.natural_frequency is None else format_number(p.natural_frequency),
                p.stability + (f" ({where})" if p.at_origin else ""),
                _yes(p.controllable, p.controllability_margin, WEAK_MARGIN),
                _yes(p.observable, p.observability_margin, WEAK_MARGIN),
            ]
        )
    lines = ["", f"poles: {r.stability}" if r.poles else "poles: none (a static gain)"]
    lines += _columns(rows) if r.poles else []
    unstable = [p.value for p in r.poles if p.stability == "unstable"]
    at_origin = [p for p in r.poles if p.at_origin]
    on_axis = [p.value for p in r.poles if p.stability == "marginal" and not p.at_origin]
    if unstable:
        lines.append(f"  unstable: {format_values(unstable)}")
    if at_origin:
        largest = max(abs(p.s) for p in at_origin)
        spread = "exactly 0;" if largest == 0 else f"|s| <= {largest:.2g} 1/s;"
        lines.append(
            f"  marginal: {len(at_origin)} at {where} ({spread} taken as 0 below {r.origin_tolerance:.1e} 1/s)"
        )
    if on_axis:
        circle = "on the unit circle" if discrete else "on the imaginary axis"
        lines.append(f"  marginal, {circle}: {format_values(on_axis)}")
    lines.append(
        "  controllable / observable: by the staircase; in brackets the PBH margin "
        f"(0: lost; 'weakly': below {WEAK_MARGIN:.0e})"
    )

    def zero_text(z: Zero) -> str:
        tags = []
        if z.right_half_plane:
            tags.append(
                "outside the unit circle: non-minimum phase" if discrete else "right half plane: non-minimum phase"
            )
        if discrete and z.value.real < -0.1 and abs(z.value.imag) <= 1e-9 * abs(z.value):
            tags.append("negative real: most likely a zero of the sampling, not of the plant")
        if z.at_origin:
            tags.append(f"at {where}")
        if not z.transmission:
            tags.append(f"decoupling zero: the {z.decoupling or 'uncontrollable or unobservable'} mode, no zero of G")
        return format_complex(z.value) + (f" ({'; '.join(tags)})" if tags else "")

    lines.append(f"invariant zeros{' (z)' if discrete else ''}: " + (", ".join(map(zero_text, r.zeros)) or "none"))
    nmp = [z.value for z in r.zeros if z.transmission and z.right_half_plane]
    lines.append(
        f"transmission zeros: {format_values(list(r.transmission_zeros))}"
        + (f"; non-minimum phase: {format_values(nmp)}" if nmp else "")
    )
    ins, outs = with_units(r.inputs, r.input_units), with_units(r.outputs, r.output_units)
    note = f" ({r.dc_gain_note})" if r.dc_gain_note else ""
    if r.dc_gain is None:
        lines.append(f"DC gain: {r.dc_gain_note}")
    elif len(r.inputs) == 1 and len(r.outputs) == 1:
        unit = ratio_unit(r.output_units[0], r.input_units[0])
        lines.append(
            f"DC gain {r.outputs[0]}/{r.inputs[0]}: {format_number(r.dc_gain[0][0], 6)} {unit}".rstrip() + note
        )
    else:
        lines.append(f"DC gain (output unit per input unit){note}")
        table = [
            ["", *ins],
            *[[o, *(format_number(x, 6) for x in row)] for o, row in zip(outs, r.dc_gain, strict=True)],
        ]
        lines += _columns(table)
    for sub, what, able in (
        (r.controllability, "controllable", "stabilizable"),
        (r.observability, "observable", "detectable"),
    ):
        matrix = "controllability" if what == "controllable" else "observability"
        lines.append(
            f"{what} subspace: {sub.dimension} of {sub.states} states (staircase; rank of the {matrix} matrix "
            f"{sub.matrix_rank}); un{what} modes: {format_values(list(sub.missing_modes), 5, origin)}; "
            f"{'' if sub.stable_complement else 'NOT '}{able}"
        )
    m = r.minimal
    labels = f" ({', '.join(m.sys.state_labels)})" if m.labelled and m.sys.nstates else ""
    lines.append(
        f"minimal realization: {m.sys.nstates} of {len(r.states)} states{labels}"
        + (f", without {format_values(list(m.dropped), 5, origin)}" if m.dropped else "")
        + f"; poles {format_values(list(m.poles), 5, origin)}"
    )
    if r.notes:
        lines.append("notes:")
        for text in r.notes:
            first, *rest = text.split("\n")
            lines += [f"  - {first}", *(f"    {line}" for line in rest)]
    if reduced:
        lines += ["", *_reduced_lines("minimal realization", m, origin)]
        if r.fast_modes is not None and r.fast_modes.slow is not None and r.fast_modes.slow is not m:
            lines += ["", *_reduced_lines("slow model", r.fast_modes.slow, origin)]
    return lines
