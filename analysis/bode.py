"""The Bode plot of a state-space model: one column per input, magnitude above phase, one curve per output.

::

    from reglab.analysis import bode_figure
    plot = bode_figure(lab.linearize("rest"), "bode.png", input_units=["V"], output_units=["rad/s"])

The frequency response is python-control's ``frequency_response`` (``G(j w)``; ``G(exp(j w dt))``
for a discrete system, up to the Nyquist frequency ``pi / dt``); the frequency range and the pairs
with zero gain everywhere come from the kernel, :mod:`reglab.analysis.structure`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control
import numpy as np
from reglab.analysis.report import port_units
from reglab.analysis.report_text import with_units
from reglab.analysis.structure import (
    RANK_RTOL,
    continuous_equivalent,
    invariant_zeros,
    krylov_basis,
    matrices,
    origin_tolerance,
    sample_time,
)

from reglab.errors import ReglabError

__all__ = ["BodePlot", "bode_figure"]


@dataclass(frozen=True)
class BodePlot:
    """What :func:`bode_figure` wrote: the file, the pairs drawn and those skipped (zero gain everywhere)."""

    path: Path
    pairs: tuple[tuple[str, str], ...]
    skipped: tuple[tuple[str, str], ...]
    omega: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": str(self.path),
            "pairs": [list(p) for p in self.pairs],
            "skipped": [list(p) for p in self.skipped],
            "omega": list(self.omega),
        }


def _zero_pair(A: np.ndarray, b: np.ndarray, c: np.ndarray, d: float) -> bool:
    """Whether c (sI - A)^-1 b + d is zero for every s: d = 0 and c is orthogonal to span{b, Ab, ...}."""
    if d != 0.0:
        return False
    V = krylov_basis(A, b[:, None] / max(float(np.linalg.norm(b)), 1e-300), RANK_RTOL)
    return float(np.linalg.norm(c @ V)) <= RANK_RTOL * max(float(np.linalg.norm(c)), 1e-300)


def _omega_range(sys: Any, dt: float | None) -> tuple[float, float]:
    A = matrices(sys)[0]
    tol = origin_tolerance(A, dt)
    values = list(continuous_equivalent(np.linalg.eigvals(A), dt)) if A.shape[0] else []
    values += list(continuous_equivalent(invariant_zeros(sys), dt))
    mags = [abs(v) for v in values if np.isfinite(v) and abs(v) > tol]
    lo, hi = (min(mags), max(mags)) if mags else (1.0, 1.0)
    w_lo, w_hi = 10 ** math.floor(math.log10(lo) - 1), 10 ** math.ceil(math.log10(hi) + 1)
    if any(np.isfinite(v) and abs(v) <= tol for v in values):
        # Poles at 0 have no frequency of their own: show the low-frequency asymptote too.
        w_lo = min(w_lo, w_hi * 1e-4)
    if dt is not None:
        w_hi = min(w_hi, math.pi / dt)
        w_lo = min(w_lo, w_hi / 100)
    return float(w_lo), float(w_hi)


def bode_figure(
    sys: Any,
    path: str | Path,
    *,
    input_units: Sequence[str] | None = None,
    output_units: Sequence[str] | None = None,
    omega: tuple[float, float] | None = None,
    title: str | None = None,
    points: int = 500,
) -> BodePlot:
    """Write the Bode plot of ``sys`` to ``path`` (PNG, matplotlib's Agg: no display needed).

    One column per input, magnitude (dB of output unit per input unit) above phase (degrees) against
    rad/s, one curve per output, labelled with the ports' names and units.  A pair whose transfer
    function is zero everywhere is skipped (and named in ``BodePlot.skipped``).

    Parameters
    ----------
    sys : control.StateSpace
        Continuous, or discrete with a numeric dt (then up to the Nyquist frequency pi/dt).
    path : str or Path
        A ``.png`` file in an existing folder.
    omega : (float, float), optional
        Frequency range in rad/s; by default two decades around the poles and zeros that are not at 0.

    Raises
    ------
    ReglabError
        The path is not a .png file, its folder does not exist, or the file cannot be written.
    """
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ReglabError(f"Bode plot path {str(path)!r} must end in .png (the plot is a PNG image)")
    if not path.parent.is_dir():
        raise ReglabError(
            f"folder {str(path.parent)!r} of the Bode plot {str(path)!r} does not exist; "
            "give a path in an existing folder"
        )
    if path.is_dir():
        raise ReglabError(f"Bode plot path {str(path)!r} is a folder; give a .png file name")
    dt = sample_time(sys)
    A, B, C, D = matrices(sys)
    ins = with_units(list(sys.input_labels), port_units(input_units, sys.input_labels, "input_units"))
    outs = with_units(list(sys.output_labels), port_units(output_units, sys.output_labels, "output_units"))
    if omega is None:
        omega = _omega_range(sys, dt)
    if not (0 < omega[0] < omega[1] and math.isfinite(omega[1])):
        raise ReglabError(f"omega = {omega} must be two frequencies 0 < low < high in rad/s")
    w = np.logspace(math.log10(omega[0]), math.log10(omega[1]), points)
    # G(j w), or G(exp(j w dt)) for a discrete system: python-control's frequency_response, indexed
    # [output, input, frequency].  It warns above the Nyquist frequency, which the default range's last
    # point can pass by a rounding (and an explicit omega may pass on purpose): the value is right anyway.
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="__call__: evaluation above Nyquist frequency")
        G = np.asarray(control.frequency_response(sys, w).frdata)

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    m = B.shape[1]
    fig = Figure(figsize=(6.5 * m, 7.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, m, sharex=True, squeeze=False)
    drawn, skipped = [], []
    for j in range(m):
        mag_ax, phase_ax = axes[0, j], axes[1, j]
        for i in range(C.shape[0]):
            pair = (sys.input_labels[j], sys.output_labels[i])
            if _zero_pair(A, B[:, j], C[i], float(D[i, j])):
                skipped.append(pair)
                continue
            with np.errstate(divide="ignore"):
                mag = 20 * np.log10(np.abs(G[i, j]))
            phase = np.degrees(np.unwrap(np.angle(G[i, j])))
            label = f"{ins[j]} \u2192 {outs[i]}"
            mag_ax.semilogx(w, mag, label=label)
            phase_ax.semilogx(w, phase, label=label)
            drawn.append(pair)
        mag_ax.set_title(f"from {ins[j]}")
        mag_ax.set_ylabel("magnitude (dB, output unit per input unit)")
        phase_ax.set_ylabel("phase (deg)")
        phase_ax.set_xlabel("frequency (rad/s)")
        for ax in (mag_ax, phase_ax):
            ax.grid(True, which="both", alpha=0.3)
        if mag_ax.lines:
            mag_ax.legend(fontsize="small")
        gone = [outs[sys.output_labels.index(o)] for i_, o in skipped if i_ == sys.input_labels[j]]
        if gone:
            phase_ax.text(
                0.01, 0.02, "zero gain everywhere: " + ", ".join(gone), transform=phase_ax.transAxes, fontsize="small"
            )
    if dt is not None:
        for ax in axes.flat:
            ax.axvline(math.pi / dt, color="0.5", lw=0.8, ls="--")
    fig.suptitle(title or "Bode plot" + ("" if dt is None else f" (discrete, dt = {dt:g} s)"))
    try:
        fig.savefig(path, format="png", dpi=100)
    except OSError as exc:
        raise ReglabError(f"cannot write the Bode plot {str(path)!r}: {exc.strerror or exc}").caused_by(exc) from None
    return BodePlot(path, tuple(drawn), tuple(skipped), (float(omega[0]), float(omega[1])))
