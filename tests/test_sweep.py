"""reglab sweep and reglab.sweep: members, their table, the summary, the picture, the executors."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest

import reglab
from reglab.cli.commands import main
from reglab.model.registry import lab_names, load_lab
from reglab.sweeps.study import CONFIRM_ABOVE, sweep

# Every registered lab with a MuJoCo model, swept on two values of the knob its task declares.
MUJOCO_LABS = [name for name in lab_names() if load_lab(name).model is not None]


@pytest.mark.parametrize("lab", MUJOCO_LABS)
def test_the_command_sweeps_every_mujoco_lab_and_each_row_is_its_single_run(lab, capsys, tmp_path):
    tuning = load_lab(lab).task.tuning
    assert tuning is not None, f"lab {lab} declares no tuning to sweep"
    name, lo, hi = tuning.parameter, tuning.low, tuning.high
    out = tmp_path / "results.csv"
    assert main(["sweep", lab, "--grid", f"{name}={lo}:{hi}:2", "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["members"] == 2 and result["axes"] == {name: [lo, hi]}
    for row in result["rows"]:
        alone = reglab.run(lab, overrides={name: row[name]}, seed=row["seed"])
        assert row["passed"] == alone.passed
        for metric, value in alone.metrics.items():
            got = float(row[metric])  # JSON writes inf and nan as text
            assert got == value or (math.isnan(got) and math.isnan(value)), (metric, got, value)
    with open(out, newline="") as f:
        assert [float(r[name]) for r in csv.DictReader(f)] == [lo, hi]


def test_grid_random_plant_axes_and_seeds_make_the_members_a_user_expects():
    result = sweep(
        "pendulum",
        grid={"q_theta": (500.0, 1500.0, 3)},
        random={"plant.m": (0.9, 1.1)},
        samples=2,
        seeds=2,
        seed=5,
        duration=1.0,
    )
    assert len(result.rows) == 3 * 2 * 2
    assert [r["member"] for r in result.rows] == list(range(12))
    assert sorted({r["q_theta"] for r in result.rows}) == [500.0, 1000.0, 1500.0]
    masses = sorted({r["plant.m"] for r in result.rows})
    assert len(masses) == 2 and all(0.9 <= m <= 1.1 for m in masses)
    assert {r["seed"] for r in result.rows} == {5, 6}
    # The same seed draws the same plant; another seed others.
    again = sweep("pendulum", random={"plant.m": (0.9, 1.1)}, samples=2, seed=5, duration=1.0)
    assert sorted({r["plant.m"] for r in again.rows}) == masses
    other = sweep("pendulum", random={"plant.m": (0.9, 1.1)}, samples=2, seed=6, duration=1.0)
    assert sorted({r["plant.m"] for r in other.rows}) != masses
    # plant.m is the true plant only: the controller is designed for the nominal mass.
    row = result.rows[-1]
    alone = reglab.run(
        "pendulum", overrides={"q_theta": row["q_theta"]}, plant={"m": row["plant.m"]}, seed=row["seed"], duration=1.0
    )
    assert {k: row[k] for k in alone.metrics} == alone.metrics


def test_the_table_the_summary_and_the_pictures(tmp_path):
    result = sweep("dc_motor", grid={"kp": (8.0, 32.0, 5), "ki": (8.0, 64.0, 3)})
    assert 0 < result.pass_rate < 1  # a grid wide enough to fail somewhere, or the picture says nothing
    parquet, table = result.write(tmp_path / "r.parquet"), result.to_arrow()
    assert pq.read_table(parquet).to_pylist() == table.to_pylist()
    assert table.num_rows == 15 and table.column_names[:4] == ["member", "kp", "ki", "seed"]
    text = result.summary()
    passed = sum(r["passed"] for r in result.rows)
    assert f"passed: {passed}/15" in text and "best members" in text
    for row in result.spread():
        values = [r[row["metric"]] for r in result.rows if math.isfinite(r[row["metric"]])]  # inf: never settled
        assert row["min"] == pytest.approx(min(values)) and row["max"] == pytest.approx(max(values))
    best = result.best(1)[0]
    assert best["margin"] == max(r["margin"] for r in result.rows)
    # Margin: the worst row's distance to its bound, relative to the bound; >= 0 exactly when the member passes.
    for r in result.rows:
        assert (r["margin"] >= 0) == r["passed"]
    pictures = [
        result,
        sweep("dc_motor", grid={"kp": (2.0, 40.0, 3)}),
        sweep("dc_motor", random={"kp": (2.0, 40.0), "ki": (1.0, 64.0)}, samples=4),
        sweep("dc_motor", seeds=3),
    ]
    for k, each in enumerate(pictures):
        path = each.plot(tmp_path / f"sweep{k}.png")
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_two_worker_processes_give_the_same_rows_as_one():
    grid = {"kp": (8.0, 24.0, 3)}
    one = sweep("dc_motor", grid=grid, seeds=2)
    two = sweep("dc_motor", grid=grid, seeds=2, workers=2, chunk=2)
    assert two.rows == one.rows


def test_a_sweep_beyond_the_confirmation_size_needs_confirming():
    n = math.isqrt(CONFIRM_ABOVE) + 1
    with pytest.raises(reglab.ReglabError, match="confirm with --yes"):
        sweep("pendulum", grid={"q_theta": (1.0, 2.0, n), "q_omega": (1.0, 2.0, n)})


def test_members_that_fail_are_rows_with_their_errors():
    # m = 1.5 kg breaks the parallel-axis bound of the pendulum's J: that member is refused when it is made.
    result = sweep("pendulum", grid={"m": (1.0, 1.5, 2)})
    ok, refused = result.rows
    assert ok["error"] is None and np.isfinite(ok["margin"])
    assert "parallel-axis" in refused["error"] and not refused["passed"] and math.isnan(refused["margin"])
    assert "stopped by an error" in result.summary() and "member #1" in result.summary()


def test_a_script_that_sweeps_with_workers_at_import_gets_one_line_saying_what_to_do(tmp_path):
    # Each worker process imports the script first (spawn): unguarded, the sweep would start again in
    # every worker.  The workers stop with one line, and the script's sweep fails with the remedy.
    import subprocess
    import sys

    script = tmp_path / "unguarded.py"
    script.write_text('import reglab\nreglab.sweep("dc_motor", seeds=2, workers=2, duration=0.05)\nprint("done")\n')
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert done.returncode != 0 and "done" not in done.stdout
    assert 'if __name__ == "__main__":' in done.stderr.splitlines()[-1]
    assert done.stderr.splitlines()[-1].startswith("reglab.errors.ReglabError: a sweep worker process ended")
    assert "bootstrapping" not in done.stderr  # multiprocessing's own page of advice is not shown
