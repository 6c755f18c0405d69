"""Many closed-loop runs of one lab and scenario in lock-step: the engine behind sweeps.

A sweep runs hundreds of *members*: the same lab and scenario with other
parameter values, true plants, initial states or noise seeds.  Run one by one
(:func:`reglab.run` in a loop), each member pays its own physics calls and
Python loop.  :func:`run_members` instead steps all members' physics together
on :class:`mujoco.batch.Batch` (C threads, the GIL released; each member keeps
its own MjData, warmstart and plugin config), and between steps runs each
member's controller, sample by sample, as a single run does.

Each member is *the* single run with the same settings: its noise stream, its
trajectory, its metrics and its spec verdict are bit for bit those of
``reglab.run(lab, scenario, overrides=..., plant=..., initial=..., seed=...)``
(``tests/test_engine.py`` checks random members of every MuJoCo lab).  That
holds because a member is made by the same code (:func:`reglab.runner.prepare`)
and sampled by the same code (``_ClosedLoop.control``), and because a batch
step is ``mj_step`` ``nstep`` times then ``mj_forward``, exactly what a single
run's plant does.  A member that diverges or whose controller fails is flagged
with its error (the single run's message); the others go on.

Members are grouped by what lock-step needs in common (the control period, the
physics steps per sample, the number of samples and the model's sizes); each
group is one batch.  Labs without a MuJoCo model (``feedforward``) run member
by member.
"""

from __future__ import annotations

import math
import sys
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import mujoco.batch
import numpy as np

from reglab.errors import ControllerError, DivergenceError, ReglabError
from reglab.lab import Lab
from reglab.plant import _BAD_STATE_WARNINGS, MujocoPlant, PlantError
from reglab.runner import FLUSH_EVERY, RunSetup, SetupCache, _ClosedLoop, prepare
from reglab.spec import SpecRow
from reglab.threads import with_one_blas_thread
from reglab.trajectory import Trajectory

__all__ = ["Member", "MemberResult", "run_members"]

_INTEGRATION = mujoco.mjtState.mjSTATE_INTEGRATION
_ACC = mujoco.mjtStage.mjSTAGE_ACC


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


class _MemberPlant(MujocoPlant):
    """Member ``j`` of a batch, seen through the Plant protocol the closed loop uses.

    Reading the state and the sensors reads the batch's live rows; ``advance`` only writes the
    member's controls (the engine then steps every member at once) and :meth:`stepped` checks,
    as :meth:`MujocoPlant.advance` does, that MuJoCo did not reset the member during the step.
    """

    def __init__(self, lab: Lab, j: int):
        super().__init__(lab.mujoco_model(), lab.output_map(), ctrl_index=lab.input_order())
        self.j = j

    def attach(self, batch: Any) -> None:
        self.batch = batch
        self.row = batch.state[self.j]
        self.x_view = self.row[1 : 1 + self.state_size]  # mjSTATE_INTEGRATION: time, qpos, qvel, act, ...
        self.time_view = batch.bind("time")
        self.ctrl_row = batch.bind("ctrl")[self.j]
        self.force_row = batch.bind("qfrc_applied")[self.j]
        self.sensordata = batch.bind("sensordata")[self.j]
        self.warning_row = batch.warning[self.j]

    def write_initial_state(self) -> None:
        """After :meth:`reset` (on the member's own MjData): the integration state into the batch's row."""
        mujoco.mj_getState(self.model, self.data, self.row, _INTEGRATION)

    def _warning_counts(self) -> tuple[int, ...]:
        if not hasattr(self, "warning_row"):
            return super()._warning_counts()
        return tuple(int(self.warning_row[int(w), 1]) for w in _BAD_STATE_WARNINGS)

    def read_state(self, out: np.ndarray) -> None:
        out[:] = self.x_view

    def read_outputs(self, out: np.ndarray, noise: np.ndarray, state: np.ndarray) -> None:
        sensordata = self.sensordata
        if self._sensor_slice is not None:
            np.add(sensordata[self._sensor_slice], noise, out=out)
        else:
            self.outputs.read(sensordata, state, out)
            out += noise
        if self._wrap:
            self.outputs.wrap(out)

    def set_disturbance(self, channel: int, value: float) -> None:
        self.force_row[channel] = value

    def advance(self, u: np.ndarray, nstep: int, t_end: float) -> None:
        if self.ctrl_index is None:
            self.ctrl_row[:] = u
        else:
            self.ctrl_row[self.ctrl_index] = u

    def stepped(self, t_end: float) -> None:
        """A PlantError when the step just taken went bad (MuJoCo reset the member: its clock went back)."""
        if self.time_view[self.j] < t_end - 0.5 * self.timestep:
            counts = self._warning_counts()
            grown = [w for w, a, b in zip(_BAD_STATE_WARNINGS, self._warnings, counts, strict=True) if b > a]
            self._warnings = counts
            if grown:
                dof = int(self.warning_row[int(grown[0]), 0])
                raise PlantError(
                    f"MuJoCo reported a bad {_BAD_STATE_WARNINGS[grown[0]]} (NaN, Inf or huge) in dof {dof}"
                )
            raise PlantError("MuJoCo reset the simulation during the step")


class _Progress:
    """A progress line on stderr, about once a second, for long sweeps (``done / total members``)."""

    def __init__(self, label: str, total: int, enabled: bool):
        self.label, self.total, self.enabled = label, total, enabled
        self.done = 0
        self.start = self.last = _time.perf_counter()

    def advance(self, count: int, force: bool = False) -> None:
        self.done += count
        now = _time.perf_counter()
        if self.enabled and (force or now - self.last >= 1.0):
            self.last = now
            rate = self.done / max(now - self.start, 1e-9)
            left = (self.total - self.done) / rate if rate > 0 else math.inf
            print(
                f"reglab: {self.label}: {self.done}/{self.total} members "
                f"({100 * self.done / self.total:.0f} %, {rate:.1f}/s, about {left:.0f} s left)",
                file=sys.stderr,
                flush=True,
            )


@dataclass
class _Slot:
    """A member in a batch: its setup, its closed loop and, once it has ended, its result."""

    index: int
    member: Member
    setup: RunSetup
    loop: _ClosedLoop
    plant: _MemberPlant
    result: MemberResult | None = None


def _failed(index: int, member: Member, exc: BaseException) -> MemberResult:
    return MemberResult(index, member, {}, [], False, str(exc), type(exc).__name__)


def _finish(slot: _Slot, traj: Trajectory, keep: bool) -> MemberResult:
    return _judged(slot.index, slot.member, slot.setup, traj, keep)


def _judged(index: int, member: Member, setup: RunSetup, traj: Trajectory, keep: bool) -> MemberResult:
    metrics, rows = setup.judge(traj)
    passed = all(r.passed for r in rows)
    report = dict(setup.episode.report)
    return MemberResult(index, member, metrics, rows, passed, trajectory=traj if keep else None, report=report)


def _group_key(setup: RunSetup) -> tuple[Any, ...]:
    m = setup.lab.mujoco_model()
    sizes = (m.nq, m.nv, m.na, m.nu, m.nsensordata, mujoco.mj_stateSize(m, _INTEGRATION))
    episode = setup.episode
    return (setup.connection.sample_time, setup.connection.nstep, episode.n_samples, sizes)


def _lockstep(slots: list[_Slot], nthread: int, keep: bool, on_done: Callable[[int], None]) -> None:
    """Run ``slots`` (one group: same period, steps per sample and samples) to their ends together."""
    first = slots[0].plant.model
    batch = mujoco.batch.Batch(first, len(slots), nthread=nthread, persistent=True)
    batch.set_models([s.plant.model for s in slots])
    for s in slots:
        s.plant.attach(batch)
    live: list[_Slot] = []
    for s in slots:
        try:
            s.loop.start()  # resets the member's own MjData and its controller
            s.plant.write_initial_state()
            s.loop.prepare()
            live.append(s)
        except (ControllerError, DivergenceError) as exc:
            s.result = _failed(s.index, s.member, exc)
    if live:
        batch.forward(ids=np.array([s.plant.j for s in live]), stage=_ACC)
        for s in live:
            s.plant._warnings = s.plant._warning_counts()
    n, k = slots[0].setup.episode.n_samples, slots[0].setup.connection.nstep
    times = slots[0].loop._times
    for i in range(n):
        still: list[_Slot] = []
        for s in live:
            loop = s.loop
            try:
                u = loop.control(i)
                if i < n - 1:
                    for channel, value in loop.events.get(i, ()):
                        s.plant.set_disturbance(channel, value)
                    s.plant.advance(u, k, times[i + 1])
                still.append(s)
            except (ControllerError, DivergenceError) as exc:
                s.result = _failed(s.index, s.member, exc)
        live = still
        if i == n - 1 or not live:
            break
        ids = np.array([s.plant.j for s in live], dtype=np.int32)
        raised: dict[int, str] = {}
        try:
            batch.step(ids=ids, nstep=k, stage=_ACC)
        except mujoco.batch.SimulationError as exc:
            # The members that raised kept their state; the others ran to completion.
            raised = {int(j): batch.error(int(j)) for j in exc.ids}
        still = []
        for s in live:
            try:
                try:
                    if s.plant.j in raised:
                        raise PlantError(f"MuJoCo raised: {raised[s.plant.j]}")
                    s.plant.stepped(times[i + 1])
                except PlantError as exc:
                    s.loop.physics_failed(exc, i)
                if i & 63 == 63:
                    s.loop.every_64(i + 1)
                still.append(s)
            except (ControllerError, DivergenceError) as exc:
                s.result = _failed(s.index, s.member, exc)
        live = still
    for s in live:
        try:
            s.loop.check_states(n)
            s.loop.finish_rows(s.loop.flushed, n)
            s.result = _finish(s, s.loop.traj, keep)
        except (ControllerError, DivergenceError) as exc:
            s.result = _failed(s.index, s.member, exc)
    on_done(len(slots))


@with_one_blas_thread
def run_members(
    lab: str,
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
    lab : str
        The lab's name.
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
        Print progress to stderr about once a second.

    Returns
    -------
    list of MemberResult
        Members whose setup is refused (a parameter out of its range, a design that fails) have
        ``error`` set, as do members that diverge or whose controller fails.
    """
    if not isinstance(lab, str):
        raise ReglabError(f"lab must be a lab's name (str); got {type(lab).__name__}")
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
            raise ReglabError(f"members must be reglab.engine.Member objects; got {type(m).__name__}")
    results: list[MemberResult | None] = [None] * len(members)
    meter = _Progress(f"{lab} sweep", max(len(members), 1), progress)
    groups: dict[tuple[Any, ...], list[_Slot]] = {}
    cache = SetupCache()
    for index, member in enumerate(members):
        try:
            setup = prepare(
                lab,
                scenario,
                params,
                dict(member.overrides),
                member.seed,
                duration,
                controller,
                dict(member.plant) or None,
                dict(member.initial) or None,
                cache,
            )
        except ReglabError as exc:
            results[index] = _failed(index, member, exc)
            meter.advance(1)
            continue
        if setup.lab.model is None:
            results[index] = _run_alone(index, member, setup, keep_trajectories)
            meter.advance(1)
            continue
        groups.setdefault(_group_key(setup), []).append(_slot(index, member, setup))
    for slots in groups.values():
        for start in range(0, len(slots), chunk):
            part = slots[start : start + chunk]
            for j, s in enumerate(part):
                s.plant.j = j
            _lockstep(part, nthread, keep_trajectories, meter.advance)
            for s in part:
                results[s.index] = s.result
    meter.advance(0, force=len(members) > 0 and _time.perf_counter() - meter.start >= 1.0)
    out = [r for r in results if r is not None]
    if len(out) != len(members):
        raise RuntimeError("run_members: a member has no result")
    return out


def _slot(index: int, member: Member, setup: RunSetup) -> _Slot:
    plant = _MemberPlant(setup.lab, 0)
    loop = _ClosedLoop(setup.lab, setup.connection, setup.episode, None, False, FLUSH_EVERY, plant=plant)
    return _Slot(index, member, setup, loop, plant)


def _run_alone(index: int, member: Member, setup: RunSetup, keep: bool) -> MemberResult:
    """A member of a lab without a MuJoCo model (an LTI plant): its own closed loop."""
    loop = _ClosedLoop(setup.lab, setup.connection, setup.episode, None, False, FLUSH_EVERY)
    try:
        traj = loop.run()
    except (ControllerError, DivergenceError) as exc:
        return _failed(index, member, exc)
    return _judged(index, member, setup, traj, keep)


def results_by_index(results: Sequence[MemberResult]) -> Mapping[int, MemberResult]:
    """``{index: result}``, for looking members up after a sweep."""
    return {r.index: r for r in results}
