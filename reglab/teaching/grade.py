"""Teacher mode: ``reglab grade LAB SUBMISSIONS_DIR --out grades.csv``.

Each submission (one ``.py`` file) is graded by :func:`reglab.teaching.check.check` in a process of its own,
with a wall-clock timeout and a memory limit: an endless loop, an exception, a crash or a
``sys.exit`` in one submission becomes that submission's result and does not stop the others.

Grading runs the students' code with the teacher's own rights.  The timeout and the limits keep a
runaway submission from stopping the grading; they are not a sandbox: a submission can read and
write whatever the teacher's account can.  Grade untrusted code in a container or a throw-away
account.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from reglab.errors import ReglabError
from reglab.model.registry import LabLike
from reglab.validation import number

__all__ = ["Grade", "grade", "grades_path", "write_grades"]


@dataclass
class Grade:
    """One submission's result: whether its controller passed the task under every variation, or why not."""

    submission: str
    task: str
    passed: bool
    pass_fraction: float
    rows: dict[str, float] = field(default_factory=dict)
    error: str = ""
    seconds: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "submission": self.submission,
            "task": self.task,
            "passed": self.passed,
            "pass_fraction": self.pass_fraction,
            "rows": dict(self.rows),
            "error": self.error,
            "seconds": round(self.seconds, 3),
        }


def _limit_memory(megabytes: float) -> Any:
    def apply() -> None:
        import resource

        limit = int(megabytes * 1024 * 1024)
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return apply


def _grade_one(
    lab: str,
    parameter_set: str | None,
    path: Path,
    *,
    task: str | None,
    class_name: str | None,
    variations: int,
    seed: int,
    timeout: float,
    memory: float,
) -> Grade:
    target = f"{path}:{class_name}" if class_name else str(path)
    command = [sys.executable, "-m", "reglab", "check", lab, target, "--variations", str(variations)]
    command += ["--seed", str(seed), "--json"] + (["--task", task] if task else [])
    command += ["--params", parameter_set] if parameter_set is not None else []
    start = time.perf_counter()
    # The child imports what this process imports (a lab of one's own given as MODULE:CLASS, say).
    imports = os.pathsep.join(p for p in sys.path if p)
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1", "PYTHONPATH": imports}
    task_name = task or ""
    try:
        done = subprocess.run(
            command,
            capture_output=True,
            text=True,
            timeout=timeout,
            cwd=path.parent,
            env=env,
            preexec_fn=_limit_memory(memory),
        )
    except subprocess.TimeoutExpired:
        return Grade(path.name, task_name, False, 0.0, error=f"timed out after {timeout:g} s", seconds=timeout)
    seconds = time.perf_counter() - start
    if done.returncode in (0, 1):
        try:
            data = json.loads(done.stdout)
        except json.JSONDecodeError:
            data = None
        if isinstance(data, dict) and "passed" in data:
            rows = {row["name"]: float(row["pass_fraction"]) for row in data["rows"]}
            failed = [v for v in data["variations"] if v.get("error")]
            error = failed[0]["error"] if failed else ""
            return Grade(
                path.name, data["task"], bool(data["passed"]), float(data["pass_fraction"]), rows, error, seconds
            )
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    if done.returncode < 0:
        reason = f"crashed (signal {-done.returncode})"
    elif done.returncode == 2 and lines:
        reason = lines[-1].removeprefix("reglab: error: ")
    elif lines and "MemoryError" in done.stderr:
        reason = f"ran out of its {memory:g} MB of memory"
    else:
        reason = f"exited with status {done.returncode} without a result" + (f": {lines[-1]}" if lines else "")
    return Grade(path.name, task_name, False, 0.0, error=reason, seconds=seconds)


def grade(
    lab: LabLike,
    submissions: str | Path,
    *,
    task: str | None = None,
    class_name: str | None = None,
    variations: int = 10,
    seed: int = 0,
    timeout: float = 300.0,
    memory: float = 4096.0,
    progress: bool = True,
) -> list[Grade]:
    """Grade every ``.py`` file in ``submissions`` on ``lab``'s task (see the module docstring).

    Parameters
    ----------
    lab : str, Lab subclass or Lab
        The lab, as for :func:`reglab.run`; each submission's process makes it again (an instance: from
        its class and parameter set, so it may carry no overrides).
    submissions : path
        A folder of submissions, one ``.py`` file each (the one controller class it defines is graded,
        or ``class_name``).
    task, variations, seed :
        As for ``reglab check``: the scenario, how many variations, the (secret) seed.
    timeout : float
        Wall-clock seconds one submission may take, all its variations together.
    memory : float
        The address space one submission may use, MB.
    """
    from reglab.model.registry import lab_recipe

    recipe = lab_recipe(lab, None, None)
    if recipe.overrides:
        raise ReglabError(
            "grade makes the lab again in each submission's process from its class and parameter set; this lab "
            f"has overrides ({', '.join(recipe.overrides)}): give them as a parameter set of the lab"
        )
    reference = recipe.portable("grade")
    # An unknown lab or task is refused before anything runs.
    task = recipe.cls(recipe.parameter_set).scenario(task).name
    folder = Path(submissions)
    if not folder.is_dir():
        raise ReglabError(f"submissions folder {str(folder)!r} does not exist or is not a folder")
    files = sorted(p for p in folder.iterdir() if p.suffix == ".py" and p.is_file())
    if not files:
        raise ReglabError(f"submissions folder {str(folder)!r} holds no .py files")
    timeout = number(timeout, "timeout", low=0.0, low_open=True, unit="s")
    memory = number(memory, "memory", low=256.0, unit="MB")
    grades = []
    for k, path in enumerate(files):
        result = _grade_one(
            str(reference),
            recipe.parameter_set,
            path.resolve(),
            task=task,
            class_name=class_name,
            variations=variations,
            seed=seed,
            timeout=timeout,
            memory=memory,
        )
        grades.append(result)
        if progress:
            verdict = "PASS" if result.passed else ("ERROR" if result.error else "FAIL")
            bar = "#" * round(20 * (k + 1) / len(files))
            print(
                f"reglab: grade [{bar:<20}] {k + 1}/{len(files)} {path.name}: {verdict} ({result.seconds:.1f} s)",
                file=sys.stderr,
                flush=True,
            )
    return grades


def grades_path(out: str | Path) -> Path:
    """``out`` as the path of a grades file (``.csv`` or ``.json``), checked before any grading starts."""
    path = Path(out)
    if path.suffix not in (".csv", ".json") or path.is_dir():
        raise ReglabError(f"grades file {str(path)!r} must be a file ending in .csv or .json")
    return path


def write_grades(grades: Sequence[Grade], out: str | Path) -> None:
    """``out`` ending in ``.csv``: one row per submission (a column per spec row); ``.json``: a list of objects."""
    path = grades_path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".json":
        path.write_text(json.dumps([g.to_dict() for g in grades], indent=1))
        return
    names = list(dict.fromkeys(name for g in grades for name in g.rows))
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            ["submission", "task", "passed", "pass_fraction", *(f"{n}_pass_fraction" for n in names), "error"]
        )
        for g in grades:
            rows = [f"{g.rows[n]:.4g}" if n in g.rows else "" for n in names]
            writer.writerow([g.submission, g.task, g.passed, f"{g.pass_fraction:.4g}", *rows, g.error])
