"""``reglab grade``: every submission in its own process; a loop, a crash, an exit or a memory hog is its own result."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from reglab.cli.commands import main

SUBMISSIONS = Path(__file__).resolve().parent / "data" / "submissions"


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    out = tmp_path_factory.mktemp("grades") / "grades.csv"
    code = main(["grade", "dc_motor", str(SUBMISSIONS), "--variations", "2", "--timeout", "8", "--out", str(out)])
    with out.open() as handle:
        return code, {row["submission"]: row for row in csv.DictReader(handle)}


def test_every_submission_gets_a_row_and_only_the_good_one_passes(graded):
    code, rows = graded
    assert code == 0  # the grading itself completed
    assert set(rows) == {p.name for p in SUBMISSIONS.glob("*.py")}
    assert [name for name, row in rows.items() if row["passed"] == "True"] == ["good.py"]
    assert all(row["task"] == "step" for row in rows.values())
    good, weak = rows["good.py"], rows["weak.py"]
    assert good["pass_fraction"] == "1" and good["steady_state_error_pass_fraction"] == "1" and not good["error"]
    assert (
        weak["passed"] == "False"
        and weak["overshoot_pass_fraction"] == "1"
        and weak["steady_state_error_pass_fraction"] == "0"
    )


@pytest.mark.parametrize(
    ("name", "words"),
    [
        ("loop.py", "timed out after 8 s"),
        ("crash.py", "crashed (signal 6)"),
        ("leaves.py", "failed to import: SystemExit: 3 (leaves.py line 3)"),
        ("hog.py", "MemoryError"),
        ("raises.py", "raised RuntimeError: my bug at t = 0 s (raises.py line 3)"),
    ],
)
def test_a_misbehaving_submission_is_recorded_and_the_others_go_on(graded, name, words):
    _, rows = graded
    assert rows[name]["passed"] == "False" and words in rows[name]["error"]


def test_json_grades_and_a_chosen_class(tmp_path, capsys):
    folder = tmp_path / "two"
    folder.mkdir()
    shutil.copy(SUBMISSIONS / "good.py", folder / "pair.py")
    (folder / "pair.py").write_text((folder / "pair.py").read_text() + "\n\nclass Also(Good):\n    pass\n")
    out = tmp_path / "grades.json"
    code = main(["grade", "dc_motor", str(folder), "--variations", "1", "--out", str(out)])
    grades = json.loads(out.read_text())
    assert (
        code == 0 and grades[0]["passed"] is False and "defines 2 controller classes (Good, Also)" in grades[0]["error"]
    )
    capsys.readouterr()
    code = main(["grade", "dc_motor", str(folder), "--class", "Also", "--variations", "1", "--out", str(out), "--json"])
    printed = json.loads(capsys.readouterr().out)
    assert code == 0 and printed["grades"][0]["passed"] is True and json.loads(out.read_text()) == printed["grades"]


def test_bad_grading_input_is_refused_before_anything_runs(tmp_path, capsys):
    assert main(["grade", "dc_motor", str(tmp_path / "none")]) == 2
    assert "does not exist or is not a folder" in capsys.readouterr().err
    assert main(["grade", "dc_motor", str(tmp_path)]) == 2
    assert "holds no .py files" in capsys.readouterr().err
    assert main(["grade", "dc_motor", str(SUBMISSIONS), "--task", "nope"]) == 2
    assert "unknown scenario 'nope' for lab dc_motor" in capsys.readouterr().err
    assert main(["grade", "dc_motor", str(SUBMISSIONS), "--out", str(tmp_path / "g.txt")]) == 2
    assert "must be a file ending in .csv or .json" in capsys.readouterr().err
