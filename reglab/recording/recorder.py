"""rerun recordings of lab runs: the 3D scene, every trajectory column, the spec's bounds.

Layout of a recording (``.rrd``):

* ``/world/<body>``: one world-frame ``Transform3D`` per sample, or per
  1/FRAME_RATE s when the controller samples faster (column-wise);
  ``/world/<body>/<geom>``: the body's geoms, logged once (static) with their
  local transform, from the compiled model (boxes, spheres, capsules,
  cylinders, ellipsoids, planes, meshes) in their rgba colors;
* ``/signals/<group>/<name>``: every trajectory column as ``Scalars``, with a
  static ``SeriesLines`` name that carries the unit and a static ``unit``
  component;
* ``/signals/guide/<name>``: the spec's bounds, drawn beside the signals
  they bound;
* ``/spec``: the spec table as a text document;
* timelines ``step`` (the sample index) and ``sim_time`` (seconds).

Data are sent with ``send_columns`` in blocks and flushed after each block to a
file beside the target (``NAME.partial-`` and eight random characters ``.rrd``), which replaces the target
atomically when the run ends; so a run that is killed leaves that partial file,
readable (``rerun rrd optimize`` repairs its missing footer), beside the old
recording, which it never touched, and two runs writing one path each leave a
whole file (the later wins).  The default blueprint (3D view beside the time-series
panels) is stored in the file.
"""

from __future__ import annotations

import os
import tempfile
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import rerun_bindings as rr_bindings

from reglab.errors import ReglabError
from reglab.model.lab import Lab
from reglab.model.scenario import Episode, Scenario
from reglab.model.spec import Line, SpecRow
from reglab.simulation.trajectory import GROUPS, Trajectory

__all__ = [
    "FRAME_RATE",
    "RUN_COLORS",
    "Recorder",
    "RunLayout",
    "body_entity",
    "recording_path",
    "signal_entity",
    "world_entity",
]

#: Most 3D frames per second of simulated time a recording holds.
FRAME_RATE = 100.0


def signal_entity(column: str, run: str | None = None) -> str:
    """Entity path of a trajectory column: ``"state.theta"`` -> ``"/signals/state/theta"``.

    In a recording of several runs (``reglab compare``) each run's column is a child named after the run:
    ``"/signals/state/theta/a"``, so one panel shows every run's curve of the same quantity.
    """
    group, _, name = column.partition(".")
    base = f"/signals/{group}/{name}"
    return base if run is None else f"{base}/{run}"


def world_entity(run: str | None = None) -> str:
    """The root of a run's 3D scene: ``/world``, or ``/world/<run>`` in a recording of several runs."""
    return "/world" if run is None else f"/world/{run}"


def body_entity(model: mujoco.MjModel, body: int, run: str | None = None) -> str:
    return f"{world_entity(run)}/{model.body(body).name or f'body{body}'}"


def _xyzw(wxyz: np.ndarray) -> Any:
    """MuJoCo quaternions are (w, x, y, z); rerun's are (x, y, z, w)."""
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def _rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    mat = model.geom_matid[geom]
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom]
    return (np.clip(rgba, 0, 1) * 255).astype(np.uint8)


def _geom_archetype(model: mujoco.MjModel, geom: int):
    kind, size, color = model.geom_type[geom], model.geom_size[geom], _rgba(model, geom)
    G = mujoco.mjtGeom
    if kind == G.mjGEOM_PLANE:
        half = [size[0] or 5.0, size[1] or 5.0, 0.001]
        return rr.Boxes3D(half_sizes=[half], colors=[color], fill_mode="solid")
    if kind == G.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode="solid")
    if kind == G.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size[:3]], colors=[color], fill_mode="solid")
    if kind == G.mjGEOM_CAPSULE:
        # rerun's capsule runs from its origin along +z; MuJoCo's is centred.
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[color])
    if kind == G.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color], fill_mode="solid")
    if kind == G.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size[:3]], colors=[color], fill_mode="solid")
    if kind == G.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        v0, nv = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        f0, nf = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        return rr.Mesh3D(
            vertex_positions=model.mesh_vert[v0 : v0 + nv],
            triangle_indices=model.mesh_face[f0 : f0 + nf],
            albedo_factor=color,
        )
    return None


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def recording_path(path: str | Path) -> Path:
    """``path`` as a recording's file, its folder created; a ReglabError saying why it cannot be one."""
    if not str(path).strip():
        raise ReglabError("the recording path is empty; give a file name ending in .rrd (or --no-record)")
    path = Path(path)
    if path.suffix != ".rrd":
        raise ReglabError(f"recording path {str(path)!r} must end in .rrd")
    if path.is_dir():
        raise ReglabError(f"recording path {str(path)!r} is a directory; give a file name ending in .rrd")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ReglabError(f"cannot create the directory for recording {str(path)!r}: {exc.strerror}") from None
    return path


def _release(recorder: Recorder) -> None:
    """Let rerun free a finished recording stream.

    rerun's Python streams are never dropped, only disconnected: each would keep its batcher and sink
    threads and about 2 MiB for the life of the process (rerun issue #2116), which a sweep or a grading
    session of hundreds of recorded runs cannot afford.  ``rr.init`` frees such orphaned streams with the
    binding called here; reglab does the same once its own reference is gone.
    """
    del recorder.rec
    _cleanup_orphans()


_BLUEPRINTS: dict[str, Any] = {}
_BLUEPRINT_LOCK = threading.Lock()


def _send_blueprint(rec: rr.RecordingStream, blueprint: rrb.Blueprint, *, make_active: bool) -> None:
    """Send ``blueprint`` as the recording's default (and, with ``make_active``, its active) layout.

    ``RecordingStream.send_blueprint`` makes a new blueprint stream every time, and rerun never frees one
    (two threads each, rerun issue #2116).  reglab keeps one blueprint stream per process and sends only what
    was logged since the last send, so each file still holds exactly its own layout.  Private rerun API
    (pinned: rerun-sdk 0.41); ``tests/test_recording.py`` checks the threads stay flat and each file's layout.
    """
    with _BLUEPRINT_LOCK:
        if "stream" not in _BLUEPRINTS:
            stream = rr.RecordingStream._from_native(
                rr_bindings.new_blueprint(
                    application_id="reglab", make_default=False, make_thread_default=False, default_enabled=True
                )
            )
            _BLUEPRINTS["stream"], _BLUEPRINTS["memory"] = stream, stream.memory_recording()
        stream = _BLUEPRINTS["stream"]
        stream.set_time("blueprint", sequence=0)
        blueprint.to_blueprint()._log_to_stream(stream)
        stream.flush()
        rr_bindings.send_blueprint(_BLUEPRINTS["memory"].storage, make_active, True, recording=rec.to_native())


def _cleanup_orphans() -> None:
    cleanup = getattr(rr_bindings, "flush_and_cleanup_orphaned_recordings", None)
    if cleanup is not None:
        cleanup()


#: Curve colours of the runs in a recording of several (``reglab compare``): blue, orange, green, red.
RUN_COLORS = ([31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40])


@dataclass(frozen=True)
class RunLayout:
    """One run of a recording: its entity name, its title in the viewer and its trajectory's column groups.

    ``label`` is None for a recording of one run (the entities keep their plain paths).
    """

    label: str | None
    title: str
    layout: Mapping[str, tuple[Sequence[str], Sequence[str]]]

    @property
    def units(self) -> dict[str, str]:
        return {f"{g}.{n}": u for g in GROUPS if g in self.layout for n, u in zip(*self.layout[g], strict=True)}


class Recorder:
    """Writes one run (or several, side by side) to a ``.rrd`` file and/or a live viewer as it goes.

    Parameters
    ----------
    path : path or None
        The ``.rrd`` file (its directory is created); None to stream to ``viewer`` only.
    lab, scenario : Lab, Scenario
        What is being run.
    layout : dict
        Trajectory groups: ``{group: (names, units)}``.
    seed : int
        Part of the recording id.
    viewer : str, optional
        A rerun viewer's gRPC address (``rerun+http://HOST:PORT/proxy``) that receives the same stream live.
    """

    def __init__(
        self,
        path,
        lab: Lab,
        scenario: Scenario,
        layout: Mapping[str, tuple[Sequence[str], Sequence[str]]],
        *,
        seed: int = 0,
        viewer: str | None = None,
    ):
        self._open(path, lab, scenario, [RunLayout(None, "", layout)], seed, viewer)

    @classmethod
    def of_runs(
        cls,
        path,
        lab: Lab,
        scenario: Scenario,
        runs: Sequence[RunLayout],
        *,
        seed: int = 0,
        viewer: str | None = None,
    ) -> Recorder:
        """A recording of several runs of one scenario: their curves share panels, each has its own scene."""
        labels = [r.label for r in runs]
        if None in labels or len(set(labels)) != len(labels):
            raise ReglabError(f"the runs of one recording need distinct labels; got {labels}")
        self = cls.__new__(cls)
        self._open(path, lab, scenario, list(runs), seed, viewer)
        return self

    def _open(self, path, lab: Lab, scenario: Scenario, runs: list[RunLayout], seed: int, viewer: str | None) -> None:
        sinks: list[Any] = []
        self.partial: Path | None = None
        if path is not None:
            path = recording_path(path)
            # Written beside the target and moved into place when the run ends: a killed run leaves its
            # partial file and the old recording untouched, and two runs writing one path never mix.
            handle, partial = tempfile.mkstemp(dir=path.parent, prefix=f"{path.stem}.partial-", suffix=".rrd")
            os.close(handle)
            os.chmod(partial, 0o666 & ~_umask())  # mkstemp's 0600 would make the recording private
            self.partial = Path(partial)
            sinks.append(rr.FileSink(str(self.partial)))
        if viewer is not None:
            sinks.append(rr.GrpcSink(viewer))
        if not sinks:
            raise ReglabError("a recording needs a file, a viewer, or both")
        self.path = path
        self.lab, self.scenario = lab, scenario
        self.model = lab.model
        self.runs = runs
        self._kinematics = mujoco.MjData(self.model) if self.model is not None else None
        self.units: dict[str, str] = {}
        for run in runs:
            self.units.update(run.units)
        self.columns = [c for g in GROUPS for c in self.units if c.startswith(g + ".")]
        several = len(runs) > 1 or runs[0].label is not None
        name = f"{lab.name} / {scenario.name}" + (" / " + " vs ".join(r.title for r in runs) if several else "")
        run_id = "-".join(str(r.label) for r in runs) if several else ""
        _cleanup_orphans()  # also the blueprint streams rerun made for the recordings before this one
        self.rec = rr.RecordingStream("reglab", recording_id=f"{lab.name}-{scenario.name}-seed{seed}{run_id}")
        self._panels = self._panel_contents()
        try:
            # The sinks first: nothing is ever held in a memory sink that could be dropped with a warning.
            self.rec.set_sinks(*sinks)
        except Exception as exc:
            self._remove_partial()
            raise ReglabError(f"cannot write recording {str(path)!r}: {exc}") from None
        self.rec.send_recording_name(f"{name} (seed {seed})")
        _send_blueprint(self.rec, self._blueprint([]), make_active=False)
        self._closed = False
        self.rows = 0
        for run in runs:
            self._log_scene(run.label)
            self._log_series_styles(run, several)
        self.rec.flush()

    # ------------------------------------------------------------------ static
    def _panel_contents(self) -> list[tuple[str, list[str]]]:
        panels = []
        placed = set()
        for title, cols in self.scenario.panels(self.lab):
            cols = [c for c in cols if c in self.units]
            if cols:
                panels.append((title, cols))
                placed.update(cols)
        rest = [c for c in self.columns if c not in placed]
        for group in GROUPS:
            cols = [c for c in rest if c.startswith(group + ".")]
            if cols:
                panels.append((group, cols))
        return panels

    def _blueprint(self, lines: list[Line], duration: float | None = None) -> rrb.Blueprint:
        # The whole run on the time axis (rerun otherwise shows a window around the cursor).
        axis = None
        if duration is not None:
            axis = rrb.TimeAxis(
                view_range=rrb.TimeRange(
                    start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
                    end=rrb.TimeRangeBoundary.absolute(seconds=duration),
                )
            )
        views = []
        for title, cols in self._panels:
            contents = [signal_entity(c, run.label) for c in cols for run in self.runs if c in run.units]
            contents += [f"/signals/guide/{line.name}" for line in lines if line.signal in cols]
            views.append(rrb.TimeSeriesView(name=title, origin="/signals", contents=contents, axis_x=axis))
        series: Any = rrb.Vertical(*views, name="signals") if len(views) <= 6 else rrb.Grid(*views, name="signals")
        extra = self.lab.presentation.extra_views() if len(self.runs) == 1 else []
        if extra:
            # Views on other timelines (a frequency response) get tabs of their own, not empty panels.
            series = rrb.Tabs(series, *extra)
        layout: Any = series
        if self.model is not None:
            scenes = [rrb.Spatial3DView(name=run.title or "scene", origin=world_entity(run.label)) for run in self.runs]
            scene: Any = scenes[0] if len(scenes) == 1 else rrb.Vertical(*scenes)
            layout = rrb.Horizontal(scene, series, column_shares=[1, 1])
        # Seconds, not sample numbers, on the time axis.
        return rrb.Blueprint(
            layout,
            rrb.TimePanel(timeline="sim_time", state="collapsed"),
            rrb.BlueprintPanel(state="collapsed"),
            rrb.SelectionPanel(state="collapsed"),
        )

    def _log_scene(self, run: str | None) -> None:
        m = self.model
        if m is None:
            return
        root = world_entity(run)
        self.rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for geom in range(m.ngeom):
            if m.geom_rgba[geom][3] == 0:
                continue
            archetype = _geom_archetype(m, geom)
            if archetype is None:
                continue
            body = m.geom_bodyid[geom]
            parent = root if body == 0 else body_entity(m, body, run)
            entity = f"{parent}/{m.geom(geom).name or f'geom{geom}'}"
            self.rec.log(
                entity,
                rr.Transform3D(translation=m.geom_pos[geom], quaternion=_xyzw(m.geom_quat[geom])),
                archetype,
                static=True,
            )

    def _log_series_styles(self, run: RunLayout, several: bool) -> None:
        color = RUN_COLORS[self.runs.index(run) % len(RUN_COLORS)] if several else None
        for column, unit in run.units.items():
            group, _, name = column.partition(".")
            label = (f"{run.title}: " if several else "") + f"{group} {name}" + (f" [{unit}]" if unit else "")
            style = rr.SeriesLines(names=[label]) if color is None else rr.SeriesLines(names=[label], colors=[color])
            self.rec.log(signal_entity(column, run.label), style, rr.AnyValues(unit=unit or "1"), static=True)

    # ----------------------------------------------------------------- per block
    def _indexes(self, traj: Trajectory, start: int, stop: int):
        # Fresh arrays: rerun keeps references to what it is given.
        return [
            rr.TimeColumn("step", sequence=np.arange(start, stop, dtype=np.int64)),
            rr.TimeColumn("sim_time", duration=np.array(traj.time[start:stop], dtype=np.float64)),
        ]

    def append(self, traj: Trajectory, start: int, stop: int, run: str | None = None) -> None:
        """Send rows ``start:stop`` of every column of ``run`` (the only one by default) and its poses, then flush."""
        if stop <= start or self._closed:
            return
        for column in traj.keys():
            if column == "time":
                continue
            values = np.array(traj[column][start:stop], dtype=np.float64)
            self.rec.send_columns(
                signal_entity(column, run),
                indexes=self._indexes(traj, start, stop),
                columns=rr.Scalars.columns(scalars=values),
            )
        self._append_poses(traj, start, stop, run)
        self.rows += stop - start
        if len(self.runs) == 1:
            self.lab.presentation.record_block(self.rec, traj, start, stop)
        self.rec.flush()

    def _append_poses(self, traj: Trajectory, start: int, stop: int, run: str | None) -> None:
        m, d = self.model, self._kinematics
        if m is None or d is None or m.nbody <= 1:
            return
        # The scene is drawn at no more than FRAME_RATE frames per second: the
        # eye needs no more, and the time series keep every sample.
        stride = max(1, round(1.0 / (FRAME_RATE * traj.sample_time)))
        rows = np.arange(start + (-start) % stride, stop, stride)
        if rows.size == 0:
            return
        states = traj.values("state")[rows, : m.nq]
        positions = np.empty((rows.size, m.nbody, 3))
        quaternions = np.empty((rows.size, m.nbody, 4))
        for row, qpos in enumerate(states):
            d.qpos[:] = qpos
            mujoco.mj_kinematics(m, d)
            positions[row] = d.xpos
            quaternions[row] = d.xquat
        quaternions = _xyzw(quaternions)
        indexes = [
            rr.TimeColumn("step", sequence=rows.astype(np.int64)),
            rr.TimeColumn("sim_time", duration=np.array(traj.time[rows], dtype=np.float64)),
        ]
        for body in range(1, m.nbody):
            self.rec.send_columns(
                body_entity(m, body, run),
                indexes=indexes,
                columns=rr.Transform3D.columns(translation=positions[:, body], quaternion=quaternions[:, body]),
            )

    # ------------------------------------------------------------------ the end
    def _log_guides(self, t_end: float, sample_time: float) -> list[Line]:
        # Lines beside a column no run has (another controller's signals) are left out.
        guide_lines = [
            line
            for line in self.scenario.lines(self.lab)
            if line.signal in self.units and line.start < t_end and (line.stop is None or line.stop > line.start)
        ]
        for line in guide_lines:
            entity = f"/signals/guide/{line.name}"
            unit = self.units.get(line.signal, "")
            self.rec.log(
                entity,
                rr.SeriesLines(names=[f"bound: {line.name}"], colors=[[200, 60, 60]], widths=[1.0]),
                rr.AnyValues(unit=unit or "1"),
                static=True,
            )
            stop = t_end if line.stop is None else min(line.stop, t_end)
            times = np.array([line.start, stop], dtype=np.float64)
            steps = np.clip(np.round(times / sample_time), 0, None).astype(np.int64)
            self.rec.send_columns(
                entity,
                indexes=[rr.TimeColumn("step", sequence=steps), rr.TimeColumn("sim_time", duration=times)],
                columns=rr.Scalars.columns(scalars=np.full(2, line.value, dtype=np.float64)),
            )
        return guide_lines

    def finish(self, traj: Trajectory, spec: list[SpecRow], episode: Episode) -> None:
        """Draw the spec's bounds and the lab's lines, store the spec table and the final blueprint, close."""
        if self._closed:
            return
        t_end = float(traj.time[-1]) if len(traj) else 0.0
        guide_lines = self._log_guides(t_end, traj.sample_time)
        lines = ["| metric | value | bound | passed |", "|---|---|---|---|"]
        for row in spec:
            unit = f" {row.unit}" if row.unit else ""
            lines.append(
                f"| {row.name} | {row.value:.5g}{unit} | {row.sense} {row.bound:g}{unit} | "
                f"{'yes' if row.passed else 'NO'} |"
            )
        self.rec.log("/spec", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), static=True)
        self.scenario.record_final(self.lab, self.rec, traj, episode)
        _send_blueprint(self.rec, self._blueprint(guide_lines, t_end if len(traj) else None), make_active=True)
        self.close()

    def finish_runs(self, trajectories: Sequence[Trajectory], specs: Sequence[Sequence[SpecRow]]) -> None:
        """:meth:`finish` for a recording of several runs: one spec table with a column per run."""
        if self._closed:
            return
        t_end = max((float(t.time[-1]) for t in trajectories if len(t)), default=0.0)
        guide_lines = self._log_guides(t_end, min(t.sample_time for t in trajectories))
        header = " | ".join(run.title for run in self.runs)
        lines = [f"| metric | bound | {header} |", "|---|---|" + "---|" * len(self.runs)]
        for rows in zip(*specs, strict=True):
            unit = f" {rows[0].unit}" if rows[0].unit else ""
            cells = " | ".join(f"{row.value:.5g}{unit} {'pass' if row.passed else 'FAIL'}" for row in rows)
            lines.append(f"| {rows[0].name} | {rows[0].sense} {rows[0].bound:g}{unit} | {cells} |")
        self.rec.log("/spec", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), static=True)
        _send_blueprint(self.rec, self._blueprint(guide_lines, t_end), make_active=True)
        self.close()

    def close(self) -> None:
        """End the recording: into place when it holds samples, discarded (the old file kept) when it holds none.

        A run that completed, failed its spec, diverged, raised or was interrupted after its first sample
        ends here with its recording in place; one that never produced a sample leaves no trace.
        """
        if self._closed:
            return
        self._closed = True
        self.rec.flush()
        self.rec.disconnect()
        _release(self)
        if self.partial is None or self.path is None:
            return
        if self.rows == 0:
            self._remove_partial()
            return
        try:
            os.replace(self.partial, self.path)  # atomic: a reader sees the old file or the new one, whole
        except OSError as exc:
            raise ReglabError(
                f"cannot move the recording into place at {str(self.path)!r} ({exc.strerror}); it is in "
                f"{str(self.partial)!r}"
            ) from None
        self.partial = None

    def _remove_partial(self) -> None:
        if self.partial is not None:
            self.partial.unlink(missing_ok=True)
            self.partial = None
