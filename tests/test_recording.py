"""rerun recordings, read back from the file: entities, columns, rows, units, poses, blueprint, crash-safety."""

from __future__ import annotations

import collections
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest
from rerun.chunk import RrdReader

import reglab
from reglab.recording.recorder import body_entity
from reglab.simulation.run import FLUSH_EVERY


def rows_per_entity(path) -> collections.Counter:
    counts = collections.Counter()
    for chunk in RrdReader(str(path)).stream():
        if not chunk.is_static:
            counts[chunk.entity_path] += chunk.num_rows
    return counts


def column_values(path, entity: str, component: str, index: str = "step"):
    """(index values, component values) of every non-static row of ``entity``, sorted by index."""
    steps, values = [], []
    for chunk in RrdReader(str(path)).stream():
        if chunk.entity_path != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        col = next(n for n in names if n.endswith(component))
        idx = next(n for n in names if n == index or n.endswith(":" + index) or n == f"{index}")
        steps.extend(batch.column(idx).to_pylist())
        values.extend(batch.column(col).to_pylist())
    order = np.argsort(steps, kind="stable")
    return np.asarray(steps)[order], [values[i] for i in order]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "pendulum.rrd"
    result = reglab.run("pendulum", seed=0, out=path)
    return path, result


def test_entities_columns_and_row_counts(recorded):
    path, result = recorded
    n = len(result.trajectory)
    schema = RrdReader(str(path)).store().schema()
    entities = set(schema.entity_paths())
    for column in result.trajectory.keys():
        if column == "time":
            continue
        group, _, name = column.partition(".")
        assert f"/signals/{group}/{name}" in entities
    assert {"/world/pole", "/world/pole/rod", "/spec"} <= entities
    assert {"/signals/guide/peak_torque_upper", "/signals/guide/settling_time_theta_1_lower"} <= entities
    assert {"step", "sim_time"} <= set(schema.column_names())
    counts = rows_per_entity(path)
    assert counts["/signals/state/theta"] == n
    assert counts["/signals/input/torque"] == n
    assert counts["/world/pole"] == n


def test_series_carry_values_and_units(recorded):
    path, result = recorded
    steps, values = column_values(path, "/signals/state/theta", "Scalars:scalars")
    assert np.array_equal(steps, np.arange(len(result.trajectory)))
    assert np.allclose(np.concatenate(values), result.trajectory["state.theta"], rtol=0, atol=0)
    names = {}
    for chunk in RrdReader(str(path)).stream():
        if chunk.is_static and chunk.entity_path.startswith("/signals/"):
            batch = chunk.to_record_batch()
            for col in batch.schema.names:
                if col == "unit" or col.endswith(":unit"):
                    names[chunk.entity_path] = batch.column(col).to_pylist()[0]
    assert names["/signals/state/theta"] == ["rad"]
    assert names["/signals/input/torque"] == ["N m"]
    assert names["/signals/state/theta_dot"] == ["rad/s"]


def test_body_positions_match_mujoco(recorded):
    path, result = recorded
    lab = reglab.load_lab("pendulum")
    m = lab.model
    d = mujoco.MjData(m)
    _steps, translations = column_values(path, body_entity(m, 1), "Transform3D:translation")
    thetas = result.trajectory["state.theta"]
    for i in (0, 1, 250, 400, len(thetas) - 1):
        d.qpos[0] = thetas[i]
        mujoco.mj_forward(m, d)
        assert np.allclose(translations[i][0], d.xpos[1], atol=1e-6)
    # Orientation: the rod's tip from the recorded quaternion (xyzw) is MuJoCo's site position.
    _, quats = column_values(path, body_entity(m, 1), "Transform3D:quaternion")
    x, y, z, w = quats[400][0]
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    d.qpos[0] = thetas[400]
    mujoco.mj_forward(m, d)
    assert np.allclose(rot @ [0, 0, 2.0], d.site_xpos[0], atol=1e-5)


def test_blueprint_is_stored(recorded):
    path, _ = recorded
    reader = RrdReader(str(path))
    blueprints = list(reader.blueprints())
    assert blueprints, "the file carries a default blueprint"


def test_bounds_are_drawn_at_the_spec_values(recorded):
    path, result = recorded
    _, values = column_values(path, "/signals/guide/peak_torque_upper", "Scalars:scalars")
    bound = next(r.bound for r in result.spec if r.name == "peak_torque")
    assert np.allclose(np.concatenate(values), bound)


def test_tank_recording_draws_the_water_and_the_observer_response(tmp_path):
    path = tmp_path / "tanks.rrd"
    result = reglab.run("tanks", out=path)
    counts = rows_per_entity(path)
    for i in range(1, 5):
        assert counts[f"/world/water{i}"] == len(result.trajectory)
    assert counts["/signals/derived/pump1_flow"] == len(result.trajectory)
    assert counts["/observer_frequency_response/y1_to_x1"] == 200
    # The water's height is the level, drawn at one tank height per tank_height.
    _, half = column_values(path, "/world/water1", "Boxes3D:half_sizes")
    scale = 1.0 / result.params["tank_height"]
    assert np.allclose([h[0][2] * 2 for h in half], result.trajectory["state.x1"] * scale, rtol=1e-6, atol=1e-7)


def test_diverged_run_keeps_what_was_recorded(tmp_path):
    class Unstable:
        def step(self, t, y, r):
            return 20.0 if y[0] > 0 else -20.0

    path = tmp_path / "diverged.rrd"
    lab = reglab.load_lab("pendulum", "thesis", {"noise_width": 0.0})
    with pytest.raises(reglab.DivergenceError) as info:
        reglab.run(lab, controller=Unstable(), duration=100.0, out=path)
    kept = len(info.value.trajectory)
    assert rows_per_entity(path)["/signals/state/theta"] == kept > 0


RERUN = Path(sys.executable).with_name("rerun")


def _readable_rows(path: Path) -> int:
    """Rows of the pendulum's angle a partly written file holds (0 while it cannot be read yet)."""
    try:
        return rows_per_entity(path)["/signals/state/theta"]
    except Exception:  # not there yet, or ending mid-message: the writer is still at it
        return 0


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_a_killed_run_leaves_its_partial_file_readable_beside_the_untouched_old_one(tmp_path, recorded):
    old, _ = recorded
    path = tmp_path / "killed.rrd"
    path.write_bytes(old.read_bytes())
    before = path.read_bytes()
    script = textwrap.dedent(f"""
        import reglab
        reglab.run("pendulum", out={str(path)!r}, duration=20000.0)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script])
    try:
        # Killed once the partial file holds two flushed blocks: triggered by what the file holds, however
        # slowly the machine runs (the bound only turns a hung run into a failure instead of a hang).
        deadline = time.monotonic() + 600
        partial = None
        while proc.poll() is None and time.monotonic() < deadline:
            found = sorted(tmp_path.glob("killed.partial-*.rrd"))
            if found and _readable_rows(found[0]) >= 2 * FLUSH_EVERY:
                partial = found[0]
                break
            time.sleep(0.05)
        assert partial is not None, "the run never flushed two blocks"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    assert path.read_bytes() == before  # the old recording, untouched
    # The kill may land mid-write, cutting the last message: rerun's own repair keeps every whole one.
    repaired = tmp_path / "repaired.rrd"
    fix = subprocess.run(
        [str(RERUN), "rrd", "optimize", str(partial), "-o", str(repaired)], capture_output=True, text=True, timeout=120
    )
    assert fix.returncode == 0, fix.stderr[-1000:]
    rows = rows_per_entity(repaired)["/signals/state/theta"]
    assert rows >= 2 * FLUSH_EVERY and rows % FLUSH_EVERY == 0


def test_two_runs_writing_one_path_each_write_a_whole_file_and_the_later_wins(tmp_path):
    path = tmp_path / "both.rrd"
    script = 'import sys, reglab; reglab.run("pendulum", seed=int(sys.argv[1]), out=sys.argv[2])'
    procs = [subprocess.Popen([sys.executable, "-c", script, str(seed), str(path)]) for seed in (1, 2)]
    assert [p.wait(timeout=300) for p in procs] == [0, 0]
    verify = subprocess.run([str(RERUN), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stderr[-1000:]
    assert rows_per_entity(path)["/signals/state/theta"] == 1401  # one whole run, not two mixed
    assert not list(tmp_path.glob("*.partial-*"))


def test_a_run_that_fails_before_its_first_sample_leaves_the_old_recording(tmp_path, recorded):
    old, _ = recorded
    path = tmp_path / "kept.rrd"
    path.write_bytes(old.read_bytes())

    class Silent:
        def step(self, t, y, r):
            return None  # the wrong interface, found at the first sample

    with pytest.raises(reglab.ControllerError, match="returned None"):
        reglab.run("pendulum", controller=Silent(), out=path)
    assert path.read_bytes() == old.read_bytes()
    assert not list(tmp_path.glob("*.partial-*"))


def test_an_interrupted_run_keeps_what_was_simulated(tmp_path):
    class Interrupts:
        def step(self, t, y, r):
            if t >= 3.0:
                raise KeyboardInterrupt  # what Ctrl-C (or SIGTERM, from the command line) does mid-run
            return 0.0

    path = tmp_path / "interrupted.rrd"
    with pytest.raises(KeyboardInterrupt):
        reglab.run("pendulum", controller=Interrupts(), out=path)
    verify = subprocess.run([str(RERUN), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stderr[-1000:]
    assert rows_per_entity(path)["/signals/state/theta"] == 300  # t = 0 .. 2.99 s at 100 Hz
    assert not list(tmp_path.glob("*.partial-*"))


def test_recorded_runs_in_one_process_do_not_grow(tmp_path):
    """rerun never frees a stream by itself: reglab releases each one (see recording._release)."""
    script = textwrap.dedent(f"""
        import gc, os, reglab
        def rss():
            return int(open("/proc/self/statm").read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
        def threads():
            return len(os.listdir("/proc/self/task"))
        for _ in range(3):  # warm-up: imports, caches, the process's one blueprint stream
            reglab.run("pendulum", duration=2.0, out={str(tmp_path / "warm.rrd")!r})
        gc.collect()
        count, sizes = threads(), []
        for _ in range(45):
            reglab.run("pendulum", duration=2.0, out={str(tmp_path / "run.rrd")!r})
            gc.collect()
            sizes.append(rss())
        # The allocator hands memory back in steps of about 2 MiB, so the resident size saws up and down
        # by that much from run to run: compare the floors of the first and last 15 runs, 30 runs apart.
        print((min(sizes[-15:]) - min(sizes[:15])) / 30, threads() - count)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    per_run, threads = done.stdout.split()
    # Before the release each run kept ~2.1 MiB and 6 threads; after it, ~0.01 MiB and none.
    assert int(threads) == 0
    assert float(per_run) < 256 * 1024, f"{float(per_run) / 2**20:.2f} MiB per recorded run"
