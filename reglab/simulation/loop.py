"""The closed loop: every run of reglab, one member or many, sampled, held, stepped and recorded here.

A run samples its plant every ``Ts`` s (a whole number ``k`` of physics steps), gives the controller
the measured outputs and the references, and holds the controller's inputs for those ``k`` steps
(zero-order hold).  :class:`ClosedLoop` does this for B *members* in lock-step: B = 1 is a single run
(:func:`reglab.run`), more are a sweep's or a check's members (:mod:`reglab.simulation.engine`).  The
arithmetic per member is the same whatever B is, so each member is bit for bit its single run.

The loop talks to two sides, each behind a small interface, so either may change without a second loop:

* the **plants** (:mod:`reglab.simulation.plants`): reset, read the states and sensors, write the
  inputs and disturbances, step;
* the **controllers** (:class:`ControllerSide`): B objects with ``step(t, y, r)`` each (a student's
  controller, :class:`EachMember`), or one law stepping every member at once (reglab's own
  controllers, :class:`OneLaw`).  A side only ever receives ``t``, ``y`` and ``r`` and returns the
  inputs (and its declared signals), so a controller can as well live in another process.

Measurement noise comes from each member's :class:`reglab.Episode` (drawn at once from its seed), so a
seed fixes a run bit for bit.  A member that diverges -- MuJoCo giving up on a step, a state outside
its valid range, a controller returning NaN or something that is not its inputs, or raising -- stops
with an error naming the time and the signal, keeping the rows before it (on ``error.trajectory``, and
in its recording, which is flushed and closed); the other members go on.
"""

from __future__ import annotations

import math
import sys
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from reglab.errors import ControllerError, DivergenceError, ReglabError, code_location
from reglab.simulation.plants import OutputMap, PlantError, Plants, flat_view

if TYPE_CHECKING:
    from reglab.model.lab import Lab
    from reglab.model.scenario import Episode
    from reglab.recording.recorder import Recorder
    from reglab.simulation.connection import Connection
    from reglab.simulation.trajectory import Trajectory

__all__ = ["CHECK_EVERY", "FLUSH_EVERY", "ClosedLoop", "ControllerSide", "EachMember", "MemberRun", "OneLaw"]

#: Samples between the checks of the states against their ranges (a power of two: the test is a mask).
CHECK_EVERY = 256
#: Rows per block sent to a recording (and flushed); a multiple of CHECK_EVERY.
FLUSH_EVERY = 16_384


class _StopError(Exception):
    """A member's run ended early: its error (ControllerError or DivergenceError) is on the member."""


@dataclass
class MemberRun:
    """One member of a loop: the lab it simulates (the true plant), its controller's connection, its episode,
    its trajectory (allocated by the loop) and, for a recorded run, its recorder."""

    lab: Lab
    connection: Connection
    episode: Episode
    recorder: Recorder | None = None
    trajectory: Trajectory | None = None
    #: The run's outcome: None while it runs, then its trajectory's length, or the error that stopped it.
    error: ReglabError | None = None
    flushed: int = 0
    checked: int = 0
    held: np.ndarray | None = field(default=None, repr=False)

    @property
    def name(self) -> str:
        return self.connection.name


class ControllerSide(Protocol):
    """What steps the members' controllers (see the module docstring)."""

    def reset(self, loop: ClosedLoop) -> None:
        """Before the first sample; a member whose controller fails is stopped through ``loop``."""

    def step(self, loop: ClosedLoop, i: int, t: float, rows: np.ndarray | slice) -> bool:
        """Sample ``i`` of the live members ``rows``: ``loop.Y[rows, i]``, ``loop.R[rows, i]`` to the controllers'
        inputs in ``loop.returned`` (``loop.U`` itself when nothing is placed or offset) and their estimates
        and signals in ``loop.E``, ``loop.S``; a member whose controller fails is stopped through ``loop``.  Whether
        a member stopped."""


class ClosedLoop:
    """Members in lock-step: equal control period, physics steps per sample, samples and trajectory layout.

    ``runs`` say what each member is; ``plants`` simulate them, ``controllers`` control them.  With
    ``progress``, a line on stderr about once a second for runs longer than a second.  Without
    ``check_ranges`` a state outside its valid range does not stop a member (the dm_env environment, whose
    agent may well explore there).
    """

    def __init__(
        self,
        runs: Sequence[MemberRun],
        plants: Plants,
        controllers: ControllerSide,
        outputs: OutputMap,
        *,
        progress: bool = False,
        flush_every: int = FLUSH_EVERY,
        check_ranges: bool = True,
    ):
        from reglab.simulation.trajectory import Trajectory

        self.runs = list(runs)
        self.size = len(self.runs)
        self.plants, self.controllers, self.outputs = plants, controllers, outputs
        first = self.runs[0]
        self.lab, self.connection, self.episode = first.lab, first.connection, first.episode
        self.n, self.nstep = first.episode.n_samples, first.connection.nstep
        self.flush_every, self.check_ranges = flush_every, check_ranges
        layout = _layout(first.lab, first.connection)
        trajectories, blocks = Trajectory.allocate_many(self.size, self.n, first.episode.sample_time, layout)
        for run, trajectory in zip(self.runs, trajectories, strict=True):
            run.trajectory = trajectory
        self.X, self.Y, self.U, self.R = blocks["state"], blocks["output"], blocks["input"], blocks["reference"]
        self.E, self.S, self.D = blocks.get("estimate"), blocks.get("signal"), blocks.get("derived")
        for j, run in enumerate(self.runs):
            self.R[j] = run.episode.references()
        self.noise = first.episode.noise[None] if self.size == 1 else np.stack([run.episode.noise for run in self.runs])
        self.times: list[float] = trajectories[0].time.tolist()
        self.low = np.array([s.low for s in first.lab.states])
        self.high = np.array([s.high for s in first.lab.states])
        self.input_low, self.input_high = first.lab.plant.input_limits
        self.alive = np.ones(self.size, dtype=bool)
        self.stopped = 0  #: how many members have stopped (the loop checks this number, not the mask, each sample)
        self.at = 0  #: the sample being taken, once a member has stopped (what a Ctrl-C keeps the rows before)
        # The inputs the controllers return, before they are placed among the lab's inputs and offset.
        self.input_index = first.connection.input_index
        offsets = [run.lab.plant.input_offsets for run in self.runs]
        if any(o is None for o in offsets) and not all(o is None for o in offsets):
            raise RuntimeError("members of one loop must all have input offsets, or none")
        self.offsets = None if offsets[0] is None else np.stack(offsets)  # type: ignore[arg-type]
        self.placed = self.input_index is not None or self.offsets is not None
        self.returned = np.empty((self.size, first.connection.n_returned)) if self.placed else self.U
        self.derived = [run.lab.plant.derived_computation(run.episode) for run in self.runs]
        self.progress = _Progress(f"{first.lab.name}/{first.episode.scenario.name}", first.episode.duration, progress)
        self.events = self._schedule()

    # ------------------------------------------------------------------ set-up
    def _schedule(self) -> dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Sample index -> the (members, channels, values) to set before the step that starts there."""
        events: dict[int, list[tuple[int, int, float]]] = {}
        for j, run in enumerate(self.runs):
            ts = run.episode.sample_time
            for dist in run.episode.scenario.disturbances:
                channel = self.plants.disturbance_channel(j, dist.joint)
                for when, value in ((dist.start, dist.value), (dist.stop, 0.0)):
                    if math.isfinite(when):
                        i = math.ceil(when / ts - 1e-9)
                        if i < self.n:
                            events.setdefault(i, []).append((j, channel, value))
        return {
            i: (np.array([e[0] for e in entries]), np.array([e[1] for e in entries]), np.array([e[2] for e in entries]))
            for i, entries in events.items()
        }

    # ------------------------------------------------------------------ failing
    def finish_rows(self, j: int, start: int, stop: int) -> None:
        """Rows ``start:stop`` of member ``j`` are final: inputs clipped to what the actuators applied, derived
        signals computed, the rows recorded."""
        run = self.runs[j]
        U = self.U[j, start:stop]
        np.clip(U, self.input_low, self.input_high, out=U)
        derived = self.derived[j]
        if self.D is not None and derived is not None and stop > start:
            assert run.trajectory is not None
            self.D[j, start:stop] = derived(run.trajectory, start, stop)
        if run.recorder is not None:
            assert run.trajectory is not None
            run.recorder.append(run.trajectory, start, stop)

    def check_states(self, j: int, stop: int) -> None:
        """Member ``j``'s states against their valid ranges, in blocks (a check per sample costs as much as the
        physics); any error first checks the rows before it, so the earliest problem is the one reported."""
        run = self.runs[j]
        if stop <= run.checked or not self.check_ranges:
            return
        X = self.X[j, run.checked : stop]
        inside = (X >= self.low) & (X <= self.high)
        if not inside.all():
            row, k = (int(v) for v in np.argwhere(~inside)[0])
            row += run.checked
            s = run.lab.states[k]
            t = self.times[row]
            self.fail(
                j,
                DivergenceError,
                f"the run diverged at t = {t:.6g} s: state {s.name} = {self.X[j, row, k]:.6g} {s.unit} is outside its "
                f"valid range {s.range}",
                row,
                check=False,
                time=t,
                signal=f"state.{s.name}",
            )
        run.checked = stop

    def fail(
        self, j: int, error: type[ReglabError], message: str, row: int, *, check: bool = True, **extra: Any
    ) -> None:
        """Stop member ``j`` at ``row``: finish and record the rows before it, close its recording; raise _StopError."""
        if check:
            self.check_states(j, row)  # an earlier divergence is the one to report (it raises itself)
        run = self.runs[j]
        self.finish_rows(j, run.flushed, row)
        assert run.trajectory is not None
        partial = run.trajectory.truncated(row)
        if run.recorder is not None:
            run.recorder.close()
        if error is DivergenceError:
            run.error = DivergenceError(message, partial, extra["time"], extra["signal"])
        else:
            run.error = ControllerError(message, partial, extra.get("time"))
            original = extra.get("original")
            if original is not None:
                run.error.caused_by(original)
        self.alive[j] = False
        self.stopped += 1
        raise _StopError

    def stop(self, j: int, call: Any, *args: Any, **kwargs: Any) -> bool:
        """``call(*args)``, which may stop member ``j`` (see :meth:`fail`); whether it did."""
        try:
            call(*args, **kwargs)
        except _StopError:
            return True
        return False

    def controller_failed(self, j: int, exc: BaseException, t: float, row: int, method: str = "step") -> None:
        run = self.runs[j]
        where = code_location(exc, type(run.connection.controller))
        message = f"controller {run.name}.{method} raised {type(exc).__name__}: {exc} at t = {t:.6g} s{where}"
        self.fail(j, ControllerError, message, row, time=t, original=exc)

    def non_finite(self, j: int, u: np.ndarray, t: float, row: int, method: str = "step") -> None:
        run = self.runs[j]
        bad = int(np.flatnonzero(~np.isfinite(u))[0])
        index = self.input_index
        port = run.lab.inputs[bad if index is None else int(index[bad])]
        message = f"controller {run.name}.{method} returned a non-finite value for input {port.name} at t = {t:.6g} s"
        self.fail(j, ControllerError, message, row, time=t)

    def physics_failed(self, j: int, exc: PlantError, i: int) -> None:
        run = self.runs[j]
        hint = ""
        if "timestep" in run.lab.parameter_type.declaration():
            # In-range parameters can still make the plant too stiff for the physics step.
            step = run.lab.params.as_dict()["timestep"]
            hint = f" (if the plant is stiff with these parameters, try a smaller --set timestep, now {step:g} s)"
        times = self.times
        self.fail(
            j,
            DivergenceError,
            f"the run diverged between t = {times[i]:.6g} s and {times[i + 1]:.6g} s: {exc}{hint}",
            i + 1,
            time=times[i + 1],
            signal="physics",
        )

    def every_block(self, j: int, rows: int) -> None:
        """Every CHECK_EVERY samples: check member ``j``'s states, send a full block to its recording."""
        self.check_states(j, rows)
        run = self.runs[j]
        if run.recorder is not None and rows - run.flushed >= self.flush_every:
            self.finish_rows(j, run.flushed, rows)
            run.flushed = rows

    # ------------------------------------------------------------------- the loop
    def start(self) -> None:
        """Every member at its scenario's initial state, every controller reset; then the three steps of a sample
        (:attr:`sample`, :attr:`act`, :attr:`hold`) made, with everything they read bound once."""
        for j, run in enumerate(self.runs):
            self.plants.reset(j, run.episode.initial_state(), run.episode.initial_control())
            if self.input_index is not None:
                run.held = run.episode.initial_control()
        self.plants.start()
        self.controllers.reset(self)
        bind = getattr(self.controllers, "bind", None)
        control = (lambda i, t, rows: self.controllers.step(self, i, t, rows)) if bind is None else bind(self)
        read_states, advance = self.plants.bind(self.X, self.U, self.times, self.nstep)
        read_states(0, slice(None))
        sample_all = self._sampler()
        events, times, placed, mask = self.events, self.times, self.placed, CHECK_EVERY - 1
        every = slice(None)

        def sample(i: int) -> None:
            """Sample ``i``: the running members' outputs with the noise (their states are in ``X``)."""
            if self.stopped == 0:
                sample_all(i)
            else:
                self._read_outputs(i, self.live())

        def act(i: int) -> None:
            """The controllers' inputs at sample ``i``, placed among the lab's inputs."""
            rows = every if self.stopped == 0 else self.live()
            if control(i, times[i], rows):
                rows = self.live()
            if placed:
                self._place(i, rows)

        def hold(i: int) -> None:
            """The inputs of sample ``i`` held to sample ``i + 1`` (disturbances set first); every CHECK_EVERY
            samples the states are checked against their ranges and full blocks go to the recordings."""
            rows = every if self.stopped == 0 else self.live()
            if i in events:
                self._disturb(events[i], rows)
            failed = advance(i, rows)
            if failed:
                for j, exc in failed.items():
                    self.stop(j, self.physics_failed, j, exc, i)
            if i & mask == mask:
                self._every_block(i + 1)

        self.sample, self.act, self.hold = sample, act, hold
        # What _all_running calls while every member runs: the outputs and the controllers without the
        # bookkeeping of stops.
        self._bound = (sample_all, control, hold)

    def finish(self, rows: int) -> list[MemberRun]:
        """After ``rows`` samples: the running members' states checked and their rows finished; every member's run."""
        for j in np.flatnonzero(self.alive).tolist():
            if not self.stop(j, self.check_states, j, rows):
                run = self.runs[j]
                self.finish_rows(j, run.flushed, rows)
        return self.runs

    def live(self) -> np.ndarray | slice:
        """The members still running: a slice while all are (numpy copies no index), else their indices."""
        return slice(None) if self.stopped == 0 else np.flatnonzero(self.alive)

    def _sampler(self) -> Any:
        """``sample(i)``: the outputs of sample ``i`` of every member (all running; the plants put its states in
        ``X`` when they stepped to it), made for the way the outputs are read: the views of each sample's
        block are made once, here, not at every sample."""
        outputs, add, everyone = self.outputs, np.add, slice(None)
        Ys, Ns = self.Y.swapaxes(0, 1), self.noise.swapaxes(0, 1)
        if self.size == 1 and (outputs.sensor_slice is not None or outputs.state_slice is not None):
            read = self._one_member_sampler()
        elif outputs.sensor_slice is not None:
            sensors = self.plants.sensors[:, outputs.sensor_slice]

            def read(i: int) -> None:
                add(sensors, Ns[i], Ys[i])

        elif outputs.state_slice is not None:
            Xs = self.X[:, :, outputs.state_slice].swapaxes(0, 1)

            def read(i: int) -> None:
                add(Xs[i], Ns[i], Ys[i])

        else:

            def read(i: int) -> None:
                self._read_outputs(i, everyone)

            return read
        if not outputs.wrap_rows.size:
            return read

        def wrapped(i: int) -> None:
            read(i)
            outputs.wrap(Ys[i])

        return wrapped

    def _one_member_sampler(self) -> Any:
        """``sample(i)`` of one member whose outputs are consecutive sensors or states: each output a Python float
        sum through flat memoryviews (the same IEEE additions as numpy's, at a fifth of a numpy call's cost)."""
        outputs, size = self.outputs, self.outputs.size
        outs, noise = flat_view(self.Y), flat_view(np.ascontiguousarray(self.noise))
        if outputs.sensor_slice is not None:
            source, stride, first = memoryview(self.plants.sensors[0]), 0, outputs.sensor_slice.start
        else:
            assert outputs.state_slice is not None
            source, stride, first = flat_view(self.X), self.X.shape[2], outputs.state_slice.start
        entries = range(size)

        def read(i: int) -> None:
            at, row = i * stride + first, i * size
            for k in entries:
                outs[row + k] = source[at + k] + noise[row + k]

        return read

    def _read_outputs(self, i: int, rows: np.ndarray | slice) -> None:
        """Sample ``i``'s outputs of the members ``rows``, whatever way they are read."""
        self.Y[rows, i] = self.outputs.gather(self.plants.sensors[rows], self.X[rows, i], self.noise[rows, i])

    def run(self) -> list[MemberRun]:
        """Sample, act, hold, ``n_samples`` times; each member's run, with its error if it stopped.

        While every member runs, :meth:`_all_running` takes the samples, each three calls (the outputs, the
        controllers, the step) and the checks between them; once one has stopped, :attr:`sample`,
        :attr:`act` and :attr:`hold` take the running members only, a sample at a time.
        """
        self.start()
        sample, act, hold, n, last = self.sample, self.act, self.hold, self.n, self.n - 1
        i = self.at = 0
        try:
            while i < n and self.stopped < self.size:
                if self.stopped == 0:
                    i = self._all_running(i)
                    continue
                self.at = i
                sample(i)
                act(i)
                if i == last or self.stopped == self.size:
                    break
                hold(i)
                i += 1
        except KeyboardInterrupt:  # Ctrl-C, or SIGTERM from the command line: keep what was simulated
            i = self.at
            for j in np.flatnonzero(self.alive).tolist():
                run = self.runs[j]
                self.finish_rows(j, run.flushed, i)
                if run.recorder is not None:
                    run.recorder.close()
            raise
        return self.finish(n)

    def _all_running(self, first: int) -> int:
        """Samples from ``first`` on while every member runs: the sample after the last one taken so (``n`` at
        the end of the run), whose members are no longer all running."""
        sample_all, control, hold = self._bound
        times, placed, every, n = self.times, self.placed, slice(None), self.n
        last = n - 1
        i = first
        try:
            for i in range(first, n):
                sample_all(i)
                if control(i, times[i], every):
                    if self.stopped == self.size:
                        return n
                    if placed:
                        self._place(i, self.live())
                    if i == last:
                        return n
                    hold(i)
                    return i + 1
                if placed:
                    self._place(i, every)
                if i == last:
                    return n
                hold(i)
                if self.stopped:
                    return i + 1
        except KeyboardInterrupt:
            self.at = i  # the sample it was taking, for run() to keep the rows before it
            raise
        return n

    def _every_block(self, rows: int) -> None:
        """Every CHECK_EVERY samples: each running member's block (:meth:`every_block`), and progress."""
        for j in np.flatnonzero(self.alive).tolist():
            self.stop(j, self.every_block, j, rows)
        if rows & (4 * CHECK_EVERY - 1) == 0:
            self.progress.update(self.times[rows - 1])

    def _disturb(self, event: tuple[np.ndarray, np.ndarray, np.ndarray], rows: np.ndarray | slice) -> None:
        members, channels, values = event
        if not isinstance(rows, slice):
            keep = np.isin(members, rows)
            members, channels, values = members[keep], channels[keep], values[keep]
        self.plants.set_disturbances(members, channels, values)

    def _place(self, i: int, rows: np.ndarray | slice) -> None:
        """The lab's whole input vectors from what the controllers returned: named inputs placed, offsets added."""
        returned = self.returned[rows]
        index = self.input_index
        if index is not None:
            members = range(self.size)[rows] if isinstance(rows, slice) else rows.tolist()
            placed = np.empty((len(members), len(self.input_low)))
            for k, j in enumerate(members):
                held = self.runs[j].held
                assert held is not None
                held[index] = returned[k]
                placed[k] = held
            returned = placed
        if self.offsets is not None:
            returned = returned + self.offsets[rows]
        self.U[rows, i] = returned

    def outcome(self, j: int) -> Trajectory:
        """Member ``j``'s trajectory, or its error raised."""
        run = self.runs[j]
        if run.error is not None:
            raise run.error
        assert run.trajectory is not None
        return run.trajectory


def _layout(lab: Lab, connection: Connection) -> dict[str, tuple[list[str], list[str]]]:
    from reglab.simulation.run import layout

    return layout(lab, connection)


class _Progress:
    """A line on stderr about once a second, for runs that take longer than a second."""

    def __init__(self, label: str, duration: float, enabled: bool):
        self.label, self.duration, self.enabled = label, duration, enabled
        self.last = _time.perf_counter()

    def update(self, t: float) -> None:
        now = _time.perf_counter()
        if self.enabled and now - self.last >= 1.0:
            self.last = now
            print(
                f"reglab: {self.label}: t = {t:.2f} / {self.duration:.2f} s ({100 * t / self.duration:.0f} %)",
                file=sys.stderr,
                flush=True,
            )


# ------------------------------------------------------------------------------------------ controller sides
class EachMember:
    """One controller object per member, each stepped with ``step(t, y, r)`` (the protocol of
    :mod:`reglab.controllers.base`); what it returns is checked as it comes."""

    def __init__(self, controllers: Sequence[Any]):
        self.controllers = list(controllers)

    def reset(self, loop: ClosedLoop) -> None:
        for j, controller in enumerate(self.controllers):
            if hasattr(controller, "reset"):
                try:
                    controller.reset()
                except ReglabError:
                    raise
                except (Exception, SystemExit) as exc:
                    loop.stop(j, loop.controller_failed, j, exc, 0.0, 0, "reset")
        first = loop.runs[0].connection
        self.steps = [c.step for c in self.controllers]
        self.shape, self.scalar = (first.n_returned,), first.n_returned == 1
        self.output_index, self.reference_index = first.output_index, first.reference_index
        # Read-only views of each member's outputs and references: a controller cannot write the record.
        self.y_views = [loop.Y[j].view() for j in range(loop.size)]
        self.r_views = [loop.R[j].view() for j in range(loop.size)]
        for view in (*self.y_views, *self.r_views):
            view.flags.writeable = False
        self.estimates = loop.E is not None
        self.signals = loop.S is not None
        self.members = list(range(loop.size))
        # The inputs go straight into the trajectory when nothing is placed or offset.
        self.direct = not loop.placed
        self.target = loop.U if self.direct else loop.returned

    def step(self, loop: ClosedLoop, i: int, t: float, rows: np.ndarray | slice) -> bool:
        return self.bind(loop)(i, t, rows)

    def bind(self, loop: ClosedLoop) -> Any:
        """``step(i, t, rows)``: sample ``i`` of the members ``rows``, with everything it reads bound once."""
        steps, y_views, r_views, shape, scalar = self.steps, self.y_views, self.r_views, self.shape, self.scalar
        out_index, ref_index, direct, target, everyone = (
            self.output_index,
            self.reference_index,
            self.direct,
            self.target,
            self.members,
        )
        recorded, stop, isfinite = self.estimates or self.signals, loop.stop, math.isfinite
        ndarray, float64 = np.ndarray, np.dtype(np.float64)
        # Each member's inputs go into its row of U (member j, sample i) or of the returned inputs, one float at
        # a time through a flat memoryview (cheaper than a numpy row assignment for a few inputs).
        targets, width, samples = flat_view(target), shape[0], loop.n
        entries = range(width)

        def member(i: int, t: float, rows: np.ndarray | slice, j: int = 0) -> bool:
            """Member ``j``'s sample ``i``: its step, what it returned checked, its inputs stored; whether it stopped.
            One member's step is this function itself (``rows`` unused)."""
            y, r = y_views[j][i], r_views[j][i]
            try:
                u = steps[j](t, y if out_index is None else y[out_index], r if ref_index is None else r[ref_index])
            except (Exception, SystemExit) as exc:
                return stop(j, loop.controller_failed, j, exc, t, i)
            # What a controller returns is checked in full only when it is not plainly its inputs (numpy's
            # float64 dtype is one object: a dtype that is not it, but equal, takes the long way, to the same).
            if type(u) is ndarray and u.dtype is float64 and u.shape == shape:
                values = u.tolist()
            elif scalar and type(u) is float:
                values = [u]
            else:
                u = _as_inputs(loop, j, u, t, i)
                if u is None:
                    return True
                values = u.tolist()
            # Not u @ u (a huge finite value, 1e200, would overflow it, and a BLAS call costs more).
            if not all(map(isfinite, values)):
                return stop(j, loop.non_finite, j, np.array(values), t, i)
            at = (j * samples + i) * width if direct else j * width
            if width == 1:
                targets[at] = values[0]
            else:
                for k in entries:
                    targets[at + k] = values[k]
            return stop(j, _record_controller, loop, j, i, t) if recorded else False

        if loop.size == 1:
            return member

        def step(i: int, t: float, rows: np.ndarray | slice) -> bool:
            stopped = False
            for j in everyone if rows.__class__ is slice else rows.tolist():  # type: ignore[union-attr]
                stopped = member(i, t, rows, j) or stopped
            return stopped

        return step


def _as_inputs(loop: ClosedLoop, j: int, u: Any, t: float, row: int) -> np.ndarray | None:
    """What ``step`` returned, as an array of the inputs it writes; member ``j`` stopped saying what is wrong."""
    run = loop.runs[j]
    n = run.connection.n_returned
    expected = "a float or an array of shape (1,)" if n == 1 else f"an array of {n} floats"
    said = f"controller {run.name}.step returned"
    if u is None:
        message = f"{said} None at t = {t:.6g} s; return {expected} (does step return?)"
        loop.stop(j, loop.fail, j, ControllerError, message, row, time=t)
        return None
    raw = np.asarray(u) if not isinstance(u, str | bytes) else None
    if raw is None or raw.dtype.kind not in "iuf":
        what = type(u).__name__ if raw is None or raw.dtype.kind == "O" else f"{raw.dtype} values"
        message = f"{said} {what} ({u!r:.40}) at t = {t:.6g} s; return {expected}"
        loop.stop(j, loop.fail, j, ControllerError, message, row, time=t)
        return None
    if raw.size != n or raw.ndim > 1:
        names = getattr(run.connection.controller, "inputs", None) or run.lab.inputs.names
        message = (
            f"{said} shape {raw.shape} at t = {t:.6g} s; lab {run.lab.name} takes {n} input"
            f"{'s' if n != 1 else ''} ({', '.join(names)}): return {expected}"
        )
        loop.stop(j, loop.fail, j, ControllerError, message, row, time=t)
        return None
    return raw.astype(float).reshape(n)


def _record_controller(loop: ClosedLoop, j: int, i: int, t: float) -> None:
    """Member ``j``'s state estimate and signals of sample ``i``, each checked for its size."""
    run = loop.runs[j]
    controller = run.connection.controller
    for what, buffer, read in (
        ("state_estimate", loop.E, lambda: controller.state_estimate),
        ("signals()", loop.S, lambda: controller.signals()),
    ):
        if buffer is None:
            continue
        try:
            raw = read()
        except ReglabError:
            raise
        except (Exception, SystemExit) as exc:  # an attribute or a method of the student's: their error
            loop.controller_failed(j, exc, t, i, what.rstrip("()"))
        try:
            values: np.ndarray | None = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            values = None  # not numbers: said below, with what is expected
        size = buffer.shape[2]
        if values is None or values.shape != (size,):
            got = "values that are not numbers" if values is None else f"shape {values.shape}"
            needs = (
                f"{size} entries, one per state ({', '.join(run.lab.states.names)})"
                if what == "state_estimate"
                else f"{size} values, one per signal_names entry"
            )
            loop.fail(
                j,
                ControllerError,
                f"controller {run.name} reported a {what} of {got} at t = {t:.6g} s; it needs {needs}",
                i,
                time=t,
            )
        buffer[j, i] = values


class OneLaw:
    """One object stepping every member's controller at once: ``step_batch(t, Y, R) -> U`` over the members
    (rows), with ``signals_batch()`` and ``state_estimates`` for what it reports (see
    :mod:`reglab.controllers.base`)."""

    def __init__(self, law: Any, members: Sequence[Any]):
        self.law, self.members = law, list(members)

    def reset(self, loop: ClosedLoop) -> None:
        if hasattr(self.law, "reset"):
            try:
                self.law.reset()
            except ReglabError:
                raise
            except (Exception, SystemExit) as exc:
                for j in range(loop.size):
                    loop.stop(j, loop.controller_failed, j, exc, 0.0, 0, "reset")
        first = loop.runs[0].connection
        self.shape = (loop.size, first.n_returned)
        self.output_index, self.reference_index = first.output_index, first.reference_index

    def step(self, loop: ClosedLoop, i: int, t: float, rows: np.ndarray | slice) -> bool:
        stopped = loop.stopped
        self._step(loop, i, t, rows)
        return loop.stopped != stopped

    def _step(self, loop: ClosedLoop, i: int, t: float, rows: np.ndarray | slice) -> None:
        law = self.law
        Y, R = loop.Y[:, i], loop.R[:, i]
        y = Y if self.output_index is None else Y[:, self.output_index]
        r = R if self.reference_index is None else R[:, self.reference_index]
        members = range(loop.size)[rows] if isinstance(rows, slice) else rows.tolist()
        try:
            u = law.step_batch(t, y, r)
        except (Exception, SystemExit) as exc:
            for j in members:
                loop.stop(j, loop.controller_failed, j, exc, t, i, "step_batch")
            return
        if type(u) is not np.ndarray or u.dtype != np.float64 or u.shape != self.shape:
            message = f"{type(law).__name__}.step_batch returned {u!r:.60} at t = {t:.6g} s"
            for j in members:
                loop.stop(j, loop.fail, j, ControllerError, message, i, time=t)
            return
        if loop.placed:
            loop.returned[rows] = u[rows]
        else:
            loop.U[rows, i] = u[rows]
        finite = np.isfinite(u[rows]).all(axis=1)
        if not finite.all():
            for j in np.asarray(members)[~finite].tolist():
                loop.stop(j, loop.non_finite, j, u[j], t, i)
            rows = loop.live()
        if loop.E is not None:
            loop.E[rows, i] = law.state_estimates[rows]
        if loop.S is not None:
            loop.S[rows, i] = law.signals_batch()[rows]
