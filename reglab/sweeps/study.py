"""Sweeps: hundreds to thousands of closed-loop runs of one lab, on the lock-step engine.

A sweep is a set of *axes*, each a parameter and the values it takes, and a
number of noise seeds.  ``grid`` axes combine as a grid (every combination);
``random`` axes are drawn uniformly, ``samples`` times, from the sweep's seed.
An axis named ``NAME`` sets the parameter as ``reglab run --set`` does (the
controller is told it and designed for it); ``plant.NAME`` sets only the true
plant, as ``--plant`` does (a plant parameter the controller is not told: a
Monte Carlo over plant spread).  Every combination runs once per seed.

    result = reglab.sweep("tanks", grid={"q_level": (100, 10000, 9)}, seeds=4)
    result.summary()              # pass rate, best members, each spec row's spread
    result.write("tanks.csv")     # one row per member: axes, seed, verdict, metrics (or .parquet)
    result.plot("tanks.png")      # a heat map over two axes, a scatter otherwise

Members run on :func:`reglab.simulation.engine.run_members` in chunks; ``workers``
processes (``executor="local"``) or Ray tasks (``executor="ray"``, the
``reglab[ray]`` extra; see :mod:`reglab.sweeps.ray_executor`) run the chunks.  Each
member's metrics and verdict are those of the single ``reglab run`` with the
same settings and seed.
"""

from __future__ import annotations

import csv
import itertools
import math
import multiprocessing
import os
import time as _time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from reglab.errors import ReglabError
from reglab.model.registry import LabLike
from reglab.simulation.engine import Member, MemberProgress, MemberResult, run_members
from reglab.threads import with_one_blas_thread
from reglab.validation import seed as check_seed

__all__ = ["Axis", "SweepResult", "check_results_path", "parse_grid", "parse_random", "sweep"]

#: A sweep with more members than this needs ``confirm=True`` (``--yes``): a typo in N should not start
#: a day of computing.
CONFIRM_ABOVE = 100_000
EXECUTORS = ("local", "ray")
#: What a script that sweeps with worker processes must do (each worker imports the script first).
MAIN_GUARD = 'call reglab.sweep under `if __name__ == "__main__":`, since every worker process imports the script'
PLANT_PREFIX = "plant."


@dataclass(frozen=True)
class Axis:
    """One swept parameter: its name (``NAME`` or ``plant.NAME``), its values, and how they combine.

    A ``grid`` axis's values combine with every other grid axis's; a ``random`` axis's values are
    draws, the k-th of every random axis forming the k-th draw.
    """

    name: str
    values: tuple[float | str, ...]
    kind: str = "grid"
    unit: str = ""  #: the parameter's unit

    @property
    def parameter(self) -> str:
        return self.name.removeprefix(PLANT_PREFIX)

    @property
    def plant_only(self) -> bool:
        return self.name.startswith(PLANT_PREFIX)


def check_results_path(path: str | Path) -> Path:
    """``path`` as a Path if a results table can be written there (``.parquet`` or ``.csv``, an existing folder)."""
    path = Path(path)
    if path.suffix not in (".parquet", ".csv"):
        raise ReglabError(f"results file {str(path)!r}: use a name ending in .parquet or .csv")
    if not path.parent.is_dir():
        raise ReglabError(f"results file {str(path)!r}: folder {str(path.parent)!r} does not exist")
    return path


def parse_grid(text: str) -> tuple[str, tuple[float, float, int]]:
    """``NAME=LO:HI:N`` as ``(NAME, (LO, HI, N))``; a ReglabError saying what is accepted otherwise."""
    name, parts = _split(text, "--grid", "NAME=LO:HI:N")
    if len(parts) != 3:
        raise ReglabError(f"--grid {text!r}: give NAME=LO:HI:N (N values from LO to HI, both included)")
    lo, hi = (_float(p, f"--grid {name}") for p in parts[:2])
    try:
        n = int(parts[2])
    except ValueError:
        raise ReglabError(f"--grid {name}: N must be a whole number of values >= 1; got {parts[2]!r}") from None
    return name, (lo, hi, n)


def parse_random(text: str) -> tuple[str, tuple[float, float]]:
    """``NAME=LO:HI`` as ``(NAME, (LO, HI))``."""
    name, parts = _split(text, "--random", "NAME=LO:HI")
    if len(parts) != 2:
        raise ReglabError(f"--random {text!r}: give NAME=LO:HI (drawn uniformly between LO and HI)")
    lo, hi = (_float(p, f"--random {name}") for p in parts)
    return name, (lo, hi)


def _split(text: str, option: str, form: str) -> tuple[str, list[str]]:
    name, sep, rest = text.partition("=")
    if not sep or not name.strip():
        raise ReglabError(f"{option} {text!r}: give {form}")
    return name.strip(), rest.split(":")


def _float(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ReglabError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ReglabError(f"{what}: {text!r} is not a finite number")
    return value


def _axes(
    lab: Any, grid: Mapping[str, Any] | None, random: Mapping[str, Any] | None, samples: int | None, seed: int
) -> tuple[list[Axis], int]:
    """The sweep's axes, checked against the lab's parameters; and the number of combinations."""
    declared = lab.parameter_type.declaration()
    grid, random = dict(grid or {}), dict(random or {})
    both = set(grid) & set(random)
    if both:
        raise ReglabError(f"parameter {sorted(both)[0]} is both a grid and a random axis; sweep it one way")
    if random and samples is None:
        raise ReglabError("random axes need samples: how many draws (--samples N, N >= 1)")
    if samples is not None and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 1):
        raise ReglabError(f"samples must be a whole number >= 1; got {samples!r}")
    if samples is not None and not random:
        raise ReglabError("samples is the number of random draws: give random axes (--random NAME=LO:HI)")

    def info(name: str) -> Any:
        parameter = name.removeprefix(PLANT_PREFIX)
        if parameter not in declared:
            raise ReglabError(
                f"unknown parameter {parameter!r} for lab {lab.name}; use one of {', '.join(declared)} "
                f"(or plant.NAME for a plant parameter the controller is not told)"
            )
        item = declared[parameter]
        if name.startswith(PLANT_PREFIX) and item.group != "plant":
            raise ReglabError(
                f"{name}: only plant parameters can differ from what the controller is told; {parameter} is a "
                f"{item.group} parameter (sweep it as {parameter})"
            )
        return item

    axes: list[Axis] = []
    for name, spec in grid.items():
        item = info(name)
        if item.choices is not None:
            values: tuple[Any, ...] = tuple(spec)
            if not values:
                raise ReglabError(f"grid {name}: no values; give some of {', '.join(item.choices)}")
        else:
            try:
                lo, hi, n = spec
            except (TypeError, ValueError):
                raise ReglabError(f"grid {name}: give (LO, HI, N); got {spec!r}") from None
            if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
                raise ReglabError(f"grid {name}: N must be a whole number of values >= 1; got {n!r}")
            if lo > hi or (lo == hi and n > 1):
                raise ReglabError(f"grid {name}: empty range {lo:g}:{hi:g} for {n} values; give LO < HI")
            values = tuple(float(v) for v in np.linspace(lo, hi, int(n)))
        for v in values:
            item.parse(v)  # out of the accepted range: refused now, naming the range
        axes.append(Axis(name, values, unit=item.unit))
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EED]))
    for name, spec in random.items():
        item = info(name)
        if item.choices is not None:
            raise ReglabError(f"random {name}: {name} is a choice ({', '.join(item.choices)}); sweep it on a grid")
        try:
            lo, hi = spec
        except (TypeError, ValueError):
            raise ReglabError(f"random {name}: give (LO, HI); got {spec!r}") from None
        if not lo < hi:
            raise ReglabError(f"random {name}: empty range {lo:g}:{hi:g}; give LO < HI")
        for v in (lo, hi):
            item.parse(v)
        assert samples is not None
        axes.append(Axis(name, tuple(float(v) for v in rng.uniform(lo, hi, samples)), "random", item.unit))
    combinations = 1
    for axis in axes:
        if axis.kind == "grid":
            combinations *= len(axis.values)
    if random:
        combinations *= samples or 1
    return axes, combinations


def _members(axes: list[Axis], samples: int | None, seeds: Sequence[int]) -> list[Member]:
    grid_axes = [a for a in axes if a.kind == "grid"]
    random_axes = [a for a in axes if a.kind == "random"]
    out = []
    for point in itertools.product(*(a.values for a in grid_axes)):
        for draw in range(samples or 1) if random_axes else (0,):
            values = dict(zip((a.name for a in grid_axes), point, strict=True))
            values.update({a.name: a.values[draw] for a in random_axes})
            told = {k: v for k, v in values.items() if not k.startswith(PLANT_PREFIX)}
            plant = {k.removeprefix(PLANT_PREFIX): v for k, v in values.items() if k.startswith(PLANT_PREFIX)}
            for s in seeds:
                out.append(Member(overrides=told, plant=plant, seed=s))
    return out


@dataclass
class SweepResult:
    """A sweep's members and their outcomes: one row each (axes, seed, verdict, error, metrics, rows)."""

    lab: str
    scenario: str
    axes: list[Axis]
    rows: list[dict[str, Any]]
    metric_names: list[str]
    spec: list[dict[str, Any]]  #: each spec row: metric, bound, comparison, unit
    seconds: float = 0.0
    executor: str = "local"
    workers: int = 1
    fixed: dict[str, Any] = field(default_factory=dict)

    @property
    def pass_rate(self) -> float:
        return sum(r["passed"] for r in self.rows) / len(self.rows) if self.rows else math.nan

    def columns(self) -> list[str]:
        axes = [a.name for a in self.axes]
        rows = [f"spec.{s['metric']}" for s in self.spec]
        return ["member", *axes, "seed", "passed", "margin", "error", *self.metric_names, *rows]

    def to_arrow(self) -> Any:
        """The results as a ``pyarrow.Table`` (one row per member)."""
        import pyarrow as pa  # type: ignore[import-untyped]

        return pa.table({c: [r.get(c) for r in self.rows] for c in self.columns()})

    def to_pandas(self) -> Any:
        """The results as a ``pandas.DataFrame`` (needs pandas)."""
        return self.to_arrow().to_pandas()

    def write(self, path: str | Path) -> Path:
        """Write the table: ``.parquet`` (pyarrow) or ``.csv``; written beside and moved into place."""
        path = check_results_path(path)
        partial = path.with_name(f"{path.name}.partial-{os.getpid()}")
        try:
            if path.suffix == ".parquet":
                import pyarrow.parquet as pq  # type: ignore[import-untyped]

                pq.write_table(self.to_arrow(), partial)
            else:
                with open(partial, "w", newline="") as f:
                    writer = csv.DictWriter(f, self.columns(), extrasaction="ignore")
                    writer.writeheader()
                    for r in self.rows:
                        writer.writerow({k: ("" if v is None else v) for k, v in r.items()})
            os.replace(partial, path)
        finally:
            if partial.exists():
                partial.unlink()
        return path

    def best(self, n: int = 5) -> list[dict[str, Any]]:
        """The ``n`` members with the largest margin (the worst spec row's, relative to its bound)."""
        judged = [r for r in self.rows if r["error"] is None and not math.isnan(r["margin"])]
        return sorted(judged, key=lambda r: -r["margin"])[:n]

    def spread(self) -> list[dict[str, Any]]:
        """Each spec row over the members: pass fraction, and min, median and max of its metric's finite values.

        A metric can be infinite (a settling time that never came): it fails its row and is left out of
        the min, median and max.
        """
        out = []
        for s in self.spec:
            values = np.array([r.get(s["metric"], math.nan) for r in self.rows if r["error"] is None], dtype=float)
            values = values[np.isfinite(values)]
            passed = [r.get(f"spec.{s['metric']}") for r in self.rows]
            out.append(
                {
                    **s,
                    "passed": sum(bool(p) for p in passed) / len(passed) if passed else math.nan,
                    "min": float(values.min()) if values.size else math.nan,
                    "median": float(np.median(values)) if values.size else math.nan,
                    "max": float(values.max()) if values.size else math.nan,
                }
            )
        return out

    def summary(self) -> str:
        """The sweep in a few lines: members, pass rate, errors, each spec row's spread, the best members."""
        errors = sum(r["error"] is not None for r in self.rows)
        lines = [
            f"{self.lab} / {self.scenario}: {len(self.rows)} members "
            f"({' x '.join(f'{len(a.values)} {a.name}' for a in self.axes) or 'no axes'}; "
            f"{_count(len({r['seed'] for r in self.rows}), 'seed')}) in {self.seconds:.1f} s on {self.workers} "
            f"{self.executor} worker{'s' if self.workers != 1 else ''}",
            f"  passed: {sum(r['passed'] for r in self.rows)}/{len(self.rows)} ({100 * self.pass_rate:.1f} %)"
            + (f"; {errors} stopped by an error" if errors else ""),
        ]
        width = max([len("spec row"), *(len(s["metric"]) for s in self.spec)])
        lines.append(f"  {'spec row':<{width}}   passed      min   median      max  bound")
        for s in self.spread():
            lines.append(
                f"  {s['metric']:<{width}} {100 * s['passed']:6.1f} % {s['min']:8.4g} {s['median']:8.4g} "
                f"{s['max']:8.4g}  {s['comparison']} {s['bound']:g} {s['unit']}".rstrip()
            )
        best = self.best(3)
        if best:
            lines.append("  best members (largest margin to the spec):")
            for r in best:
                where = ", ".join(f"{a.name} = {_text(r[a.name])}" for a in self.axes)
                lines.append(f"    #{r['member']}: {where or 'nominal'}, seed {r['seed']}: margin {r['margin']:.3g}")
        first_error = next((r for r in self.rows if r["error"] is not None), None)
        if first_error is not None:
            lines.append(f"  first error, member #{first_error['member']}: {first_error['error']}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """For ``--json``: the summary's numbers and every row."""
        return {
            "lab": self.lab,
            "scenario": self.scenario,
            "axes": {a.name: list(a.values) for a in self.axes},
            "fixed": self.fixed,
            "members": len(self.rows),
            "pass_rate": self.pass_rate,
            "seconds": self.seconds,
            "executor": self.executor,
            "workers": self.workers,
            "spec": self.spread(),
            "best": self.best(5),
            "rows": self.rows,
        }

    def plot(self, path: str | Path) -> Path:
        """A picture of the sweep (see :func:`reglab.plots.sweep_map.plot_sweep`)."""
        from reglab.plots.sweep_map import plot_sweep

        return plot_sweep(self, path)


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


def _text(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _margin(rows: Sequence[Any]) -> float:
    """The worst spec row's distance to its bound, relative to the bound (negative: failed)."""
    margins = []
    for row in rows:
        value, bound = row.value, row.bound
        if not (isinstance(value, float | int) and math.isfinite(value)):
            return -math.inf
        scale = abs(bound) if bound else 1.0
        margins.append((bound - value) / scale if row.sense == "<=" else (value - bound) / scale)
    return min(margins) if margins else math.nan


def _row(result: MemberResult, axes_of: Mapping[str, Any], offset: int) -> dict[str, Any]:
    row: dict[str, Any] = {"member": result.index + offset, **axes_of, "seed": result.member.seed}
    row["passed"] = bool(result.passed)
    margin = _margin(result.spec) if result.error is None else math.nan
    if margin >= 0 and not result.passed:
        margin = math.nan  # a row failed without its value crossing the bound: a run too short to judge
    row["margin"] = margin
    row["error"] = result.error
    row.update({k: float(v) for k, v in result.metrics.items()})
    for spec_row in result.spec:
        row[f"spec.{spec_row.name}"] = bool(spec_row.passed)
    return row


def _member_axes(member: Member, axes: Sequence[Axis]) -> dict[str, Any]:
    out = {}
    for a in axes:
        source = member.plant if a.plant_only else member.overrides
        out[a.name] = source.get(a.parameter)
    return out


def run_chunk(job: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One chunk of a sweep, in a worker: its members on the engine, their rows (metrics only)."""
    members: list[Member] = job["members"]
    results = run_members(
        job["lab"],
        members,
        scenario=job["scenario"],
        params=job["params"],
        controller=job["controller"],
        duration=job["duration"],
        nthread=job["nthread"],
        chunk=max(1, len(members)),
    )
    return [_row(r, _member_axes(r.member, job["axes"]), job["offset"]) for r in results]


@with_one_blas_thread
def sweep(
    lab: LabLike,
    *,
    scenario: str | None = None,
    params: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    grid: Mapping[str, Any] | None = None,
    random: Mapping[str, tuple[float, float]] | None = None,
    samples: int | None = None,
    seeds: int = 1,
    seed: int = 0,
    controller: str | type | None = None,
    duration: float | None = None,
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    chunk: int = 256,
    confirm: bool = False,
    progress: bool = False,
) -> SweepResult:
    """Run a sweep of ``lab``'s scenario and return its table.

    Parameters
    ----------
    lab : str, Lab subclass or Lab
        The lab, as for :func:`reglab.run`.  An instance stands for its class, parameter set and
        overrides: each member's lab is made from those and the member's values.
    scenario, params, duration, controller
        As for :func:`reglab.run`, the same for every member (a controller as a class or
        ``"FILE.py:CLASS"``, so that each member makes its own).
    overrides : mapping, optional
        Parameters fixed for the whole sweep (``--set``).
    grid : mapping, optional
        ``{NAME: (LO, HI, N)}``: N values from LO to HI, both included (a choice parameter: its values).
        ``plant.NAME`` sets only the true plant.  Grid axes combine into every combination.
    random : mapping, optional
        ``{NAME: (LO, HI)}``: ``samples`` uniform draws (seeded by ``seed``), one value of every random
        axis per draw.
    samples : int, optional
        Number of random draws.
    seeds : int
        Noise seeds per combination: ``seed, seed + 1, ..., seed + seeds - 1``.
    seed : int
        The first noise seed, and the seed of the random draws.
    workers : int
        Processes (``local``) or Ray tasks in flight (``ray``) running chunks of members.
    executor : {"local", "ray"}
        Where the chunks run; ``ray`` needs the ``reglab[ray]`` extra.
    address : str, optional
        A Ray cluster's address (``ray``); a local Ray is started when omitted.
    chunk : int
        Members per chunk (one lock-step batch each).
    confirm : bool
        Required for more than :data:`CONFIRM_ABOVE` members.
    progress : bool
        A progress bar on stderr.

    Returns
    -------
    SweepResult
    """
    from reglab.model.registry import lab_recipe

    if getattr(multiprocessing.current_process(), "_inheriting", False):
        # This process is a worker importing the user's script (a spawned worker imports __main__ first),
        # and the script sweeps at import: the sweep would start again in every worker, and their workers.
        raise SystemExit(f"reglab: a sweep worker imported a script that sweeps at import; {MAIN_GUARD}")
    if executor not in EXECUTORS:
        raise ReglabError(f"executor {executor!r} is not known; use one of {', '.join(EXECUTORS)}")
    for name, value, low in (("seeds", seeds, 1), ("workers", workers, 1), ("chunk", chunk, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ReglabError(f"{name} must be a whole number >= {low}; got {value!r}")
    seed = check_seed(seed)
    if address is not None and executor != "ray":
        raise ReglabError("address is a Ray cluster's: give it with executor 'ray'")
    recipe = lab_recipe(lab, params, overrides)
    params = recipe.parameter_set
    # Workers (processes, Ray) make the lab from text they can import; in this process, the class itself.
    sent = recipe.cls if workers == 1 and executor == "local" else recipe.portable("a sweep")
    base = recipe.cls(params, recipe.overrides)
    scen = base.scenario(scenario)
    axes, combinations = _axes(base, grid, random, samples, seed)
    fixed = dict(recipe.overrides)
    for a in axes:
        if a.parameter in fixed and not a.plant_only:
            raise ReglabError(f"parameter {a.parameter} is both fixed (--set) and swept; give it one way")
    total = combinations * seeds
    if total > CONFIRM_ABOVE and not confirm:
        raise ReglabError(
            f"this sweep has {total:,} members (more than {CONFIRM_ABOVE:,}); check the grid, or confirm with --yes"
        )
    members = _members(axes, samples, range(seed, seed + seeds))
    members = [Member({**fixed, **m.overrides}, m.plant, m.initial, m.seed) for m in members]
    chunks = [members[i : i + chunk] for i in range(0, len(members), chunk)]
    # One worker's chunks must not outnumber the others' for long: split so every worker has work.
    if len(chunks) < workers and len(members) >= workers:
        size = math.ceil(len(members) / workers)
        chunks = [members[i : i + size] for i in range(0, len(members), size)]
    jobs = []
    offset = 0
    for part in chunks:
        jobs.append(
            {
                "lab": sent,
                "scenario": scen.name,
                "params": params,
                "controller": controller,
                "duration": duration,
                "nthread": 0 if workers == 1 else 1,
                "members": part,
                "axes": axes,
                "offset": offset,
            }
        )
        offset += len(part)
    bar = MemberProgress("sweep", len(members), progress)
    start = _time.perf_counter()
    rows: list[dict[str, Any]] = []
    if executor == "ray":
        from reglab.sweeps.ray_executor import run_jobs

        for part_rows in run_jobs(jobs, workers=workers, address=address):
            rows.extend(part_rows)
            bar.update(len(part_rows))
    elif workers == 1:
        for job in jobs:
            part_rows = run_chunk(job)
            rows.extend(part_rows)
            bar.update(len(part_rows))
    else:
        from concurrent.futures.process import BrokenProcessPool

        try:
            with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
                for part_rows in pool.map(run_chunk, jobs):
                    rows.extend(part_rows)
                    bar.update(len(part_rows))
        except BrokenProcessPool:
            raise ReglabError(
                "a sweep worker process ended before its members were done (killed, out of memory, or a "
                f"script that sweeps at import: {MAIN_GUARD}); nothing of this sweep was kept"
            ) from None
    rows.sort(key=lambda r: r["member"])
    definitions = {m.name: m for m in scen.metric_definitions(base)}
    spec = [
        {
            "metric": r.metric,
            "bound": r.bound,
            "comparison": r.sense,
            "unit": definitions[r.metric].unit if r.metric in definitions else "",
        }
        for r in scen.spec.requirements
    ]
    return SweepResult(
        lab=base.name,
        scenario=scen.name,
        axes=axes,
        rows=rows,
        metric_names=[m.name for m in scen.metric_definitions(base)],
        spec=spec,
        seconds=_time.perf_counter() - start,
        executor=executor,
        workers=workers,
        fixed=fixed,
    )
