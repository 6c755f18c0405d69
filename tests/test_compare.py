"""``reglab compare``: two controllers, the same scenario and noise, one table and one recording."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

import reglab
from reglab.cli.commands import main
from reglab.teaching.compare import compare

SOLUTION = Path(__file__).parent / "solutions" / "pendulum" / "observer.py"
THEIRS = f"{SOLUTION}:MyObserverFeedback"


def scalars(path: Path, entity: str) -> np.ndarray:
    """The samples of one scalar entity of a recording, in time order."""
    values = []
    for chunk in RrdReader(str(path)).stream():
        if chunk.entity_path != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        column = next(n for n in batch.schema.names if n.endswith("Scalars:scalars"))
        steps = batch.column("step").to_numpy()
        data = pa.array(batch.column(column)).flatten().to_numpy(zero_copy_only=False)
        values.append((steps, data))
    steps = np.concatenate([s for s, _ in values])
    data = np.concatenate([d for _, d in values])
    return data[np.argsort(steps, kind="stable")]


def test_both_runs_are_the_runs_reglab_run_makes_with_the_same_seed(tmp_path):
    result = compare("pendulum", "default", THEIRS, seed=2, out=tmp_path / "both.rrd")
    alone = [reglab.run("pendulum", seed=2), reglab.run("pendulum", seed=2, controller=THEIRS)]
    for compared, single in zip(result.runs, alone, strict=True):
        assert compared.metrics == single.metrics
        np.testing.assert_array_equal(compared.trajectory["state.theta"], single.trajectory["state.theta"])
    # The same noise for both: the measured angle differs only by what the controllers did.
    a, b = result.runs
    np.testing.assert_array_equal(a.trajectory["output.theta"][0], b.trajectory["output.theta"][0])
    table = result.table()
    assert "a: ObserverStateFeedback" in table and "b: MyObserverFeedback" in table
    assert table.count("pass") == 8  # four spec rows, two runs, all passing


def test_the_recording_holds_both_runs_in_the_same_panels(tmp_path):
    out = tmp_path / "both.rrd"
    result = compare("pendulum", "default", THEIRS, out=out)
    for label, run in zip(("a", "b"), result.runs, strict=True):
        np.testing.assert_allclose(scalars(out, f"/signals/state/theta/{label}"), run.trajectory["state.theta"])
        np.testing.assert_allclose(scalars(out, f"/signals/input/torque/{label}"), run.trajectory["input.torque"])
    paths = {chunk.entity_path for chunk in RrdReader(str(out)).stream()}
    assert any(p.startswith("/world/a/") for p in paths) and any(p.startswith("/world/b/") for p in paths)
    assert any(p.startswith("/signals/guide/") for p in paths)  # the spec's bounds, once for both
    assert "/signals/state/theta" not in paths  # no single-run entity left beside the two


def test_cli_compare_prints_the_table_and_json(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["compare", "pendulum", "default", THEIRS]) == 0
    out = capsys.readouterr().out
    assert "a: ObserverStateFeedback" in out
    assert (tmp_path / "runs" / "pendulum-default-vs-MyObserverFeedback.rrd").is_file()
    assert main(["compare", "dc_motor", "default", "default", "--no-record", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["runs"]) == {"a", "b"}
    assert data["runs"]["a"]["metrics"] == data["runs"]["b"]["metrics"]
    assert data["recording"] is None


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["compare", "pendulum", "default", "nowhere.py:X"], "nowhere.py"),
        (["compare", "pendulum", "default", "default", "--out", "x.txt"], "must end in .rrd"),
        (["compare", "pendulum", "default", "default", "--scenario", "nope"], "nope"),
    ],
)
def test_bad_input_is_one_line_and_nothing_is_recorded(argv, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists() and not list(tmp_path.glob("*.rrd"))
