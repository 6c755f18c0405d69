"""Plots of a run for a lab report: the recording's panels and spec guides, drawn with matplotlib.

A plot shows what a recording (:mod:`reglab.recording.recorder`) shows beside its 3D scene, from the
same definitions: one subplot per time-series panel (:meth:`reglab.Scenario.panels`, then one per group
for the columns no panel names), each curve labelled with its column and unit, and the lines of
:meth:`reglab.Scenario.lines` (the spec's guides, then the lab's own lines). A target band (a
:class:`~reglab.model.spec.SettlingBand` or a :class:`~reglab.model.spec.FinalStretch`) is shaded; a
bound (:class:`~reglab.model.spec.Bound`, :class:`~reglab.model.spec.OvershootLimit`,
:class:`~reglab.model.spec.AfterEachStep`) is a dashed red line; a lab's own line (an actuator's limit,
a switching level) a dash-dotted grey one. Each is labelled with the requirement it draws. The title
names the lab, scenario, controller, parameter set and seed and says whether the spec passed; the spec
table is under the panels.

Figures are made with matplotlib's Agg canvas and never shown: plotting works without a display.

    result = reglab.run("pendulum", "balance")
    plot_run(result, "pendulum.png")
"""

from __future__ import annotations

import dataclasses
import math
import os
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from reglab.errors import ReglabError
from reglab.model.lab import Lab
from reglab.model.linearity import ComparisonScenario
from reglab.model.scenario import OpenLoopScenario, Scenario
from reglab.model.spec import (
    AfterEachStep,
    Bound,
    FinalStretch,
    Line,
    OvershootLimit,
    Requirement,
    SettlingBand,
    SpecRow,
)
from reglab.simulation.trajectory import GROUPS, Trajectory

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from reglab.simulation.run import RunResult

__all__ = ["FORMATS", "PlotGuide", "check_plot_path", "plot_guides", "plot_panels", "plot_run", "run_figure"]

#: The file suffixes a plot may be written to.
FORMATS = (".png", ".pdf", ".svg")

#: Figure width in inches: a page of A4 less its margins, so the fonts keep their size in a report.
WIDTH = 7.0
#: Resolution of a PNG, dots per inch.
DPI = 200

#: Titles of the panels that gather the columns no panel of the scenario names.
REST_TITLES = {
    "state": "other states",
    "estimate": "other state estimates",
    "reference": "other references",
    "input": "other inputs",
    "output": "other measured outputs",
    "signal": "controller signals",
    "derived": "other derived signals",
}

_BAND_COLOR = "tab:green"
_BOUND_COLOR = "tab:red"
_LAB_LINE_COLOR = "0.35"
_FONT = 7.5
_DASHES: tuple[Any, ...] = ((0, (5, 2)), (0, (1, 1.5)), (0, (8, 2, 1, 2)))
_LEGEND_WIDTH = 34  # characters a legend label wraps at, so that every legend fits beside its panel


def check_plot_path(path: str | Path) -> Path:
    """``path`` as a Path if a plot can be written there; a ReglabError saying why not.

    Called before a run starts, so that a typing mistake costs nothing: the suffix must be one of
    :data:`FORMATS` and the folder must exist (it is not created: a misspelt folder is a mistake
    to report, not to make).
    """
    path = Path(path)
    accepted = f"{', '.join(FORMATS[:-1])} or {FORMATS[-1]}"
    if path.suffix.lower() not in FORMATS:
        got = f"{path.suffix!r}" if path.suffix else "no suffix"
        raise ReglabError(f"plot path {str(path)!r} must end in {accepted}; got {got}")
    if path.is_dir():
        raise ReglabError(f"plot path {str(path)!r} is a folder; give a file name ending in {accepted}")
    folder = path.parent
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise ReglabError(
            f"the folder {str(folder)!r} of plot path {str(path)!r} {what}; create it first or give a path in an "
            "existing folder"
        )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ReglabError(f"the folder {str(folder)!r} of plot path {str(path)!r} is not writable")
    return path


# ------------------------------------------------------------------ what is drawn
def plot_panels(lab: Lab[Any], scenario: Scenario, trajectory: Trajectory) -> list[tuple[str, list[str]]]:
    """The panels of a run: ``(title, [column, ...])``.

    The scenario's panels (:meth:`reglab.Scenario.panels`, those its recording shows) with the
    columns this run has (a panel left empty is dropped), then one panel per group for the columns
    none of them names (titled from :data:`REST_TITLES`).  Two things differ from a recording: an
    estimate or a linear prediction of a state no panel names is drawn beside that state, and an
    open-loop scenario's references (zeros, read by no controller) are left out.
    """
    # An open-loop run has no reference: its reference columns are zeros no controller reads, which
    # drawn would look like a target the run missed.
    open_loop = isinstance(scenario, OpenLoopScenario | ComparisonScenario)
    columns = [c for c in trajectory.keys() if c != "time" and not (open_loop and c.startswith("reference."))]
    have = set(columns)
    panels: list[tuple[str, list[str]]] = []
    placed: set[str] = set()
    for title, cols in scenario.panels(lab):
        kept = [c for c in cols if c in have]
        if kept:
            panels.append((title, kept))
            placed.update(kept)
    rest = [c for c in columns if c not in placed]
    # An estimate or a prediction (signal.linear_x) of a state no panel names goes beside that
    # state, not into a panel of its own group: a comparison is read in one panel.
    states = {_key(c) for c in rest if c.startswith("state.")}
    beside = {c for c in rest if c.partition(".")[0] in ("estimate", "signal") and _key(c) in states}
    for group in GROUPS:
        cols = [c for c in rest if c.partition(".")[0] == group and c not in beside]
        if group == "state":
            cols = [c for state in cols for c in [state, *(b for b in rest if b in beside and _key(b) == _key(state))]]
        if cols:
            panels.append((REST_TITLES.get(group, group), cols))
    return panels


@dataclass(frozen=True)
class PlotGuide:
    """One legend entry of a panel's guides: a band between two lines, or lines, with its label.

    Attributes
    ----------
    kind : str
        ``"band"`` (shaded between ``lines[0]``, the lower, and ``lines[1]``), ``"bound"`` (a
        requirement's dashed lines) or ``"lab"`` (the lab's own lines).
    label : str
        What it shows: the requirement (``"peak_torque ≤ 10 N m"``) or the lab's line and value.
    signal : str
        The column the lines are drawn beside.
    lines : tuple of Line
        The lines, clipped to the run (a band's pairs in order lower, upper, lower, upper, ...).
    gid : str
        The drawn artists' ``gid``: ``"metric:column"`` for a requirement, ``"name:column"`` for a
        lab's line (its name less ``_upper``/``_lower``).
    """

    kind: str
    label: str
    signal: str
    lines: tuple[Line, ...]
    gid: str


def _stem(name: str) -> str:
    for suffix in ("_upper", "_lower"):
        if name.endswith(suffix):
            return name[: -len(suffix)]
    return name


def _with_unit(value: float, unit: str) -> str:
    return f"{value:.3g} {unit}" if unit else f"{value:.3g}"


def _requirement_text(requirement: Requirement, unit: str) -> str:
    """``peak_torque ≤ 10 N m``."""
    sense = "≤" if requirement.sense == "<=" else "≥"
    bound = f"{requirement.bound:g} {unit}" if unit else f"{requirement.bound:g}"
    return f"{requirement.metric} {sense} {bound}"


def _requirement_label(requirement: Requirement, metric_unit: str, signal_unit: str) -> str:
    """A requirement's legend label: what its guide draws, then the requirement itself."""
    text = _requirement_text(requirement, metric_unit)
    guide = requirement.guide
    if isinstance(guide, SettlingBand):
        return f"settling band ±{100 * guide.band:g} % ({text})"
    if isinstance(guide, FinalStretch):
        return f"final band ±{_with_unit(guide.value, signal_unit)} ({text})"
    if isinstance(guide, OvershootLimit):
        return f"largest value allowed ({text})"
    if isinstance(guide, AfterEachStep):
        return f"{text}: level {_with_unit(guide.value, signal_unit)} from {requirement.bound:g} s after each step"
    if isinstance(guide, Bound) and guide.value is not None:
        return f"{text}, drawn at {_with_unit(guide.value, signal_unit)}"
    return text


def _clip(line: Line, t_end: float) -> Line:
    stop = t_end if line.stop is None else min(line.stop, t_end)
    return dataclasses.replace(line, stop=stop)


def plot_guides(
    lab: Lab[Any], scenario: Scenario, trajectory: Trajectory, spec: Sequence[SpecRow] = ()
) -> list[PlotGuide]:
    """The guides a plot draws: the lines of ``scenario.lines(lab)`` (those the recording draws), grouped.

    Each requirement's lines beside one column make one guide (its target bands one ``"band"``
    guide); the lab's own lines one guide per line, or per ``_upper``/``_lower`` pair.  ``spec``
    (the run's rows) gives the metrics' units; without it they come from the scenario.
    """
    t_end = float(trajectory.time[-1]) if len(trajectory) else 0.0
    units = trajectory.units
    # Lines beside a column this run does not have (another controller's signals) are left out, as in a recording.
    lines = [
        line
        for line in scenario.lines(lab)
        if line.signal in units and line.start < t_end and (line.stop is None or line.stop > line.start)
    ]
    metric_units = {m.name: m.unit for m in scenario.metric_definitions(lab)}
    metric_units.update({row.name: row.unit for row in spec})
    owner: dict[Line, Requirement] = {}
    for requirement in scenario.spec:
        for line in requirement.lines(scenario):
            owner.setdefault(line, requirement)
    groups: dict[tuple[str, str], list[Line]] = {}
    for line in lines:
        requirement = owner.get(line)
        key = (f"requirement {requirement.metric}" if requirement else f"lab {_stem(line.name)}", line.signal)
        groups.setdefault(key, []).append(line)
    guides = []
    for (what, signal), members in groups.items():
        requirement = owner.get(members[0])
        signal_unit = units.get(signal, "")
        clipped = tuple(_clip(line, t_end) for line in members)
        if requirement is not None:
            label = _requirement_label(requirement, metric_units.get(requirement.metric, ""), signal_unit)
            band = isinstance(requirement.guide, SettlingBand | FinalStretch)
            pairs = _pairs(clipped) if band else None
            gid = f"{requirement.metric}:{signal}"
            if pairs is not None:
                guides.append(PlotGuide("band", label, signal, pairs, gid))
            else:
                guides.append(PlotGuide("bound", label, signal, clipped, gid))
            continue
        stem = what.partition(" ")[2]
        values = sorted({line.value for line in members})
        if len(values) == 2 and math.isclose(values[0], -values[1]):
            label = f"{stem} ±{_with_unit(values[1], signal_unit)}"
        else:
            label = f"{stem} = {', '.join(_with_unit(v, signal_unit) for v in values)}"
        guides.append(PlotGuide("lab", label, signal, clipped, f"{stem}:{signal}"))
    return guides


def _pairs(lines: Sequence[Line]) -> tuple[Line, ...] | None:
    """A band's lines in pairs (lower, upper) over the same stretch; None when they do not pair up."""
    by_stem: dict[str, dict[str, Line]] = {}
    for line in lines:
        side = "upper" if line.name.endswith("_upper") else "lower" if line.name.endswith("_lower") else ""
        if not side:
            return None
        by_stem.setdefault(_stem(line.name), {})[side] = line
    out: list[Line] = []
    for pair in by_stem.values():
        if set(pair) != {"lower", "upper"}:
            return None
        lower, upper = pair["lower"], pair["upper"]
        if (lower.start, lower.stop) != (upper.start, upper.stop):
            return None
        out += sorted((lower, upper), key=lambda line: line.value)
    return tuple(out)


# ------------------------------------------------------------------------ styles
def _key(column: str) -> str:
    """What a column is a version of: ``state.theta``, ``output.theta``, ``reference.theta_ref`` and
    ``signal.linear_theta`` are all ``theta`` (so they share a colour)."""
    name = column.partition(".")[2]
    if column.startswith("reference.") and name.endswith("_ref"):
        name = name[: -len("_ref")]
    if column.startswith("signal.") and name.startswith("linear_"):
        name = name[len("linear_") :]
    return name


def _styles(columns: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Matplotlib keywords per column: the group sets the line style, the quantity the colour.

    In a panel of one quantity (a state with its estimate, measurement and reference) each column
    has its own colour; in a panel of several quantities the versions of one quantity share its
    colour, so the eye pairs them.  A panel's only reference is black.
    """
    keys = list(dict.fromkeys(_key(c) for c in columns))
    groups = [c.partition(".")[0] for c in columns]
    single = len(keys) == 1
    one_reference = groups.count("reference") == 1
    colors = (f"C{i % 10}" for i in range(len(columns) + len(keys)))
    key_color = {} if single else {k: next(colors) for k in keys}
    out: dict[str, dict[str, Any]] = {}
    for column, group in zip(columns, groups, strict=True):
        counterpart = sum(_key(c) == _key(column) for c in columns) > 1
        style: dict[str, Any] = {"linewidth": 1.3, "linestyle": "-", "zorder": 3}
        if group == "estimate":
            style.update(linestyle="--", linewidth=1.2, zorder=4)
        elif group == "output":
            # Measurements are noisy: thin (and pale beside what they measure), under the true values.
            style.update(linewidth=0.7, alpha=0.6, zorder=2)
            if not counterpart:
                style.update(linewidth=1.0, alpha=1.0)
        elif group == "reference":
            # A reference is piecewise constant: drawn as steps, not as ramps between samples.
            style.update(linestyle=(0, (5, 2)), linewidth=1.2, drawstyle="steps-post", zorder=5)
        elif group == "input":
            # Inputs are held between samples (zero-order hold).
            style.update(drawstyle="steps-post")
        elif group == "signal" and counterpart:
            style.update(linestyle=(0, (3, 1, 1, 1)), linewidth=1.3, zorder=4)
        if group == "reference" and one_reference:
            style["color"] = "black"
        elif single:
            style["color"] = "0.5" if group == "output" and counterpart else next(colors)
        else:
            style["color"] = key_color[_key(column)]
        out[column] = style
    return out


def _label(column: str, unit: str) -> str:
    """``state theta [rad]``: the group, the port's name and its unit, as a recording names its series."""
    group, _, name = column.partition(".")
    return f"{group} {name}" + (f" [{unit}]" if unit else "")


def _wrap(text: str) -> str:
    return textwrap.fill(text, _LEGEND_WIDTH, break_long_words=False, break_on_hyphens=False)


def _unwrapped_breaks(time: np.ndarray, values: np.ndarray, unit: str) -> tuple[np.ndarray, np.ndarray]:
    """``(time, values)`` with a gap where an angle wrapped from pi to -pi (or back).

    A wrapped angle jumps by 2 pi in one sample; a line drawn across the jump looks like a swing
    through zero that never happened.  Only angles that stay within [-pi, pi] are broken up.
    """
    finite = values[np.isfinite(values)]
    if unit != "rad" or finite.size < 2 or np.max(np.abs(finite)) > math.pi + 1e-6:
        return time, values
    jumps = np.flatnonzero(np.abs(np.diff(values)) > math.pi) + 1
    if jumps.size == 0:
        return time, values
    return np.insert(time, jumps, np.nan), np.insert(values, jumps, np.nan)


# -------------------------------------------------------------------------- figure
def _resolve(result: RunResult, lab: Lab[Any] | None, scenario: Scenario | None) -> tuple[Lab[Any], Scenario]:
    """The lab (its true plant, where the run's differed) and the scenario that ran, as the recording had them."""
    from reglab.simulation.run import true_plant

    if lab is None:
        from reglab.model.registry import load_lab

        try:
            lab = load_lab(result.lab, result.parameter_set, result.params)
        except ReglabError as exc:
            raise ReglabError(f"cannot make lab {result.lab!r} again to plot its run ({exc}); pass lab=") from None
    elif lab.name != result.lab:
        raise ReglabError(f"the run is of lab {result.lab}; got lab {lab.name} to plot it with")
    if scenario is None:
        scenario = lab.scenario(result.scenario)
        if result.initial:
            scenario = dataclasses.replace(scenario, initial_state={**scenario.initial_state, **result.initial})
    elif scenario.name != result.scenario:
        raise ReglabError(f"the run is of scenario {result.scenario}; got scenario {scenario.name} to plot it with")
    if result.plant:
        lab = true_plant(lab, result.plant)
    return lab, scenario


def _title(result: RunResult, lab: Lab[Any], scenario: Scenario) -> str:
    lines = [
        f"{result.lab} / {result.scenario}: spec {'PASS' if result.passed else 'FAIL'}",
        f"controller {result.controller}, parameters {result.parameter_set}, seed {result.seed}, "
        f"Ts = {result.sample_time:g} s",
    ]
    declared = lab.parameter_type.declaration()

    def value(v: Any, unit: str) -> str:
        return f"{v:g} {unit}".rstrip() if isinstance(v, float | int) else str(v)

    extra = []
    if result.plant:
        plant = (f"{k} = {value(v, declared[k].unit if k in declared else '')}" for k, v in result.plant.items())
        extra.append("true plant " + ", ".join(plant))
    if result.initial:
        initial = (f"{k} = {value(v, lab.states[k].unit)}" for k, v in result.initial.items())
        extra.append("initial " + ", ".join(initial))
    if not math.isclose(result.duration, scenario.duration):
        extra.append(f"{result.duration:g} s of the scenario's {scenario.duration:g} s")
    if extra:
        lines.append("; ".join(extra))
    return "\n".join(lines)


def _finite_range(values: Sequence[np.ndarray]) -> tuple[float, float] | None:
    finite = [v[np.isfinite(v)] for v in values]
    finite = [v for v in finite if v.size]
    if not finite:
        return None
    return float(min(v.min() for v in finite)), float(max(v.max() for v in finite))


def _draw_panel(
    ax: Axes, title: str, columns: Sequence[str], guides: Sequence[PlotGuide], trajectory: Trajectory, t_end: float
) -> None:
    units = trajectory.units
    styles = _styles(columns)
    for column in columns:
        values = trajectory[column]
        label = _label(column, units[column])
        if not np.isfinite(values).any():
            label += " (no values)"
        time, shown = _unwrapped_breaks(trajectory.time, values, units[column])
        ax.plot(time, shown, label=_wrap(label), gid=column, **styles[column])
    data = _finite_range([trajectory[c] for c in columns])
    low, high = data if data is not None else (math.inf, -math.inf)
    span = high - low
    shown_low, shown_high = low, high
    labels: set[str] = set()
    # Two requirements in one panel (a bound on each of two columns) differ in their dashes.
    bounds = dict.fromkeys(g.label for g in guides if g.kind == "bound")
    dashes = {label: _DASHES[k % len(_DASHES)] for k, label in enumerate(bounds)}
    for guide in guides:
        levels = [line.value for line in guide.lines]
        # A bound far outside the data would squash the curves flat: it is left off the scale, and its label says so.
        far = data is not None and span > 0 and any(v > high + 2 * span or v < low - 2 * span for v in levels)
        label = _wrap(guide.label + (" (off scale)" if far else ""))
        if not far:
            shown_low, shown_high = min(shown_low, *levels), max(shown_high, *levels)
        # One requirement drawn beside two columns (two torques, two levels) is one legend entry.
        _draw_guide(ax, guide, label if label not in labels else "_nolegend_", dashes.get(guide.label, "-."))
        labels.add(label)
    if math.isfinite(shown_low) and math.isfinite(shown_high):
        margin = 0.06 * (shown_high - shown_low) or 0.06 * max(abs(shown_high), 1.0)
        ax.set_ylim(shown_low - margin, shown_high + margin)
    ax.set_xlim(0.0, t_end if t_end > 0 else 1.0)
    ax.set_title(title, fontsize=_FONT + 1, loc="left")
    panel_units = list(dict.fromkeys(units[c] for c in columns if units[c]))
    if panel_units:
        ax.set_ylabel(f"[{', '.join(panel_units)}]", fontsize=_FONT)
    ax.tick_params(labelsize=_FONT)
    ax.yaxis.get_offset_text().set_fontsize(_FONT)
    ax.grid(True, alpha=0.3, linewidth=0.5)
    # Beside the panel, not in it: a legend inside would cover data somewhere in some run.
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=_FONT - 0.5, frameon=False, borderaxespad=0.0)


def _draw_guide(ax: Axes, guide: PlotGuide, label: str, linestyle: Any) -> None:
    if guide.kind == "band":
        for k in range(0, len(guide.lines), 2):
            lower, upper = guide.lines[k], guide.lines[k + 1]
            stop = float(lower.stop if lower.stop is not None else lower.start)
            ax.fill_between(
                [lower.start, stop],
                lower.value,
                upper.value,
                facecolor=_BAND_COLOR,
                alpha=0.2,
                edgecolor="none",
                label=label if k == 0 else "_nolegend_",
                gid=guide.gid,
                zorder=1,
            )
            # The band's edges at full strength: a narrow band is a hairline otherwise.
            ax.hlines([lower.value, upper.value], lower.start, stop, colors=_BAND_COLOR, linewidth=0.8, zorder=1.5)
        return
    for k, line in enumerate(guide.lines):
        ax.hlines(
            line.value,
            line.start,
            float(line.stop if line.stop is not None else line.start),
            colors=_BOUND_COLOR if guide.kind == "bound" else _LAB_LINE_COLOR,
            linestyles=linestyle,
            linewidth=1.0,
            label=label if k == 0 else "_nolegend_",
            gid=guide.gid,
            zorder=6,
        )


def _spec_cells(spec: Sequence[SpecRow]) -> list[list[str]]:
    rows = [["metric", "value", "required", "", "what it measures"]]
    for row in spec:
        unit = f" {row.unit}" if row.unit else ""
        value = "n/a" if math.isnan(row.value) else f"{row.value:.4g}{unit}"
        sense = "≤" if row.sense == "<=" else "≥"
        what = textwrap.shorten(row.note or row.description, 64, placeholder=" ...")
        rows.append([row.name, value, f"{sense} {row.bound:g}{unit}", "pass" if row.passed else "FAIL", what])
    return rows


def _draw_spec(ax: Axes, spec: Sequence[SpecRow]) -> None:
    """The spec as a table: metric, value, requirement, verdict (a failure in red), what it measures."""
    ax.axis("off")
    cells = _spec_cells(spec)
    # Columns as wide as their longest entry (a table's default is equal widths, which clips names).
    chars = [max(len(r[c]) for r in cells) + 2 for c in range(len(cells[0]))]
    table = ax.table(
        cellText=cells[1:],
        colLabels=cells[0],
        colWidths=[n / sum(chars) for n in chars],
        cellLoc="left",
        loc="upper center",
        edges="horizontal",
    )
    table.auto_set_font_size(False)
    table.set_fontsize(_FONT)
    for (r, c), cell in table.get_celld().items():
        cell.set_linewidth(0.4)
        cell.PAD = 0.02
        if r == 0:
            cell.get_text().set_fontweight("bold")
        elif not spec[r - 1].passed:
            cell.get_text().set_color(_BOUND_COLOR)
            if c == 3:
                cell.get_text().set_fontweight("bold")


def _legend_lines(columns: Sequence[str], guides: Sequence[PlotGuide], trajectory: Trajectory) -> int:
    """How many text lines a panel's legend has at most (every guide off the scale, every label wrapped)."""
    units = trajectory.units
    texts = [_label(c, units[c]) for c in columns] + list(dict.fromkeys(g.label + " (off scale)" for g in guides))
    return sum(_wrap(t).count("\n") + 1 for t in texts)


def run_figure(
    result: RunResult,
    *,
    lab: Lab[Any] | None = None,
    scenario: Scenario | None = None,
    title: str | None = None,
) -> Figure:
    """The figure of a run: one subplot per panel on a shared time axis, the spec's guides, the spec table.

    Parameters
    ----------
    result : RunResult
        What :func:`reglab.run` returned.
    lab : Lab, optional
        The lab the run was given (the nominal one: the run's true plant, if it had one, is made from
        it); made again from the result's lab name and parameters when omitted.
    scenario : Scenario, optional
        The scenario that ran; the lab's scenario of the result's name when omitted.
    title : str, optional
        The figure's title; by default the lab, scenario, controller, parameter set, seed and verdict.

    Returns
    -------
    matplotlib.figure.Figure
        On an Agg canvas (nothing is shown): ``figure.savefig(...)`` or :func:`plot_run` writes it.
        Its panels are ``figure.subfigs[0].axes`` (in the order of :func:`plot_panels`), the spec
        table is in ``figure.subfigs[1]``.  Each data curve's ``gid`` is its column, each guide's
        ``"metric:column"`` (a lab line's ``"name:column"``).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    lab, scenario = _resolve(result, lab, scenario)
    trajectory = result.trajectory
    if len(trajectory) == 0:
        raise ReglabError(f"the run of {result.lab} / {result.scenario} has no samples to plot")
    t_end = float(trajectory.time[-1])
    panels = plot_panels(lab, scenario, trajectory)
    guides = plot_guides(lab, scenario, trajectory, result.spec)
    by_panel = [[g for g in guides if g.signal in columns] for _, columns in panels]
    # Panels share a page when they can, and each is tall enough for the legend beside it.
    base = min(1.9, max(1.2, 8.5 / max(len(panels), 1)))
    heights = [
        max(base, 0.35 + 0.13 * _legend_lines(columns, panel_guides, trajectory))
        for (_, columns), panel_guides in zip(panels, by_panel, strict=True)
    ]
    heading = title or _title(result, lab, scenario)
    header = 0.3 + 0.17 * (heading.count("\n") + 1)
    table = 0.17 * (len(result.spec) + 1) + 0.15 if result.spec else 0.0
    figure = Figure(figsize=(WIDTH, header + sum(heights) + 0.35 + table), layout="constrained")
    FigureCanvasAgg(figure)
    figure.suptitle(heading, fontsize=_FONT + 2)
    # The table below the panels in a figure of its own, so it may be as wide as the page (the panels
    # leave room for their legends).
    parts = figure.subfigures(2, 1, squeeze=False, height_ratios=[sum(heights) + 0.35, max(table, 1e-3)])
    top, bottom = parts[0, 0], parts[1, 0]
    grid = top.add_gridspec(len(panels), 1, height_ratios=heights)
    first: Axes | None = None
    for k, ((panel_title, columns), panel_guides) in enumerate(zip(panels, by_panel, strict=True)):
        ax = top.add_subplot(grid[k], sharex=first)
        first = first or ax
        _draw_panel(ax, panel_title, columns, panel_guides, trajectory, t_end)
        if k < len(panels) - 1:
            ax.tick_params(labelbottom=False)
        else:
            ax.set_xlabel("time t [s]", fontsize=_FONT)
    if result.spec:
        _draw_spec(bottom.add_subplot(), result.spec)
    return figure


def plot_run(
    result: RunResult,
    path: str | Path,
    *,
    lab: Lab[Any] | None = None,
    scenario: Scenario | None = None,
    title: str | None = None,
) -> Path:
    """Write the figure of a run (:func:`run_figure`) to ``path``: a ``.png``, ``.pdf`` or ``.svg`` file.

    Parameters
    ----------
    result : RunResult
        What :func:`reglab.run` returned.
    path : str or Path
        The file; its folder must exist (see :func:`check_plot_path`).
    lab, scenario, title
        As for :func:`run_figure`.

    Returns
    -------
    Path
        ``path``.
    """
    path = check_plot_path(path)
    figure = run_figure(result, lab=lab, scenario=scenario, title=title)
    try:
        figure.savefig(path, format=path.suffix[1:].lower(), dpi=DPI)
    except OSError as exc:
        raise ReglabError(f"cannot write plot {str(path)!r}: {exc.strerror or exc}") from None
    return path
