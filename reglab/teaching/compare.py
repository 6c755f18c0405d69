"""``reglab compare``: two controllers on the same scenario, plant, noise and seed, side by side.

Each controller is the lab's own (``"default"``) or one of the forms ``reglab run --controller`` takes
(``FILE.py:CLASS``, ``MODULE:CLASS``, a class or an instance).  Both runs see the same measurement noise
(the same seed), so every difference in the table is the controllers'.  The one recording holds both: each
panel shows both runs' curves of a quantity (run ``a`` blue, ``b`` orange) with the spec's bounds, and
each run has its own 3D scene.

(Not to be confused with :mod:`reglab.model.linearity`, the open-loop scenarios that set a nonlinear model
beside its linearization.)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from reglab.model.registry import LabLike
from reglab.simulation.run import RunResult, run
from reglab.validation import seed as check_seed

__all__ = ["DEFAULT", "ComparisonResult", "compare"]

#: The word that names a lab's own controller on the command line.
DEFAULT = "default"
LABELS = ("a", "b")


@dataclass(frozen=True)
class ComparisonResult:
    """Two runs of one scenario and the recording that holds both."""

    runs: tuple[RunResult, RunResult]
    titles: tuple[str, str]
    recording: str | None = None

    @property
    def lab(self) -> str:
        return self.runs[0].lab

    @property
    def scenario(self) -> str:
        return self.runs[0].scenario

    def table(self) -> str:
        """Metric, bound, and each run's value and verdict, one row per spec row."""
        a, b = self.runs
        head = f"{a.lab} / {a.scenario}  (parameters: {a.parameter_set}, seed {a.seed}; the same noise for both)"

        def cell(row) -> str:
            value = f"{row.value:.5g} {row.unit}".rstrip() if not math.isnan(row.value) else "n/a"
            return f"{value}  {'pass' if row.passed else 'FAIL'}"

        rows = [
            (ra.name, f"{ra.sense} {ra.bound:g} {ra.unit}".rstrip(), cell(ra), cell(rb))
            for ra, rb in zip(a.spec, b.spec, strict=True)
        ]
        rows.append(("spec", "", "PASS" if a.passed else "FAIL", "PASS" if b.passed else "FAIL"))
        header = ("metric", "bound", *self.titles)
        width = [max(len(r[i]) for r in [header, *rows]) for i in range(4)]
        lines = [head] + [
            f"  {r[0]:<{width[0]}}  {r[1]:<{width[1]}}  {r[2]:>{width[2]}}  {r[3]:>{width[3]}}".rstrip()
            for r in [header, *rows]
        ]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object ``reglab compare --json`` prints: both runs under their labels."""
        return {
            "lab": self.lab,
            "scenario": self.scenario,
            "runs": {label: {"title": title, **result.to_dict()} for label, title, result in self._labelled()},
            "recording": self.recording,
        }

    def _labelled(self):
        return zip(LABELS, self.titles, self.runs, strict=True)


def _controller(which: Any) -> Any:
    return None if isinstance(which, str) and which == DEFAULT else which


def compare(
    lab: LabLike,
    first: Any,
    second: Any,
    *,
    scenario: str | None = None,
    params: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    seed: int = 0,
    duration: float | None = None,
    out: str | Path | None = None,
    progress: bool = False,
) -> ComparisonResult:
    """Run ``first`` and ``second`` on one scenario and record both side by side.

    Parameters
    ----------
    lab : str, Lab subclass or Lab
        The lab, as for :func:`reglab.run` (an instance: then ``params`` and ``overrides`` must be omitted).
    first, second : str, class or object
        ``"default"`` for the lab's own controller, or what :func:`reglab.run` takes as ``controller``.
    scenario, params, overrides, seed, duration
        As for :func:`reglab.run`, the same for both runs.
    out : path, optional
        One ``.rrd`` recording with both runs.
    progress : bool
        Print progress to stderr on long runs.

    Returns
    -------
    ComparisonResult
    """
    from reglab.model.registry import as_lab
    from reglab.recording.recorder import Recorder, RunLayout, recording_path

    seed = check_seed(seed)
    nominal = as_lab(lab, params, overrides)
    scen = nominal.scenario(scenario)
    if out is not None:
        out = recording_path(out)  # a bad path fails here, before either run is simulated
    results = tuple(
        run(nominal, scen.name, seed=seed, duration=duration, controller=_controller(c), progress=progress)
        for c in (first, second)
    )
    titles = tuple(f"{label}: {result.controller}" for label, result in zip(LABELS, results, strict=True))
    comparison = ComparisonResult((results[0], results[1]), (titles[0], titles[1]))
    if out is None:
        return comparison
    runs = [RunLayout(label, title, r.trajectory.layout()) for label, title, r in comparison._labelled()]
    recorder = Recorder.of_runs(out, nominal, scen, runs, seed=seed)
    for label, _, result in comparison._labelled():
        recorder.append(result.trajectory, 0, len(result.trajectory), run=label)
    recorder.finish_runs([r.trajectory for r in results], [r.spec for r in results])
    return ComparisonResult(comparison.runs, comparison.titles, str(out))
