"""Grading a controller under variations it was not tuned on: ``reglab check``.

A real rig is never the model a controller was designed for.  :func:`check` runs one task (a
scenario and its spec) many times, each time on a *variation*: the true plant's parameters drawn
within the bands the lab declares (:class:`Variations`: masses, lengths, gravity, tank areas, motor
constants, at least +-10 % unless the lab says why less), initial states drawn within their bands,
and a fresh noise seed.  Only the plant varies: the controller is made from, and can read, the
nominal parameters alone (:func:`reglab.run`'s ``plant=``), as a student knows only the rig's data
sheet.  The variations follow from the check's seed: the default seed is for practice, a
teacher's own seed makes them secret.

Each variation can be reproduced with ``reglab run`` (:attr:`Variation.command`).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from reglab.errors import ControllerError, DivergenceError, ReglabError
from reglab.model.lab import Lab, Variations
from reglab.model.registry import LabLike, lab_reference
from reglab.threads import with_one_blas_thread
from reglab.validation import number
from reglab.validation import seed as as_seed

__all__ = ["CheckResult", "RowSummary", "Variation", "Variations", "check", "draw_variations"]


@dataclass(frozen=True)
class Variation:
    """One draw: the noise seed, the true plant's parameters, the initial states."""

    index: int
    seed: int
    plant: Mapping[str, float]
    initial: Mapping[str, float]

    def command(self, lab: str, task: str, controller: str | None) -> str:
        """The ``reglab run`` command that repeats this variation."""
        parts = ["reglab run", lab, "--scenario", task]
        if controller:
            parts += ["--controller", controller]
        parts += ["--seed", str(self.seed)]
        parts += [f"--plant {k}={v:.10g}" for k, v in self.plant.items()]
        parts += [f"--initial {k}={v:.10g}" for k, v in self.initial.items()]
        return " ".join(parts)


def draw_variations(lab: Lab, task: str, n: int, check_seed: int) -> list[Variation]:
    """``n`` variations of ``lab``'s plant and of the task's initial state, from ``check_seed``.

    Parameters are drawn uniformly within their bands; a draw the lab refuses (a rod whose inertia
    falls below the parallel-axis bound, an arm whose target leaves its workspace) is drawn again.
    """
    bands = lab.variations
    scenario = lab.scenario(task)
    nominal = lab.params.as_dict()
    start = lab.initial_state(scenario) if lab.model is not None or bands.initial_state else None
    out = []
    for k, child in enumerate(np.random.SeedSequence(check_seed).spawn(n)):
        rng = np.random.default_rng(child)
        noise_seed = int(rng.integers(0, 2**31 - 1))
        for _attempt in range(100):
            plant = {
                name: float(nominal[name]) * (1.0 + band * rng.uniform(-1.0, 1.0))
                for name, band in bands.parameters.items()
            }
            initial = {}
            for name, band in bands.initial_state.items():
                assert start is not None
                initial[name] = float(start[lab.states.index(name)] + band * rng.uniform(-1.0, 1.0))
            try:
                type(lab)(lab.parameter_set, {**nominal, **plant})
            except ReglabError:
                continue
            break
        else:
            raise ReglabError(f"lab {lab.name}: no valid variation within its bands in 100 draws")
        out.append(Variation(k, noise_seed, plant, initial))
    return out


@dataclass(frozen=True)
class RowSummary:
    """One spec row over all variations: how often it passed, its worst value and where."""

    name: str
    unit: str
    sense: str
    bound: float
    passes: int
    runs: int
    worst: float
    worst_variation: int | None

    @property
    def fraction(self) -> float:
        return self.passes / self.runs if self.runs else math.nan

    def to_dict(self) -> dict[str, Any]:
        from reglab.model.spec import json_number

        return {
            "name": self.name,
            "unit": self.unit,
            "sense": self.sense,
            "bound": self.bound,
            "pass_fraction": self.fraction,
            "worst": json_number(self.worst),
            "worst_variation": self.worst_variation,
        }


@dataclass
class CheckResult:
    """What :func:`check` found."""

    lab: str
    task: str
    controller: str
    controller_spec: str | None
    seed: int
    threshold: float
    variations: list[Variation]
    outcomes: list[dict[str, Any]]
    rows: list[RowSummary]
    #: The lab as the command line names it (a registered name, or FILE.py:CLASS).
    lab_spec: str | None = None

    @property
    def pass_fraction(self) -> float:
        """The fraction of variations whose whole spec passed."""
        return sum(o["passed"] for o in self.outcomes) / len(self.outcomes) if self.outcomes else math.nan

    @property
    def passed(self) -> bool:
        """Whether at least ``threshold`` of the variations (all of them by default) passed their whole spec."""
        return self.pass_fraction >= self.threshold - 1e-12

    def worst_variation(self) -> int | None:
        """The variation to look at first: one whose controller raised, else the worst of the first failing row.

        None when every variation passed.
        """
        for outcome in self.outcomes:
            if outcome.get("error"):
                return int(outcome["index"])
        for row in self.rows:
            if row.passes < row.runs and row.worst_variation is not None:
                return row.worst_variation
        failed = [o for o in self.outcomes if not o["passed"]]
        return int(failed[0]["index"]) if failed else None

    def reproduce(self, index: int) -> str:
        return self.variations[index].command(self.lab_spec or self.lab, self.task, self.controller_spec)

    def table(self) -> str:
        n = len(self.variations)
        head = f"{self.lab} / {self.task}: controller {self.controller}, {n} variations (check seed {self.seed})"
        rows = [("metric", "passed", "worst", "bound", "worst in")]
        for r in self.rows:
            worst = f"{r.worst:.5g} {r.unit}".rstrip() if not math.isnan(r.worst) else "n/a"
            where = f"variation {r.worst_variation}" if r.worst_variation is not None else ""
            rows.append((r.name, f"{r.passes}/{r.runs}", worst, f"{r.sense} {r.bound:g} {r.unit}".rstrip(), where))
        width = [max(len(row[i]) for row in rows) for i in range(4)]
        lines = [head] + [
            f"  {a:<{width[0]}}  {b:>{width[1]}}  {c:>{width[2]}}  {d:<{width[3]}}  {e}".rstrip()
            for a, b, c, d, e in rows
        ]
        verdict = "PASS" if self.passed else "FAIL"
        lines.append(f"  spec passed in {sum(o['passed'] for o in self.outcomes)}/{n} variations: {verdict}")
        first = self.worst_variation()
        if first is not None:
            lines.append(f"  repeat variation {first}: {self.reproduce(first)}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        return {
            "lab": self.lab,
            "task": self.task,
            "controller": self.controller,
            "seed": self.seed,
            "threshold": self.threshold,
            "pass_fraction": self.pass_fraction,
            "passed": self.passed,
            "rows": [r.to_dict() for r in self.rows],
            "variations": [
                {**o, "command": self.reproduce(o["index"]), "plant": dict(v.plant), "initial": dict(v.initial)}
                for o, v in zip(self.outcomes, self.variations, strict=True)
            ],
        }


def _outcomes(
    nominal: Lab, task: str, controller: Any, draws: list[Variation], progress: bool, by_class: bool
) -> list[Any]:
    """Each variation's ``(controller name, passed, metrics, spec rows)``, or the error that stopped it.

    On the lock-step engine (:mod:`reglab.simulation.engine`: every variation is bit for bit its single run) when
    the lab, given by name or class, has a MuJoCo model and the controller is the lab's own, a class or
    ``FILE:CLASS``; one run after another for an instance (it is one object: it cannot be in every
    variation at once), a lab given as an object (it may be more than its parameters) or an LTI lab.
    An error that is not the variation's own (a controller that cannot be made) is raised.
    """
    from reglab.simulation.run import run

    if by_class and nominal.model is not None and (controller is None or isinstance(controller, str | type)):
        from reglab.simulation.engine import Member, run_members

        if progress:
            print(f"reglab: check {nominal.name}/{task}: {len(draws)} variations in lock-step", file=sys.stderr)
        told = nominal.params.as_dict()
        members = [Member(overrides=told, plant=v.plant, initial=v.initial, seed=v.seed) for v in draws]
        results = run_members(
            type(nominal), members, scenario=task, params=nominal.parameter_set, controller=controller
        )
        out: list[Any] = []
        for r in results:
            if r.error is None:
                out.append((r.controller, r.passed, r.metrics, r.spec))
            elif r.error_type in ("DivergenceError", "ControllerError"):
                out.append(ReglabError(r.error))
            else:
                raise ReglabError(r.error)
        return out
    out = []
    for v in draws:
        if progress:
            print(f"reglab: check {nominal.name}/{task}: variation {v.index + 1}/{len(draws)}", file=sys.stderr)
        try:
            result = run(nominal, task, seed=v.seed, controller=controller, plant=v.plant, initial=v.initial)
        except (DivergenceError, ControllerError) as exc:
            out.append(exc)
            continue
        out.append((result.controller, result.passed, result.metrics, result.spec))
    return out


@with_one_blas_thread
def check(
    lab: LabLike,
    controller: Any = None,
    *,
    task: str | None = None,
    variations: int = 10,
    seed: int = 0,
    threshold: float = 1.0,
    params: str | None = None,
    progress: bool = False,
) -> CheckResult:
    """Grade ``controller`` (as :func:`reglab.run` takes it) on ``task`` under ``variations`` draws.

    Parameters
    ----------
    lab : str, Lab subclass or Lab
        The lab, as for :func:`reglab.run` (its parameters are the nominal ones the controller knows).
    controller : None, str, class or object
        As for :func:`reglab.run`; an instance is reset before each variation.
    task : str, optional
        The scenario whose spec grades it (the lab's default scenario when None).
    variations : int
        How many variations (1 to 1000).
    seed : int
        The check's seed: it fixes every variation.
    threshold : float
        The fraction of variations that must pass their whole spec (1: all of them).
    """
    from reglab.model.registry import as_lab

    nominal = as_lab(lab, params, None)
    check_seed = as_seed(seed, "seed")
    n = int(number(variations, "variations", low=1, high=1000))
    if n != variations:
        raise ReglabError(f"variations must be a whole number in [1, 1000]; got {variations!r}")
    threshold = number(threshold, "threshold", low=0.0, high=1.0)
    scenario = nominal.scenario(task)
    draws = draw_variations(nominal, scenario.name, n, check_seed)
    spec_text = controller if isinstance(controller, str) else None
    outcomes: list[dict[str, Any]] = []
    values: dict[str, list[tuple[float, int, bool]]] = {r.metric: [] for r in scenario.spec}
    name = "default"
    results = _outcomes(nominal, scenario.name, controller, draws, progress, not isinstance(lab, Lab))
    for v, outcome in zip(draws, results, strict=True):
        if isinstance(outcome, ReglabError):
            outcomes.append({"index": v.index, "seed": v.seed, "passed": False, "error": str(outcome), "metrics": {}})
            for metric in values:
                values[metric].append((math.nan, v.index, False))
            continue
        name, passed, metrics, spec = outcome
        outcomes.append({"index": v.index, "seed": v.seed, "passed": passed, "error": "", "metrics": dict(metrics)})
        for row in spec:
            values[row.name].append((row.value, v.index, row.passed))
    definitions = {m.name: m for m in scenario.metric_definitions(nominal)}
    rows = []
    for requirement in scenario.spec:
        seen = values[requirement.metric]
        passes = sum(ok for _, _, ok in seen)
        # The worst: a failure that could not be measured, else the value farthest on the wrong side.
        sign = 1.0 if requirement.sense == "<=" else -1.0
        ranked = sorted(seen, key=lambda e: (math.isnan(e[0]), sign * e[0] if not math.isnan(e[0]) else 0.0))
        worst_value, worst_index, _ = ranked[-1] if ranked else (math.nan, None, False)
        rows.append(
            RowSummary(
                requirement.metric,
                definitions[requirement.metric].unit,
                requirement.sense,
                requirement.bound,
                passes,
                len(seen),
                worst_value,
                worst_index,
            )
        )
    if controller is not None and not isinstance(controller, str):
        name = getattr(controller, "__name__", type(controller).__name__)
    lab_spec = lab if isinstance(lab, str) else lab_reference(type(nominal))
    return CheckResult(
        nominal.name, scenario.name, name, spec_text, check_seed, threshold, draws, outcomes, rows, lab_spec
    )
