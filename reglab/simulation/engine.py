"""Runs of a lab, one or many, made and handed to the closed loop: the engine behind run, check and sweeps.

A sweep runs hundreds of *members*: the same lab and scenario with other parameter values, true
plants, initial states or noise seeds.  :func:`simulate_setups` groups the members' set-ups by what
lock-step needs in common (the control period, the physics steps per sample, the number of samples,
the model's sizes, how outputs are read and inputs written, the trajectory's layout) and runs each
group, in chunks, as one :class:`reglab.simulation.loop.ClosedLoop`: the physics of all its members
stepped together (:mod:`reglab.simulation.plants`), their controllers as one law when they offer it
and else one by one.  A single run (:func:`reglab.run`) is the same with one member.

So each member is *the* single run with the same settings: its noise stream, its trajectory, its
metrics and its spec verdict are bit for bit those of ``reglab.run(lab, scenario, overrides=...,
plant=..., initial=..., seed=...)`` (``tests/test_engine.py`` checks random members of every MuJoCo
lab).  A member that diverges or whose controller fails is flagged with its error (the single run's
message); the others go on.
"""

from __future__ import annotations

import math
import sys
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from reglab.errors import ControllerError, DivergenceError, ReglabError
from reglab.model.lab import Lab
from reglab.model.registry import LabLike, lab_recipe
from reglab.model.spec import SpecRow
from reglab.simulation.loop import FLUSH_EVERY, ClosedLoop, ControllerSide, EachMember, MemberRun, OneLaw
from reglab.simulation.memo import design_memo
from reglab.simulation.plants import LtiPlants, OutputMap, Plants, mujoco_plants, read_from_state
from reglab.simulation.run import RunSetup, SetupCache, layout, prepare
from reglab.simulation.trajectory import Trajectory
from reglab.threads import with_one_blas_thread

if TYPE_CHECKING:
    from reglab.recording.recorder import Recorder

__all__ = ["Member", "MemberProgress", "MemberResult", "run_members", "simulate_setups"]

_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION


@dataclass(frozen=True)
class Member:
    """One member of a sweep: what differs from the lab's defaults in this run.

    Attributes
    ----------
    overrides : mapping
        Parameter values, as ``reglab.run(overrides=...)`` (the controller is told them).
    plant : mapping
        The true plant's parameters where they differ (``reglab.run(plant=...)``).
    initial : mapping
        Initial states by name (``reglab.run(initial=...)``).
    seed : int
        The run's seed (measurement noise and anything else random).
    """

    overrides: Mapping[str, Any] = field(default_factory=dict)
    plant: Mapping[str, Any] = field(default_factory=dict)
    initial: Mapping[str, float] = field(default_factory=dict)
    seed: int = 0


@dataclass
class MemberResult:
    """One member's outcome: the metrics and spec rows of its run, or the error that stopped it.

    ``passed`` is False for a member with an error; ``metrics`` and ``spec`` are then empty.
    ``trajectory`` is kept only when :func:`run_members` is asked to (``keep_trajectories``).
    """

    index: int
    member: Member
    metrics: dict[str, float]
    spec: list[SpecRow]
    passed: bool
    error: str | None = None
    error_type: str | None = None
    trajectory: Trajectory | None = None
    report: dict[str, Any] = field(default_factory=dict)  #: what the scenario reports beside its metrics
    controller: str = ""  #: the controller's name, as a single run reports it


class MemberProgress:
    """Members done so far: a bar on stderr (a terminal), a line every few seconds otherwise."""

    def __init__(self, label: str, total: int, enabled: bool):
        self.label, self.total, self.enabled, self.done = label, total, enabled, 0
        self.start = self.last = _time.perf_counter()
        self.tty = sys.stderr.isatty()

    def update(self, count: int) -> None:
        self.done += count
        now = _time.perf_counter()
        if not self.enabled or (now - self.last < (0.2 if self.tty else 5.0) and self.done < self.total):
            return
        self.last = now
        rate = self.done / max(now - self.start, 1e-9)
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        text = (
            f"reglab: {self.label} [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} members, "
            f"{rate:.1f}/s, {left:.0f} s left"
        )
        end = "\r" if self.tty and self.done < self.total else "\n"
        print(text, end=end, file=sys.stderr, flush=True)


def _failed(index: int, member: Member, exc: BaseException) -> MemberResult:
    return MemberResult(index, member, {}, [], False, str(exc), type(exc).__name__)


def _judged(index: int, member: Member, setup: RunSetup, traj: Trajectory, keep: bool) -> MemberResult:
    metrics, rows = setup.judge(traj)
    passed = all(r.passed for r in rows)
    report = dict(setup.episode.report)
    return MemberResult(
        index,
        member,
        metrics,
        rows,
        passed,
        trajectory=traj if keep else None,
        report=report,
        controller=setup.connection.name,
    )


def output_map(lab: Lab) -> OutputMap:
    """Where the lab's outputs are read: sensors that copy a state entry read from the state."""
    if lab.model is None:
        return lab.plant.output_map()
    return read_from_state(lab.model, lab.plant.output_map())


def _group_key(setup: RunSetup) -> tuple[Any, ...]:
    """What the members of one loop must have in common."""
    lab, connection, episode = setup.lab, setup.connection, setup.episode
    m = lab.model
    if m is None:
        sizes: tuple[Any, ...] = ("lti", len(lab.states), len(lab.inputs), len(lab.outputs), lab.plant.plant_timestep())
    else:
        sizes = (m.nq, m.nv, m.na, m.nu, m.nsensordata, mujoco.mj_stateSize(m, _INTEGRATION))
    index = lab.plant.input_order() if m is not None else None

    def ints(a: np.ndarray | None) -> tuple[int, ...] | None:
        return None if a is None else tuple(int(v) for v in a)

    layout_key = tuple((g, tuple(n), tuple(u)) for g, (n, u) in layout(lab, connection).items())
    return (
        connection.sample_time,
        connection.nstep,
        episode.n_samples,
        sizes,
        output_map(lab).key(),
        ints(index),
        layout_key,
        ints(connection.output_index),
        ints(connection.reference_index),
        ints(connection.input_index),
        connection.n_returned,
        lab.plant.input_offsets is None,
    )


def _controller_side(setups: Sequence[RunSetup]) -> ControllerSide:
    """One law stepping every member's controller when the controllers offer it (reglab's own, written over
    the member axis: :class:`reglab.controllers.MemberLaw`), else each member's own object."""
    controllers = [s.controller for s in setups]
    kind = type(controllers[0])
    stack = getattr(kind, "stack", None)
    if callable(stack) and all(type(c) is kind for c in controllers):
        law = stack(controllers)
        if law is not None:
            return OneLaw(law, controllers)
    return EachMember(controllers)


def simulate_setups(
    setups: Sequence[RunSetup],
    *,
    recorders: Sequence[Recorder | None] | None = None,
    nthread: int = 0,
    chunk: int = 256,
    progress: bool = False,
    on_done: Callable[[int], None] | None = None,
    flush_every: int = FLUSH_EVERY,
) -> list[MemberRun]:
    """Simulate each set-up (grouped into lock-step loops); its run, in order, with its error if it stopped."""
    out: list[MemberRun | None] = [None] * len(setups)
    groups: dict[tuple[Any, ...], list[int]] = {}
    for index, setup in enumerate(setups):
        groups.setdefault(_group_key(setup), []).append(index)
    for indices in groups.values():
        for start in range(0, len(indices), chunk):
            part = indices[start : start + chunk]
            runs = [
                MemberRun(
                    setups[k].lab,
                    setups[k].connection,
                    setups[k].episode,
                    recorder=None if recorders is None else recorders[k],
                )
                for k in part
            ]
            first = setups[part[0]].lab
            outputs = output_map(first)
            plants: Plants
            if first.model is None:
                systems = [setups[k].lab.plant.system for k in part]  # type: ignore[attr-defined]
                plants = LtiPlants(systems, first.plant.plant_timestep(), first.inputs.names, first.input_limits)
            else:
                models = [setups[k].lab.plant.mujoco_model() for k in part]
                plants = mujoco_plants(models, outputs, ctrl_index=first.plant.input_order(), nthread=nthread)
            side = _controller_side([setups[k] for k in part])
            loop = ClosedLoop(runs, plants, side, outputs, progress=progress, flush_every=flush_every)
            for k, run in zip(part, loop.run(), strict=True):
                out[k] = run
            if on_done is not None:
                on_done(len(part))
    return [run for run in out if run is not None]


@with_one_blas_thread
def run_members(
    lab: LabLike,
    members: Sequence[Member],
    *,
    scenario: str | None = None,
    params: str | None = None,
    controller: Any = None,
    duration: float | None = None,
    nthread: int = 0,
    chunk: int = 256,
    keep_trajectories: bool = False,
    progress: bool = False,
) -> list[MemberResult]:
    """Run every member of a sweep of ``lab`` in lock-step batches; one result per member, in order.

    Parameters
    ----------
    lab : str, Lab subclass or Lab
        The lab (as for :func:`reglab.run`); an instance stands for its class, parameter set and
        overrides, from which each member's lab is made with the member's own values.
    members : sequence of Member
        What each run sets (parameters, true plant, initial states, seed).
    scenario, params, duration
        As for :func:`reglab.run`, the same for every member.
    controller : None, str or class
        As for :func:`reglab.run`, but not an instance: each member gets its own, made from its
        nominal lab (a controller keeps state between samples).
    nthread : int
        Threads stepping the physics (0: one per CPU).
    chunk : int
        Members per batch: more amortizes the per-sample Python work better, fewer bounds memory.
    keep_trajectories : bool
        Keep each member's trajectory in its result (memory grows with members x samples).
    progress : bool
        Show the members done on stderr (:class:`MemberProgress`).

    Returns
    -------
    list of MemberResult
        Members whose setup is refused (a parameter out of its range, a design that fails) have
        ``error`` set, as do members that diverge or whose controller fails.
    """
    recipe = lab_recipe(lab, params, None)
    if controller is not None and not isinstance(controller, str | type):
        raise ReglabError(
            "controller must be None, 'file.py:Class', 'module:Class' or a class, so that each member gets its "
            f"own; got an instance of {type(controller).__name__}"
        )
    for name, value in (("nthread", nthread), ("chunk", chunk)):
        if isinstance(value, bool) or not isinstance(value, int) or value < (0 if name == "nthread" else 1):
            raise ReglabError(f"{name} must be an integer >= {0 if name == 'nthread' else 1}; got {value!r}")
    members = list(members)
    for m in members:
        if not isinstance(m, Member):
            raise ReglabError(f"members must be reglab.simulation.engine.Member objects; got {type(m).__name__}")
    with design_memo():
        return _run_members(
            recipe.cls,
            recipe.overrides,
            members,
            scenario,
            recipe.parameter_set,
            controller,
            duration,
            nthread,
            chunk,
            keep_trajectories,
            progress,
        )


def _run_members(
    lab: type[Lab],
    base: Mapping[str, Any],
    members: list[Member],
    scenario: str | None,
    params: str | None,
    controller: Any,
    duration: float | None,
    nthread: int,
    chunk: int,
    keep_trajectories: bool,
    progress: bool,
) -> list[MemberResult]:
    results: list[MemberResult | None] = [None] * len(members)
    meter = MemberProgress(f"{lab.name} members", len(members), progress)
    prepared: list[tuple[int, RunSetup]] = []
    cache = SetupCache()
    for index, member in enumerate(members):
        try:
            setup = prepare(
                lab,
                scenario,
                params,
                {**base, **member.overrides},
                member.seed,
                duration,
                controller,
                dict(member.plant) or None,
                dict(member.initial) or None,
                cache,
            )
        except ReglabError as exc:
            results[index] = _failed(index, member, exc)
            meter.update(1)
            continue
        prepared.append((index, setup))
    runs = simulate_setups([s for _, s in prepared], nthread=nthread, chunk=chunk, on_done=meter.update)
    for (index, setup), run in zip(prepared, runs, strict=True):
        member = members[index]
        if run.error is not None:
            results[index] = _failed(index, member, run.error)
            continue
        assert run.trajectory is not None
        try:
            results[index] = _judged(index, member, setup, run.trajectory, keep_trajectories)
        except (ControllerError, DivergenceError) as exc:
            results[index] = _failed(index, member, exc)
    out = [r for r in results if r is not None]
    if len(out) != len(members):
        raise RuntimeError("run_members: a member has no result")
    return out
