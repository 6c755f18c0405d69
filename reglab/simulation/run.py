"""Running a lab: a controller in closed loop with the plant, sample by sample.

The controller runs at its own sample time ``Ts``, a whole number ``k`` of physics steps; its input
is held for those ``k`` steps (zero-order hold), which MuJoCo takes in one ``mj_step(m, d, k)`` call.
Measurement noise comes from the run's :class:`reglab.Episode` (a ``numpy.random.default_rng(seed)``
stream; MuJoCo 4's sensor ``noise`` attribute is inert), so a seed fixes a run bit for bit.

A run that diverges -- MuJoCo giving up on a step (NaN, Inf or a huge acceleration), a state
outside its valid range, a controller returning NaN or something that is not its inputs, or raising
-- stops with an error naming the time and the signal; the rows recorded until then are kept (on
``error.trajectory``, and in the recording, which is flushed and closed).

The pieces, in the order a run uses them: :func:`reglab.simulation.connection.make_controller` and
:func:`reglab.simulation.connection.connect` (once), :class:`reglab.Episode` (the run's noise and schedule),
:class:`reglab.simulation.loop.ClosedLoop` (the loop), then the scenario's metrics and spec (:func:`run`).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from reglab.controllers.base import as_jsonable
from reglab.errors import ReglabError
from reglab.model.lab import Lab, SharedPieces
from reglab.model.registry import LabLike, as_lab, check_overrides, lab_class
from reglab.model.scenario import Episode, Scenario
from reglab.model.spec import SpecRow, json_number
from reglab.simulation.connection import Connection, connect, design_report, make_controller
from reglab.simulation.loop import FLUSH_EVERY
from reglab.simulation.trajectory import Trajectory
from reglab.threads import with_one_blas_thread
from reglab.validation import number
from reglab.validation import seed as check_seed

if TYPE_CHECKING:
    from reglab.recording.recorder import Recorder

__all__ = ["FLUSH_EVERY", "RunResult", "check_duration", "layout", "run", "simulate", "true_plant"]


def check_duration(lab: Lab, duration: Any, sample_time: float | None = None) -> float:
    """``duration`` (s) as a number the lab accepts, and not more control samples than it allows."""
    value = number(duration, "duration", low=0.0, low_open=True, high=lab.max_duration, unit="s")
    if sample_time is not None and value / sample_time > lab.max_samples:
        raise ReglabError(
            f"duration {duration} s is {value / sample_time:.3g} control samples; "
            f"at most {lab.max_samples} are accepted"
        )
    return value


#: The most memory one run's samples may take, in bytes.  reglab keeps every sample (the metrics and the
#: recording read them), so a run that would need more is refused before it starts, with the longest
#: duration that fits, rather than allocating gigabytes and swapping the machine.
RUN_MEMORY_BUDGET = 1 << 30


def check_memory(lab: Lab, connection: Connection, duration: float) -> None:
    """A ReglabError when ``duration`` s of ``lab`` run by ``connection`` would take more than the budget."""
    n = math.floor(duration / connection.sample_time + 1e-9) + 1
    columns = sum(len(names) for names, _ in layout(lab, connection).values())
    # Trajectory columns, the episode's noise and references, the time column and its Python list.
    per_sample = 8 * (columns + len(lab.outputs) + len(lab.references) + 2) + 32
    if n * per_sample > RUN_MEMORY_BUDGET:
        longest = (RUN_MEMORY_BUDGET // per_sample - 1) * connection.sample_time
        raise ReglabError(
            f"duration {duration:g} s is {n:,} control samples of {per_sample} bytes, about "
            f"{n * per_sample / 2**30:.1f} GiB, over reglab's {RUN_MEMORY_BUDGET / 2**30:g} GiB for one run; "
            f"use a duration up to {longest:,.0f} s (or a longer control period)"
        )


def layout(lab: Lab, connection: Connection) -> dict[str, tuple[list[str], list[str]]]:
    """The trajectory's column groups for ``lab`` run by the connected controller: ``{group: (names, units)}``."""
    out = {
        "state": (lab.states.names, lab.states.units),
        "reference": (lab.references.names, lab.references.units),
        "input": (lab.inputs.names, lab.inputs.units),
        "output": (lab.outputs.names, lab.outputs.units),
    }
    if getattr(connection.controller, "state_estimate", None) is not None:
        out["estimate"] = out["state"]
    if len(lab.derived):
        out["derived"] = (lab.derived.names, lab.derived.units)
    names = connection.signal_names()
    if names:
        units = getattr(connection.controller, "signal_units", {}) or {}
        out["signal"] = (names, [str(units.get(n, "")) for n in names])
    return out


def simulate(
    lab: Lab,
    scenario: Scenario,
    controller: Any,
    *,
    seed: int = 0,
    duration: float | None = None,
    recorder: Recorder | None = None,
    progress: bool = False,
    flush_every: int = FLUSH_EVERY,
) -> Trajectory:
    """Run ``controller`` (an instance) on ``lab`` through ``scenario`` and return the trajectory.

    ``recorder`` (a :class:`reglab.recording.recorder.Recorder`) receives the rows in blocks of about
    ``flush_every`` as they are finished, so a killed run leaves a readable file.  Raises
    DivergenceError or ControllerError with the rows recorded so far.  :func:`run` does this and
    evaluates the spec.
    """
    connection, episode = _connected(lab, controller, scenario, check_seed(seed), duration, own=False)
    setup = RunSetup(lab, lab, scenario, controller, connection, episode, {})
    return _simulate(setup, recorder, progress, flush_every)


def _simulate(setup: RunSetup, recorder: Recorder | None, progress: bool, flush_every: int) -> Trajectory:
    """One run through the closed loop (the engine with one member): its trajectory, or its error raised."""
    from reglab.simulation.engine import simulate_setups

    (member,) = simulate_setups([setup], recorders=[recorder], progress=progress, flush_every=flush_every)
    if member.error is not None:
        raise member.error
    assert member.trajectory is not None
    return member.trajectory


@dataclass
class RunResult:
    """Everything about one run: its set-up, trajectory, metrics, spec verdict and report."""

    lab: str
    scenario: str
    parameter_set: str
    params: dict[str, Any]
    seed: int
    duration: float
    sample_time: float
    controller: str
    trajectory: Trajectory
    metrics: dict[str, float]
    spec: list[SpecRow]
    design: dict[str, Any] = field(default_factory=dict)
    report: dict[str, Any] = field(default_factory=dict)
    recording: str | None = None
    #: The true plant's parameters where they differ from ``params`` (what the controller was told).
    plant: dict[str, Any] = field(default_factory=dict)
    #: Initial states given instead of the scenario's.
    initial: dict[str, float] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(row.passed for row in self.spec)

    def table(self) -> str:
        """The spec as a text table."""
        head = (
            f"{self.lab} / {self.scenario}  (parameters: {self.parameter_set}, seed {self.seed}, "
            f"controller {self.controller}, Ts = {self.sample_time:g} s)"
        )
        rows = [
            (
                row.name,
                f"{row.value:.5g} {row.unit}".rstrip() if not math.isnan(row.value) else "n/a",
                f"{row.sense} {row.bound:g} {row.unit}".rstrip(),
                "pass" if row.passed else "FAIL",
                row.note or row.description,
            )
            for row in self.spec
        ]
        rows.append(("spec", "", "", "PASS" if self.passed else "FAIL", ""))
        header = ("metric", "value", "bound", "", "")
        width = [max(len(r[i]) for r in [header, *rows]) for i in range(4)]
        lines = [head] + [
            f"  {a:<{width[0]}}  {b:>{width[1]}}  {c:<{width[2]}}  {d:<{width[3]}}  {e}".rstrip()
            for a, b, c, d, e in [header, *rows]
        ]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object ``reglab run --json`` prints."""
        return {
            "lab": self.lab,
            "scenario": self.scenario,
            "parameter_set": self.parameter_set,
            "params": self.params,
            "plant": self.plant,
            "initial": self.initial,
            "seed": self.seed,
            "duration": self.duration,
            "sample_time": self.sample_time,
            "controller": self.controller,
            "metrics": {k: json_number(v) for k, v in self.metrics.items()},
            "spec": [row.to_dict() for row in self.spec],
            "passed": self.passed,
            "design": as_jsonable(self.design),
            "report": as_jsonable(self.report),
            "recording": self.recording,
        }


def true_plant(nominal: Lab, plant: Mapping[str, Any], made: Callable[..., Lab] | None = None) -> Lab:
    """A copy of ``nominal`` whose plant parameters ``plant`` differ: the rig as it really is.

    ``made(cls, parameter_set, values)`` makes it (a sweep's set-up shares the pieces it can).
    """
    declared = nominal.parameter_type.declaration()
    for name in plant:
        if name not in declared:
            raise ReglabError(f"unknown parameter {name!r} for lab {nominal.name}; use one of {', '.join(declared)}")
        if declared[name].group != "plant":
            plant_names = [n for n, i in declared.items() if i.group == "plant"]
            raise ReglabError(
                f"parameter {name} is a {declared[name].group} parameter: only the plant's can differ from what "
                f"the controller is told; use one of {', '.join(plant_names)}"
            )
    values = {**nominal.params.as_dict(), **plant}
    if made is None:
        return type(nominal)(nominal.parameter_set, values)
    return made(type(nominal), nominal.parameter_set, values)


@dataclass
class RunSetup:
    """One run, made and checked before anything is simulated: what :func:`prepare` returns."""

    nominal: Lab  #: the lab as the controller is told it
    lab: Lab  #: the lab as simulated (the true plant)
    scenario: Scenario
    controller: Any
    connection: Connection
    episode: Episode
    initial: dict[str, float]

    def judge(self, traj: Trajectory) -> tuple[dict[str, float], list[SpecRow]]:
        """The scenario's metrics of ``traj`` and its spec's rows (a run cut short is not judged)."""
        lab, scen, episode = self.lab, self.scenario, self.episode
        metrics = scen.metrics(lab, traj, episode)
        definitions = scen.metric_definitions(lab)
        missing = {m.name for m in definitions} ^ set(metrics)
        if missing:
            raise RuntimeError(
                f"lab {lab.name}, scenario {scen.name}: the metrics computed and declared differ in "
                f"{', '.join(sorted(missing))}"
            )
        rows = scen.spec.evaluate(metrics, definitions, set(traj.keys()))
        dur = episode.duration
        if dur < scen.duration * (1 - 1e-9):
            # The spec judges the whole scenario: a run cut short measures something else, and must not pass.
            note = f"not judged: the run stopped at {dur:g} s, before the scenario's end at {scen.duration:g} s"
            rows = [dataclasses.replace(row, passed=False, note=note) for row in rows]
        return metrics, rows


class SetupCache:
    """What many runs of one lab share, made once: the sweeps' and checks' set-up.

    A lab's plant model is shared by the labs whose plant and numerics parameters (and those it names
    in ``also_reads``) are equal, its scenarios by those whose plant, numerics and scenario parameters
    are: what the parameters' groups declare each piece reads (:meth:`Lab.plant_key`,
    :meth:`Lab.scenarios_key`).  A lab is kept by its parameter set and values, the true plant by those
    and its own values, and a lab's own controller by its nominal lab and the initial states; each run
    gets a deep copy of the cached controller (fresh, as if just designed: it is reset before the run).
    A controller of the user's (a class or ``FILE:CLASS``) is made anew for every run: its constructor
    is theirs.
    """

    def __init__(self) -> None:
        self._store: dict[Any, Any] = {}
        self.hits = self.misses = 0

    def lab(self, cls: type[Lab], parameter_set: str | None, overrides: Mapping[str, Any] | None) -> Lab:
        """``cls(parameter_set, overrides)``, its plant model and scenarios shared with the labs made before."""
        probe = cls.resolve(parameter_set, overrides)
        plant_key, scenarios_key = cls.plant_key_of(probe), cls.scenarios_key_of(probe)
        shared = SharedPieces(self._store.get(plant_key), self._store.get(scenarios_key), resolved=probe)
        made = cls(parameter_set, overrides, shared=shared)
        self._store.setdefault(plant_key, made.plant)
        self._store.setdefault(scenarios_key, made.scenarios_made)
        return made

    def get(self, key: Any, make: Callable[[], Any]) -> Any:
        try:
            value = self._store[key]
        except KeyError:
            self.misses += 1
            value = self._store[key] = make()
        else:
            self.hits += 1
        return value


def _frozen(values: Mapping[str, Any] | None) -> tuple[tuple[str, str], ...]:
    return tuple(sorted((str(k), repr(v)) for k, v in (values or {}).items()))


def prepare(
    lab: LabLike,
    scenario: str | None = None,
    params: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    seed: int = 0,
    duration: float | None = None,
    controller: Any = None,
    plant: Mapping[str, Any] | None = None,
    initial: Mapping[str, float] | None = None,
    cache: SetupCache | None = None,
) -> RunSetup:
    """Everything :func:`run` makes and checks before it simulates (its arguments, its errors).

    With a ``cache`` (and a lab given by name or class), labs and the lab's own controllers are reused
    across calls (:class:`SetupCache`).
    """
    if cache is None or isinstance(lab, Lab):
        nominal = as_lab(lab, params, overrides)
        key = None
    else:
        check_overrides(overrides)
        cls = lab_class(lab)
        key = (cls, params, _frozen(overrides))
        nominal = cache.get(("lab", key), lambda: cache.lab(cls, params, overrides))

    def kept(what: tuple[Any, ...], make: Callable[[], Any]) -> Any:
        """``make()``, or with a cache its result for ``what`` of this lab and these parameters."""
        return make() if cache is None or key is None else cache.get((*what, key), make)

    def made(cls: type[Lab], parameter_set: str | None, values: Mapping[str, Any] | None) -> Lab:
        return cls(parameter_set, values) if cache is None else cache.lab(cls, parameter_set, values)

    seed = check_seed(seed)
    scen = nominal.scenario(scenario)
    for what, given in (("plant", plant), ("initial", initial)):
        if given is not None and not isinstance(given, Mapping):
            raise ReglabError(f"{what} must be a mapping of names to values; got {type(given).__name__}")
    if initial:
        for name in initial:
            if name not in nominal.states:
                states = ", ".join(nominal.states.names)
                raise ReglabError(f"unknown state {name!r} for an initial value; the states are {states}")
        initial = {name: number(value, f"initial {name}") for name, value in initial.items()}
        scen = dataclasses.replace(scen, initial_state={**scen.initial_state, **initial})
    lab_obj = kept(("plant", _frozen(plant)), lambda: true_plant(nominal, plant, made)) if plant else nominal
    if controller is None and key is not None:
        prototype = kept(("controller", scenario, _frozen(initial)), lambda: make_controller(nominal, None, scen))
        # The labs are shared, not copied: a controller made from one may keep a reference to it.
        keep = (nominal, lab_obj, nominal.plant, lab_obj.plant, nominal.task, lab_obj.task)
        ctrl = copy.deepcopy(prototype, {id(o): o for o in keep})
    else:
        ctrl = make_controller(nominal, controller, scen)
    connection, episode = _connected(lab_obj, ctrl, scen, seed, duration, own=controller is None)
    return RunSetup(nominal, lab_obj, scen, ctrl, connection, episode, dict(initial or {}))


def _connected(
    lab: Lab, controller: Any, scenario: Scenario, seed: int, duration: float | None, *, own: bool
) -> tuple[Connection, Episode]:
    """The controller connected to the lab, and the episode: its duration and memory checked."""
    connection = connect(lab, controller, scenario, own=own)
    dur = check_duration(lab, scenario.duration if duration is None else duration, connection.sample_time)
    check_memory(lab, connection, dur)
    return connection, Episode(lab, scenario, seed=seed, sample_time=connection.sample_time, duration=dur)


@with_one_blas_thread
def run(
    lab: LabLike,
    scenario: str | None = None,
    *,
    params: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    seed: int = 0,
    duration: float | None = None,
    controller: Any = None,
    out: str | Path | None = None,
    progress: bool = False,
    plant: Mapping[str, Any] | None = None,
    initial: Mapping[str, float] | None = None,
    viewer: str | None = None,
) -> RunResult:
    """Run a lab's scenario in closed loop and check its spec.

    Parameters
    ----------
    lab : str, Lab subclass or Lab
        A registered lab's name (``"pendulum"``), ``"FILE.py:CLASS"``, a Lab subclass, or an instance
        (then ``params`` and ``overrides`` must be omitted).
    scenario : str, optional
        Scenario name; the lab's default when omitted.
    params : str, optional
        Parameter set name; the lab's default when omitted.
    overrides : mapping, optional
        Individual parameter values, checked against their accepted ranges.
    seed : int
        Seed of the measurement noise (and anything else random).
    duration : float, optional
        Seconds to simulate; the scenario's duration when omitted.
    controller : None, str, class or object
        None for the scenario's own controller; ``"file.py:Class"`` or ``"module:Class"``; a class
        (made from the lab, see :func:`reglab.simulation.connection.make_controller`); or an instance with
        ``step(t, y, r)``.
    out : path, optional
        Write a rerun recording (``.rrd``) there.
    progress : bool
        Print progress to stderr on long runs.
    plant : mapping, optional
        The true plant, where it differs from what the controller is told: plant parameters (their
        group is ``plant``) the run's physics uses, while the controller is made from, and reads, the
        nominal parameters (``params`` and ``overrides``), as on a real rig.
    initial : mapping, optional
        Initial states (by name) instead of the scenario's.
    viewer : str, optional
        A rerun viewer's gRPC URL (:func:`reglab.recording.live.viewer_address`) that is streamed the run live,
        as it is simulated, besides the recording ``out`` (when given).

    Returns
    -------
    RunResult
    """
    if out is not None and not isinstance(out, str | os.PathLike):
        raise ReglabError(f"out must be a path (str or pathlib.Path) ending in .rrd; got {type(out).__name__}")
    setup = prepare(lab, scenario, params, overrides, seed, duration, controller, plant, initial)
    nominal, lab_obj, scen, connection, episode = (
        setup.nominal,
        setup.lab,
        setup.scenario,
        setup.connection,
        setup.episode,
    )
    seed = check_seed(seed)
    recorder = None
    if out is not None or viewer is not None:
        from reglab.recording.recorder import Recorder

        recorder = Recorder(out, lab_obj, scen, layout(lab_obj, connection), seed=seed, viewer=viewer)
    try:
        traj = _simulate(setup, recorder, progress, FLUSH_EVERY)
        metrics, rows = setup.judge(traj)
        if recorder is not None:
            recorder.finish(traj, rows, episode)
    finally:
        if recorder is not None:
            recorder.close()  # a no-op after finish; after an error, the samples still reach their file

    return RunResult(
        lab=lab_obj.name,
        scenario=scen.name,
        parameter_set=nominal.parameter_set,
        params=nominal.params.as_dict(),
        plant={k: getattr(lab_obj.params, k) for k in plant or {}},
        initial=setup.initial,
        seed=seed,
        duration=episode.duration,
        sample_time=connection.sample_time,
        controller=connection.name,
        trajectory=traj,
        metrics=metrics,
        spec=rows,
        design=design_report(setup.controller),
        report=dict(episode.report),
        recording=str(out) if out is not None else None,
    )
