"""docs/writing-a-lab.md, done: its files built in a folder outside the repository, its commands run there.

The page's code blocks that start with ``# file: NAME`` (``<!-- file: NAME -->`` in XML) are the lab's
files, in the page's order; its shell block's ``reglab`` lines are the commands a reader types.  Each
runs here as written, on the lab given as ``FILE.py``; the printed table the page shows is the one the
run prints; and the numbers the page quotes are checked against python-control and the analytic model.
Then the same lab is registered by an entry point, as an installed package registers it.
"""

from __future__ import annotations

import json
import re
import shlex
import sys
import tomllib
from pathlib import Path

import control
import numpy as np
import pytest

import reglab
from reglab.cli.commands import main
from reglab.model.registry import lab_class, lab_names, lab_reference

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "writing-a-lab.md"
TEXT = PAGE.read_text(encoding="utf-8")


def page_files() -> dict[str, str]:
    """The files the page builds, each the concatenation of its blocks."""
    files: dict[str, str] = {}
    for body in re.findall(r"```\w+\n(.*?)```", TEXT, re.S):
        first, _, rest = body.partition("\n")
        marked = re.match(r"(?:#|<!--) file: (\S+?)(?: -->)?$", first)
        if marked:
            name = marked.group(1)
            files[name] = files[name] + "\n\n" + rest if name in files else rest
    return files


def page_commands() -> list[list[str]]:
    """The ``reglab ...`` lines of the page's shell blocks, as argument lists (comments dropped)."""
    out = []
    for body in re.findall(r"```sh\n(.*?)```", TEXT, re.S):
        for line in body.splitlines():
            words = shlex.split(line, comments=True)
            if words and words[0] == "reglab":
                out.append(words[1:])
    return out


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    where = tmp_path_factory.mktemp("my_lab")
    assert not where.resolve().is_relative_to(ROOT)
    for name, body in page_files().items():
        (where / name).write_text(body, encoding="utf-8")
    return where


def test_the_page_builds_one_mjcf_file_one_lab_module_and_a_controller():
    assert sorted(page_files()) == ["mass_spring.py", "mass_spring.xml", "my_controller.py"]


def test_every_command_of_the_page_runs_on_the_lab_given_as_a_file(folder, monkeypatch, capsys):
    monkeypatch.chdir(folder)
    commands = page_commands()
    assert [c[0] for c in commands] == ["list", "run", "plot", "linearize", "check", "sweep", "check"]
    printed = {}
    for args in commands:
        assert args[1] == "mass_spring.py"
        assert main(args) == 0, args
        printed[" ".join(args)] = capsys.readouterr().out
    assert (folder / "runs" / "mass_spring.rrd").stat().st_size > 0
    assert (folder / "runs" / "mass_spring.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The table the page shows is what `reglab run` prints.
    shown = re.search(r"`reglab run` prints\n\n```text\n(.*?)```", TEXT, re.S)
    assert shown is not None
    run_output = printed["run mass_spring.py --out runs/mass_spring.rrd"]
    assert shown.group(1).strip() in run_output
    assert "spec passed in 10/10 variations: PASS" in printed["check mass_spring.py"]
    assert "controller MyPID" in printed["check mass_spring.py my_controller.py"]
    assert "mass_spring: a mass, a spring and a damper" in printed["list mass_spring.py"]


def test_the_page_s_numbers_are_python_control_s_and_the_analytic_model_s(folder):
    lab = reglab.load_lab(str(folder / "mass_spring.py"))
    p = lab.params
    # The linearization is the analytic model: x'' = (F - k x - c x') / m.
    plant = lab.linearize("rest")
    np.testing.assert_allclose(plant.A, [[0.0, 1.0], [-p.k / p.m, -p.c / p.m]], atol=1e-9)
    np.testing.assert_allclose(plant.B, [[0.0], [1.0 / p.m]], atol=1e-9)
    np.testing.assert_allclose(np.sort_complex(plant.poles()), [-1 - np.sqrt(19) * 1j, -1 + np.sqrt(19) * 1j])
    assert "-1 \\pm 4.36j" in TEXT and abs(np.sqrt(19) - 4.36) < 5e-3
    # The continuous loop, by python-control: C(s) on the error, setpoint weight b on the proportional part.
    s = control.tf("s")
    G = 1 / (p.m * s**2 + p.c * s + p.k)
    C = p.kp + p.ki / s + p.kd * s / (0.01 * s + 1)
    T = control.minreal((p.kp * p.b + p.ki / s) * G / (1 + C * G), verbose=False)
    predicted = control.step_info(T, SettlingTimeThreshold=0.02)
    assert f"{predicted['SettlingTime']:.2f} s with {predicted['Overshoot']:.1f} % overshoot" in TEXT
    measured = reglab.run(lab).metrics
    # A 10 ms sampled PID: the settling instant within two samples, the overshoot within 1 % of the step.
    assert abs(measured["settling_time"] - predicted["SettlingTime"]) <= 0.02
    assert abs(measured["overshoot"] - predicted["Overshoot"]) <= 1.0


def test_the_page_s_python_runs_with_the_class_and_every_api_function_takes_it(folder, monkeypatch):
    monkeypatch.chdir(folder)
    monkeypatch.syspath_prepend(str(folder))
    api = next(b for b in re.findall(r"```python\n(.*?)```", TEXT, re.S) if "from mass_spring import" in b)
    scope: dict = {}
    exec(api, scope)
    cls = scope["MassSpringLab"]
    assert scope["result"].passed and (folder / "runs" / "mass_spring.rrd").exists()
    assert scope["table"].pass_rate > 0 and len(scope["table"].rows) == 10
    for row in scope["table"].rows:
        alone = reglab.run(cls, overrides={"kp": row["kp"]}, seed=row["seed"])
        assert row["passed"] == alone.passed and row["settling_time"] == alone.metrics["settling_time"]
    # An instance, a class and the file's text make the same run.
    file_text = f"{folder / 'mass_spring.py'}:MassSpringLab"
    runs = [reglab.run(lab, seed=3).metrics for lab in (cls, cls(), file_text)]
    assert runs[0] == runs[1] == runs[2]
    assert reglab.check(cls(), variations=2).passed
    environment = reglab.make_environment(cls)
    step = environment.reset()
    assert set(step.observation) == {"x"}
    assert len(reglab.compare(cls, "default", "my_controller.py:MyPID", out=None).runs) == 2
    submissions = folder / "submissions"
    submissions.mkdir()
    (submissions / "mine.py").write_text((folder / "my_controller.py").read_text(encoding="utf-8"))
    grades = reglab.grade(cls, submissions, variations=2, progress=False)
    assert [(g.submission, g.passed) for g in grades] == [("mine.py", True)]


def test_a_package_registers_the_lab_by_an_entry_point(folder, monkeypatch, capsys):
    # What `pip install` of a package with the page's [project.entry-points."reglab.labs"] leaves on sys.path.
    site = folder / "site"
    site.mkdir()
    for name in ("mass_spring.py", "mass_spring.xml"):
        (site / name).write_text((folder / name).read_text(encoding="utf-8"))
    info = site / "mass_spring_lab-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: mass-spring-lab\nVersion: 0.1\n")
    toml = re.search(r"```toml\n(.*?)```", TEXT, re.S)
    assert toml is not None
    points = tomllib.loads(toml.group(1))["project"]["entry-points"]["reglab.labs"]
    (info / "entry_points.txt").write_text("[reglab.labs]\n" + "".join(f"{k} = {v}\n" for k, v in points.items()))
    monkeypatch.syspath_prepend(str(site))
    own = {"dc_motor", "feedforward", "pendulum", "tanks", "fivebar", "furuta", "belt_drive", "two_masses"}
    assert set(lab_names()) == own | {"mass_spring"}
    cls = lab_class("mass_spring")
    assert lab_reference(cls) == "mass_spring"
    assert main(["run", "mass_spring", "--no-record", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["passed"] is True
    # The suite's generic tests need only what the lab declares.
    assert cls().task.tuning == reglab.Tuning("kp", 60.0, 140.0)
    # A second package registering the same name elsewhere is refused, naming both.
    other = folder / "other"
    other.mkdir()
    (other / "other_lab-0.1.dist-info").mkdir()
    (other / "other_lab-0.1.dist-info" / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: other-lab\nVersion: 0.1\n"
    )
    (other / "other_lab-0.1.dist-info" / "entry_points.txt").write_text("[reglab.labs]\nmass_spring = other:OtherLab\n")
    monkeypatch.syspath_prepend(str(other))
    with pytest.raises(reglab.ReglabError, match="two installed packages register a lab named 'mass_spring'"):
        lab_names()
    assert main(["list"]) == 2
    assert "two installed packages register a lab named 'mass_spring'" in capsys.readouterr().err


def test_a_registered_name_that_is_not_the_lab_s_name_is_refused(folder, monkeypatch):
    site = folder / "misnamed"
    site.mkdir()
    for name in ("mass_spring.py", "mass_spring.xml"):
        (site / name).write_text((folder / name).read_text(encoding="utf-8"))
    info = site / "misnamed-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: misnamed\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[reglab.labs]\nspring = mass_spring:MassSpringLab\n")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.delitem(sys.modules, "mass_spring", raising=False)
    with pytest.raises(
        reglab.ReglabError, match="registered as mass_spring:MassSpringLab, whose name is 'mass_spring'"
    ):
        lab_class("spring")


def test_a_lab_given_wrongly_gets_one_line_that_says_what_is_accepted(folder, monkeypatch, capsys):
    monkeypatch.chdir(folder)
    cases = [
        (["run", "nothere.py", "--no-record"], "lab file 'nothere.py' does not exist"),
        (["run", "my_controller.py", "--no-record"], "lab file 'my_controller.py' defines 0 lab classes (none)"),
        (["run", "mass_spring.py:Nope", "--no-record"], "lab file 'mass_spring.py' has no class 'Nope'; it defines"),
        (["run", "mass_spring.py:MassSpringTask", "--no-record"], "is not a lab: a lab is a subclass of reglab.Lab"),
        (["run", "springs", "--no-record"], "unknown lab 'springs'; use one of dc_motor, "),
    ]
    for args, words in cases:
        assert main(args) == 2, args
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, (args, err)
