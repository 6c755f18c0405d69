"""The picture of a sweep: where in the swept space the spec passes.

- Two or more grid axes: a heat map over the first two, each cell the fraction of its members
  (every seed, every value of the other axes) that pass, with the percentage written in.
- One axis (or random axes only, with one): the worst spec row's margin of every member against the
  axis, passing members in green and failing ones in red; the margin is the distance to the bound
  relative to the bound, so 0 is the spec's edge.
- Two random axes: the members as points over the two, coloured by their verdict.
- No axes (only seeds): a histogram of the margins.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from reglab.plots.time_series import DPI, check_plot_path

if TYPE_CHECKING:
    from reglab.sweeps.study import SweepResult

_PASS, _FAIL = "tab:green", "tab:red"


def _numeric(values: tuple[Any, ...]) -> bool:
    return all(isinstance(v, float | int) for v in values)


def plot_sweep(result: SweepResult, path: str | Path) -> Path:
    """Draw ``result`` (see the module docstring) to ``path`` (PNG, SVG or PDF); returns the path."""
    path = check_plot_path(path)
    figure = Figure(figsize=(6.4, 4.8), layout="constrained")
    ax = figure.add_subplot()
    rows = result.rows
    title = (
        f"{result.lab} / {result.scenario}: {len(rows)} members, "
        f"{sum(r['passed'] for r in rows)} pass ({100 * result.pass_rate:.0f} %)"
    )
    grid_axes = [a for a in result.axes if a.kind == "grid"]
    if len(grid_axes) >= 2:
        x, y = grid_axes[0], grid_axes[1]
        xs, ys = list(dict.fromkeys(x.values)), list(dict.fromkeys(y.values))
        passed = np.zeros((len(ys), len(xs)))
        count = np.zeros((len(ys), len(xs)))
        for r in rows:
            i, j = ys.index(r[y.name]), xs.index(r[x.name])
            count[i, j] += 1
            passed[i, j] += bool(r["passed"])
        fraction = np.where(count > 0, passed / np.maximum(count, 1), np.nan)
        cmap = ListedColormap(["#d7301f", "#fc8d59", "#fdcc8a", "#d9f0a3", "#78c679", "#238443"])
        image = ax.imshow(fraction, origin="lower", aspect="auto", cmap=cmap, vmin=0.0, vmax=1.0)
        ax.set_xticks(range(len(xs)), [_tick(v) for v in xs], rotation=45 if len(xs) > 6 else 0)
        ax.set_yticks(range(len(ys)), [_tick(v) for v in ys])
        for i in range(len(ys)):
            for j in range(len(xs)):
                if count[i, j]:
                    ax.text(j, i, f"{100 * fraction[i, j]:.0f}", ha="center", va="center", fontsize=7)
        figure.colorbar(image, ax=ax, label="fraction of members passing")
        ax.set_xlabel(_label(result, x.name))
        ax.set_ylabel(_label(result, y.name))
        if len(grid_axes) > 2 or len(result.axes) > 2:
            title += "\n(each cell: every seed and every value of the other axes)"
    elif len(result.axes) >= 2 and all(_numeric(a.values) for a in result.axes[:2]):
        x, y = result.axes[0], result.axes[1]
        for verdict, colour, label in ((True, _PASS, "passes"), (False, _FAIL, "fails")):
            chosen = [r for r in rows if bool(r["passed"]) is verdict]
            ax.scatter([r[x.name] for r in chosen], [r[y.name] for r in chosen], s=12, c=colour, label=label)
        ax.set_xlabel(_label(result, x.name))
        ax.set_ylabel(_label(result, y.name))
        ax.legend(loc="best", fontsize=8)
    elif result.axes:
        x = result.axes[0]
        positions = list(dict.fromkeys(x.values))
        numeric = _numeric(x.values)
        for verdict, colour, label in ((True, _PASS, "passes"), (False, _FAIL, "fails")):
            chosen = [r for r in rows if bool(r["passed"]) is verdict and math.isfinite(r["margin"])]
            xs_ = [r[x.name] if numeric else positions.index(r[x.name]) for r in chosen]
            ax.scatter(xs_, [r["margin"] for r in chosen], s=12, c=colour, label=label)
        if not numeric:
            ax.set_xticks(range(len(positions)), [str(v) for v in positions])
        ax.axhline(0.0, color="0.3", linewidth=0.8, linestyle="--")
        ax.set_xlabel(_label(result, x.name))
        ax.set_ylabel("margin to the spec (worst row, relative to its bound)")
        ax.legend(loc="best", fontsize=8)
    else:
        margins = [r["margin"] for r in rows if math.isfinite(r["margin"])]
        ax.hist(margins, bins=max(5, min(40, len(margins) // 3)), color="0.5")
        ax.axvline(0.0, color=_FAIL, linewidth=1.0, linestyle="--")
        ax.set_xlabel("margin to the spec (worst row, relative to its bound)")
        ax.set_ylabel("members")
    ax.set_title(title, fontsize=9)
    figure.savefig(path, format=path.suffix[1:].lower(), dpi=DPI)
    return path


def _tick(value: Any) -> str:
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def _label(result: SweepResult, name: str) -> str:
    unit = next((a.unit for a in result.axes if a.name == name), "")
    return f"{name} ({unit})" if unit else name
