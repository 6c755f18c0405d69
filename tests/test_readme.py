"""The README's examples run as written."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import reglab

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_readme_controller_and_script_run(tmp_path):
    controller, script, design = python_blocks()[:3]
    (tmp_path / "my_ctrl.py").write_text(controller)
    (tmp_path / "script.py").write_text(script)
    (tmp_path / "design.py").write_text(design)
    out = subprocess.run([sys.executable, "script.py"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert re.search(r"^\s+spec\s+PASS$", out.stdout, re.M), out.stdout
    assert (tmp_path / "runs" / "mine.rrd").is_file()
    out = subprocess.run([sys.executable, "design.py"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "32.6385" in out.stdout and "32.9702" in out.stdout


def test_readme_controller_passes_the_spec_under_both_parameter_sets(tmp_path, monkeypatch):
    (tmp_path / "my_ctrl.py").write_text(python_blocks()[0])
    monkeypatch.syspath_prepend(str(tmp_path))
    from my_ctrl import MyController

    for params in ("thesis", "physical"):
        result = reglab.run("pendulum", params=params, controller=MyController)
        assert result.passed, result.table()


def test_readme_commands_exist():
    text = README.read_text()
    assert "make demo" in text and "make test" in text
    assert "rerun runs/pendulum.rrd" in text


def test_the_sweep_pages_first_sweep_runs_as_written(tmp_path, monkeypatch, capsys):
    import shlex

    from reglab.cli.commands import main

    block = (README.parent / "docs" / "sweeps.md").read_text()
    line = next(line for line in block.splitlines() if line.startswith("reglab sweep dc_motor"))
    monkeypatch.chdir(tmp_path)
    assert main(shlex.split(line)[1:]) == 0
    out = capsys.readouterr().out
    assert "dc_motor / step: 60 members (5 kp x 3 ki; 4 seeds)" in out
    assert (tmp_path / "dc.parquet").stat().st_size > 0 and (tmp_path / "dc.png").stat().st_size > 0


def test_the_readmes_grading_and_sweeping_commands_run_on_its_controller(tmp_path, monkeypatch, capsys):
    import shlex

    from reglab.cli.commands import main

    (tmp_path / "my_ctrl.py").write_text(python_blocks()[0])
    monkeypatch.chdir(tmp_path)
    text = README.read_text()
    block = text[text.index("## Grade it, sweep it") :]
    block = block[block.index("```sh\n") + 6 : block.index("```", block.index("```sh\n") + 6)]
    lines = [shlex.split(line, comments=True) for line in block.splitlines() if line.strip()]
    assert [words[1] for words in lines] == ["check", "compare", "sweep", "linearize"]
    for words in lines:
        assert main(words[1:]) in (0, 1), words  # 1: ran, and the spec failed somewhere
    out = capsys.readouterr().out
    assert "controller MyController, 10 variations" in out and "a: ObserverStateFeedback" in out
    assert (tmp_path / "runs" / "sweep.png").stat().st_size > 0 and "transmission zeros" in out
