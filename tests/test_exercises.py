"""The exercises: every sheet's check commands fail on its template and pass on the worked solution.

A sheet (``exercises/<name>/README.md``) ends each ``### Task`` with the command that grades it, in a
fenced ``sh`` block.  Those commands are run here exactly as written, in a scratch folder, with the
template's path made absolute -- and once more with the worked solution
(``tests/solutions/<name>/<same file>``) in its place.  A template that passed would hand the answer out;
a solution that failed would be a sheet nobody can finish.
"""

from __future__ import annotations

import ast
import re
import shlex
from pathlib import Path

import pytest

from reglab.cli.commands import main

ROOT = Path(__file__).resolve().parents[1]
EXERCISES = ROOT / "exercises"
SOLUTIONS = ROOT / "tests" / "solutions"
#: One exercise per thesis lab, and one for chapter 4 (linearization).
NAMES = ("dc_motor", "feedforward", "pendulum", "linearization", "tanks", "fivebar", "furuta")
SECTIONS = ("# Exercise: ", "## Before the lab", "## Tasks", "### Task 1")
#: What a template may import: the student's tools, nothing that reaches past them.
ALLOWED_IMPORTS = ("math", "numpy", "control", "reglab")


def sheet(name: str) -> str:
    return (EXERCISES / name / "README.md").read_text(encoding="utf-8")


def task_commands(text: str) -> list[tuple[str, str]]:
    """``(task heading, command)`` for each ``### Task``: the last fenced ``sh`` block in it."""
    tasks = text.split("## Tasks", 1)[1]
    tasks = re.split(r"^## (?!#)", tasks, flags=re.M)[0]  # up to the next section (Hints, Going further)
    found = []
    for part in re.split(r"^(?=### Task )", tasks, flags=re.M)[1:]:
        heading = part.splitlines()[0]
        blocks = re.findall(r"^```sh\n(.*?)^```", part, flags=re.M | re.S)
        assert blocks, f"{heading} does not end with the ```sh block that checks it"
        command = blocks[-1].strip()
        assert "\n" not in command, f"{heading}: one command per check block; got {command!r}"
        found.append((heading, command))
    return found


def substituted(command: str, name: str, folder: Path) -> list[str]:
    """The command's words with ``exercises/<name>/<file>`` pointing into ``folder`` (absolute)."""
    words = shlex.split(command)
    assert words[0] == "reglab", f"a check command is a reglab command; got {command!r}"
    prefix = f"exercises/{name}/"
    out = []
    for word in words[1:]:
        if word.startswith(prefix):
            word = str(folder / word[len(prefix) :])
        out.append(word)
    return out


def commands() -> list[tuple[str, str, str]]:
    found = []
    for name in NAMES:
        if not (EXERCISES / name / "README.md").is_file():
            continue  # the format test names what is missing
        for heading, command in task_commands(sheet(name)):
            found.append((name, heading, command))
    return found


def test_every_lab_has_an_exercise_in_the_agreed_format():
    assert sorted(p.name for p in EXERCISES.iterdir() if p.is_dir()) == sorted(NAMES)
    for name in NAMES:
        text = sheet(name)
        positions = [text.find(s) for s in SECTIONS]
        assert -1 not in positions, f"exercises/{name}/README.md lacks {SECTIONS[positions.index(-1)]!r}"
        assert positions == sorted(positions), f"exercises/{name}/README.md: sections out of order"
        # A relative path the sheet names is a file of the repository (a clone has nothing beside it).
        for relative in re.findall(r"(?:\.\./)+[\w.\-/]*", text):
            target = (EXERCISES / name / relative).resolve()
            assert target.is_relative_to(ROOT) and target.exists(), f"exercises/{name}: {relative} is outside"


@pytest.mark.parametrize("name", NAMES)
def test_each_template_is_one_controller_class_with_a_worked_solution_of_the_same_shape(name):
    templates = sorted((EXERCISES / name).glob("*.py"))
    assert templates, f"exercises/{name} has no template"
    for template in templates:
        solution = SOLUTIONS / name / template.name
        assert solution.is_file(), f"no worked solution {solution.relative_to(ROOT)}"
        trees = [ast.parse(path.read_text(encoding="utf-8")) for path in (template, solution)]
        classes = [sorted(n.name for n in tree.body if isinstance(n, ast.ClassDef)) for tree in trees]
        assert len(classes[0]) == 1, f"{template.name}: one controller class per template; got {classes[0]}"
        assert classes[0] == classes[1], f"{name}: the solution's class must have the template's name"
        source = template.read_text(encoding="utf-8")
        assert "TODO (task 1)" in source
        for node in ast.walk(trees[0]):
            modules = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom):
                modules = [node.module or ""]
            for module in modules:
                assert module.split(".")[0] in ALLOWED_IMPORTS, f"{template.name} imports {module}"


@pytest.mark.parametrize(("name", "heading", "command"), commands(), ids=lambda v: str(v)[:40])
def test_the_template_fails_the_check_and_the_worked_solution_passes_it(
    name, heading, command, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)  # recordings go to a scratch runs/
    status = main(substituted(command, name, EXERCISES / name))
    output = capsys.readouterr()
    assert status == 1, f"{name} {heading}: the template must fail `{command}` (exit 1), got {status}\n{output}"
    assert "Traceback" not in output.err
    status = main(substituted(command, name, SOLUTIONS / name))
    output = capsys.readouterr()
    assert status == 0, f"{name} {heading}: the solution must pass `{command}`, got {status}\n{output.out}"
