"""Many closed-loop runs of one lab and scenario in lock-step: the engine behind sweeps.

A sweep runs hundreds of *members*: the same lab and scenario with other
parameter values, true plants, initial states or noise seeds.  Run one by one
(:func:`reglab.run` in a loop), each member pays its own physics calls and
Python loop.  :func:`run_members` instead steps all members' physics together
on a :class:`reglab.physics_batch.PhysicsBatch` (today ``mujoco.batch.Batch``: C
threads, the GIL released; each member keeps its own MjData, warmstart and plugin
config), and between steps runs each
member's controller, sample by sample, as a single run does.

Each member is *the* single run with the same settings: its noise stream, its
trajectory, its metrics and its spec verdict are bit for bit those of
``reglab.run(lab, scenario, overrides=..., plant=..., initial=..., seed=...)``
(``tests/test_engine.py`` checks random members of every MuJoCo lab).  That
holds because a member is made by the same code (:func:`reglab.runner.prepare`)
and sampled by the same code (``_ClosedLoop.control``), and because a batch
step is ``mj_step`` ``nstep`` times then the stages the sensors need, exactly what
a single run's plant does.  A member that diverges or whose controller fails is flagged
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
import numpy as np

from reglab.errors import ControllerError, DivergenceError, ReglabError
from reglab.lab import Lab
from reglab.memo import design_memo
from reglab.physics_batch import PhysicsBatch, make_physics_batch
from reglab.plant import _BAD_STATE_WARNINGS, MujocoPlant, PlantError
from reglab.runner import FLUSH_EVERY, RunSetup, SetupCache, _ClosedLoop, layout, prepare
from reglab.spec import SpecRow
from reglab.threads import with_one_blas_thread
from reglab.trajectory import Trajectory

__all__ = ["Member", "MemberResult", "run_members"]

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


class _MemberPlant(MujocoPlant):
    """Member ``j`` of a batch, seen through the Plant protocol the closed loop uses.

    Reading the state and the sensors reads the batch's live rows; ``advance`` only writes the
    member's controls (the engine then steps every member at once) and :meth:`stepped` checks,
    as :meth:`MujocoPlant.advance` does, that MuJoCo did not reset the member during the step.
    """

    def __init__(self, lab: Lab, j: int, data: mujoco.MjData | None = None):
        # ``data`` only serves :meth:`reset` (then the batch holds the state): members of one model share it.
        super().__init__(lab.mujoco_model(), lab.output_map(), ctrl_index=lab.input_order(), data=data)
        self.j = j

    def attach(self, physics: PhysicsBatch) -> None:
        self.physics = physics
        self.x_view = physics.states[self.j]
        self.time_view = physics.time
        self.ctrl_row = physics.ctrl[self.j]
        self.force_row = physics.applied_forces[self.j]
        self.sensordata = physics.sensordata[self.j]
        self.warning_row = physics.warnings[self.j]

    def write_initial_state(self) -> None:
        """After :meth:`reset` (on the member's own MjData): the member starts there in the batch."""
        self.physics.load(self.j, self.model, self.data)

    def _warning_counts(self) -> tuple[int, ...]:
        if not hasattr(self, "warning_row"):
            return super()._warning_counts()
        return tuple(int(self.warning_row[int(w), 1]) for w in _BAD_STATE_WARNINGS)

    def read_state(self, out: np.ndarray) -> None:
        out[:] = self.x_view

    def set_disturbance(self, channel: int, value: float) -> None:
        self.force_row[channel] = value

    def advance(self, u: np.ndarray, nstep: int, t_end: float) -> None:
        if self.ctrl_index is None:
            self.ctrl_row[:] = u
        else:
            self.ctrl_row[self.ctrl_index] = u

    def stepped(self, t_end: float) -> None:
        """A PlantError when the step just taken went bad (MuJoCo reset the member: its clock went back)."""
        self.check_clock(float(self.time_view[self.j]), t_end)

    def _warning_info(self, warning: mujoco.mjtWarning) -> int:
        return int(self.warning_row[int(warning), 0])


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


def _group_key(setup: RunSetup) -> tuple[Any, ...]:
    m = setup.lab.mujoco_model()
    sizes = (m.nq, m.nv, m.na, m.nu, m.nsensordata, mujoco.mj_stateSize(m, _INTEGRATION))
    episode = setup.episode
    return (setup.connection.sample_time, setup.connection.nstep, episode.n_samples, sizes)


def _lockstep(
    entries: list[tuple[int, Member, RunSetup]], nthread: int, keep: bool, on_done: Callable[[int], None]
) -> list[MemberResult]:
    """Run one chunk of a group (same period, steps per sample and samples) to its end, all members together."""
    first = entries[0][2]
    traj_layout = layout(first.lab, first.connection)
    same_layout = all(layout(setup.lab, setup.connection) == traj_layout for _, _, setup in entries)
    if same_layout:
        trajectories, blocks = Trajectory.allocate_many(
            len(entries), first.episode.n_samples, first.episode.sample_time, traj_layout
        )
    slots = []
    scratch: dict[int, mujoco.MjData] = {}
    for j, (index, member, setup) in enumerate(entries):
        model = setup.lab.mujoco_model()
        if id(model) not in scratch:
            scratch[id(model)] = mujoco.MjData(model)
        plant = _MemberPlant(setup.lab, j, scratch[id(model)])
        trajectory = trajectories[j] if same_layout else None
        loop = _ClosedLoop(
            setup.lab, setup.connection, setup.episode, None, False, FLUSH_EVERY, plant=plant, trajectory=trajectory
        )
        slots.append(_Slot(index, member, setup, loop, plant))
    batch = make_physics_batch([s.plant.model for s in slots], nthread)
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
        batch.forward(np.array([s.plant.j for s in live]))
        for s in live:
            s.plant._warnings = s.plant._warning_counts()
        batched = _batched_controller(slots) if same_layout and len(live) == len(slots) else None
        if batched is not None:
            _vectorized(slots, batch, blocks, batched)
        else:
            _member_by_member(live, batch)
    for s in slots:
        if s.result is None:
            try:
                n = s.setup.episode.n_samples
                s.loop.check_states(n)
                s.loop.finish_rows(s.loop.flushed, n)
                s.result = _judged(s.index, s.member, s.setup, s.loop.traj, keep)
            except (ControllerError, DivergenceError) as exc:
                s.result = _failed(s.index, s.member, exc)
    on_done(len(slots))
    return [s.result for s in slots if s.result is not None]


def _batched_controller(slots: list[_Slot]) -> Any:
    """One object stepping every member's controller at once, when the controllers offer it (and the
    samples need no per-member work the vectorized tick does not do); otherwise None."""
    controllers = [s.setup.controller for s in slots]
    kind = type(controllers[0])
    make = getattr(kind, "batched", None)
    if make is None or any(type(c) is not kind for c in controllers):
        return None
    connections = [s.setup.connection for s in slots]
    c0, p0 = connections[0], slots[0].plant
    for s, c in zip(slots, connections, strict=True):
        if c.input_index is not None or s.setup.lab.input_offsets is not None:
            return None
        if not (_same(c.output_index, c0.output_index) and _same(c.reference_index, c0.reference_index)):
            return None
        plant = s.plant
        if not _same_outputs(plant, p0):
            return None
        if not _same(plant.ctrl_index, p0.ctrl_index) or s.loop.events != slots[0].loop.events:
            return None
    return make(controllers)


def _same_outputs(a: MujocoPlant, b: MujocoPlant) -> bool:
    fields = ("sensor_index", "sensor_rows", "state_index", "state_rows", "wrap_rows")
    return a._sensor_slice == b._sensor_slice and all(
        np.array_equal(getattr(a.outputs, f), getattr(b.outputs, f)) for f in fields
    )


def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    return (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))


def _member_by_member(live: list[_Slot], batch: PhysicsBatch) -> None:
    """Each member's controller stepped in turn (a student's controller, or any without a batched step)."""
    first = live[0]
    n, k = first.setup.episode.n_samples, first.setup.connection.nstep
    times = first.loop._times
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
        live = _step_physics(live, batch, i, k, times)


def _step_physics(live: list[_Slot], batch: PhysicsBatch, i: int, k: int, times: list[float]) -> list[_Slot]:
    """Step the live members from sample ``i`` to ``i + 1``; those that went bad leave, with their error."""
    # The members that raised kept their state; the others ran to completion.
    raised = batch.step(np.array([s.plant.j for s in live]), k)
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
    return still


def _vectorized(slots: list[_Slot], batch: PhysicsBatch, blocks: dict[str, np.ndarray], controller: Any) -> None:
    """Every member's sample in a few array operations, the controllers' through ``step_batch``.

    The arithmetic per member is the single run's: the same sensor slice plus the same noise, the
    controller's batched step (equal to its scalar step by its own contract), the same clamp.
    """
    first = slots[0]
    n, k = first.setup.episode.n_samples, first.setup.connection.nstep
    times = first.loop._times
    X, Y, U, R = blocks["state"], blocks["output"], blocks["input"], blocks["reference"]
    E, S = blocks.get("estimate"), blocks.get("signal")
    noise = np.stack([s.setup.episode.noise for s in slots])
    states = batch.states
    sensors, sensor_slice = batch.sensordata, first.plant._sensor_slice
    outputs = first.plant.outputs
    wrap = outputs.wrap_rows if first.plant._wrap else np.zeros(0, dtype=int)
    ctrl, ctrl_index = batch.ctrl, first.plant.ctrl_index
    force, clock = batch.applied_forces, batch.time
    out_index, ref_index = first.setup.connection.output_index, first.setup.connection.reference_index
    events, half_step = first.loop.events, 0.5 * first.plant.timestep
    shape = (len(slots), first.setup.connection.n_returned)
    alive = np.ones(len(slots), dtype=bool)

    def drop(j: int, exc: ReglabError) -> None:
        slots[j].result = _failed(slots[j].index, slots[j].member, exc)
        alive[j] = False

    everyone = slice(None)
    for i in range(n):
        live = np.flatnonzero(alive)
        if live.size == 0:
            return
        # While every member is alive (the common case) a slice stands for them: numpy copies no index.
        rows = everyone if live.size == len(slots) else live
        X[rows, i] = states[rows]
        if sensor_slice is not None:
            Y[rows, i] = sensors[rows, sensor_slice] + noise[rows, i]
        else:  # as OutputMap.read, then the noise, then the wrap: the scalar plant's operations
            block = np.empty((live.size, Y.shape[2]))
            block[:, outputs.sensor_rows] = sensors[rows][:, outputs.sensor_index]
            block[:, outputs.state_rows] = X[rows, i][:, outputs.state_index]
            block += noise[rows, i]
            Y[rows, i] = block
        if wrap.size:
            sample, where = Y[:, i], np.ix_(live, wrap)
            sample[where] = (sample[where] + math.pi) % (2.0 * math.pi) - math.pi
        t = times[i]
        y = Y[:, i] if out_index is None else Y[:, i][:, out_index]
        r = R[:, i] if ref_index is None else R[:, i][:, ref_index]
        try:
            u = controller.step_batch(t, y, r)
        except (Exception, SystemExit) as exc:
            for j in live:
                try:
                    slots[j].loop.controller_failed(exc, t, i, "step_batch")
                except ControllerError as error:
                    drop(int(j), error)
            return
        if type(u) is not np.ndarray or u.dtype != np.float64 or u.shape != shape:
            wrong = ControllerError(f"{type(controller).__name__}.step_batch returned {u!r:.60} at t = {t:.6g} s")
            for j in live:
                drop(int(j), wrong)
            return
        U[rows, i] = u[rows]
        finite = np.isfinite(u[rows]).all(axis=1)
        if not finite.all():
            for j in live[~finite]:
                try:
                    slots[j].loop.non_finite(u[j], t, i)
                except ControllerError as error:
                    drop(int(j), error)
            live = rows = live[finite]
        if E is not None:
            E[rows, i] = controller.state_estimates[rows]
        if S is not None:
            S[rows, i] = controller.signals_batch()[rows]
        if i == n - 1 or live.size == 0:
            return
        for channel, value in events.get(i, ()):
            force[rows, channel] = value
        if ctrl_index is None:
            ctrl[rows] = u[rows]
        else:
            ctrl[np.ix_(live, ctrl_index)] = u[live]
        raised = batch.step(live, k)
        for member, message in raised.items():
            try:
                slots[member].loop.physics_failed(PlantError(f"MuJoCo raised: {message}"), i)
            except DivergenceError as error:
                drop(member, error)
        if raised:
            live = np.flatnonzero(alive)
        for j in live[clock[live] < times[i + 1] - half_step]:
            try:
                slots[j].plant.stepped(times[i + 1])
            except PlantError as exc:
                try:
                    slots[j].loop.physics_failed(exc, i)
                except DivergenceError as error:
                    drop(int(j), error)
        if i & 63 == 63:
            for j in np.flatnonzero(alive):
                try:
                    slots[j].loop.every_64(i + 1)
                except (ControllerError, DivergenceError) as error:
                    drop(int(j), error)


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
        Show the members done on stderr (:class:`MemberProgress`).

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
    with design_memo():
        return _run_members(
            lab, members, scenario, params, controller, duration, nthread, chunk, keep_trajectories, progress
        )


def _run_members(
    lab: str,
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
    meter = MemberProgress(f"{lab} members", len(members), progress)
    groups: dict[tuple[Any, ...], list[tuple[int, Member, RunSetup]]] = {}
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
            meter.update(1)
            continue
        if setup.lab.model is None:
            results[index] = _run_alone(index, member, setup, keep_trajectories)
            meter.update(1)
            continue
        groups.setdefault(_group_key(setup), []).append((index, member, setup))
    for entries in groups.values():
        for start in range(0, len(entries), chunk):
            for result in _lockstep(entries[start : start + chunk], nthread, keep_trajectories, meter.update):
                results[result.index] = result
    out = [r for r in results if r is not None]
    if len(out) != len(members):
        raise RuntimeError("run_members: a member has no result")
    return out


def _run_alone(index: int, member: Member, setup: RunSetup, keep: bool) -> MemberResult:
    """A member of a lab without a MuJoCo model (an LTI plant): its own closed loop."""
    loop = _ClosedLoop(setup.lab, setup.connection, setup.episode, None, False, FLUSH_EVERY)
    try:
        traj = loop.run()
    except (ControllerError, DivergenceError) as exc:
        return _failed(index, member, exc)
    return _judged(index, member, setup, traj, keep)
