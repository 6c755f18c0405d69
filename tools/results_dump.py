"""A dump of what reglab computes, to show that a redesign changes no result bit for bit.

Every lab, parameter set and scenario is run at several seeds (and with each library controller that
fits the lab, and with gains and true plants changed); the dump holds each run's metrics (as exact
hex floats), spec rows, verdict, its ``--json`` object, a hash of every trajectory column, and for one
run per scenario a hash of the recording's data.  Checks, sweeps, the dm_env environments, the
linearizations and the command line's JSON outputs are dumped too.  Only public entry points are
used (``reglab.run``, ``reglab.teaching.check``, ``reglab.sweep``, ``reglab.make_environment``, the ``reglab``
command), so the same script dumps an old release and the new code::

    python tools/results_dump.py OUT.json            # on the baseline, then on the new code
    python tools/results_dump.py --compare OLD.json NEW.json

``tools/baseline-98c0bc1.json.gz`` is the dump of reglab 0.2 (commit 98c0bc1) on the project's machine
(2 cores, OpenBLAS on one thread), the baseline the 0.3 redesign is compared against.
``--compare`` prints every key that differs (and those only one side has) and exits 1 when any does.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

SEEDS = (0, 1, 12345)
#: A controller-group parameter per MuJoCo lab (a gain the design reads) and two values of it.
GAINS = {
    "pendulum": ("q_theta", (500.0, 2000.0)),
    "tanks": ("q_level", (500.0, 2000.0)),
    "dc_motor": ("kp", (12.0, 20.0)),
    "fivebar": ("K2", (1920.0, 2880.0)),
    "furuta": ("q_pendulum", (80.0, 120.0)),
    "belt_drive": ("torque", (0.08, 0.12)),
    "two_masses": ("force", (8.0, 12.0)),
}
#: Library controllers run as classes on the labs they fit (made by their ``for_lab``).
CONTROLLERS = {
    "dc_motor": ["reglab.controllers:PID"],
    "fivebar": ["reglab.controllers:JacobianTaskSpacePID", "reglab.controllers:ThesisTaskSpacePID"],
    "furuta": ["reglab.controllers:SwingUpSupervisor"],
    "pendulum": ["reglab.controllers:ObserverStateFeedback"],
    "tanks": ["reglab.controllers:ObserverStateFeedback", "reglab.controllers:OpenLoop"],
}
ROOT = Path(__file__).resolve().parents[1]
#: Columns whose values reglab 0.3 changed on purpose, by lab: ``--compare`` reports them apart.  The
#: Furuta pendulum's derived energies come from the one closed-form model the swing-up uses too (they
#: were MuJoCo's kinematics, equal to it to round-off, 1e-16 relative); no metric reads them.
EXPECTED_CHANGES = {
    "furuta": (
        "derived.T1",
        "derived.T2",
        "derived.T3",
        "derived.V3",
        "derived.E",
        "derived.H",
        "derived.E_available",
        "derived.E_pendulum",
    ),
}


def digest(data: bytes) -> str:
    return hashlib.blake2b(data, digest_size=12).hexdigest()


def exact(value: Any) -> Any:
    """Floats as their hex (bit for bit), containers recursively."""
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, dict):
        return {str(k): exact(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [exact(v) for v in value]
    if isinstance(value, np.generic):
        return exact(value.item())
    return value


def trajectory_hashes(traj: Any) -> dict[str, str]:
    out = {"time": digest(np.ascontiguousarray(traj["time"], dtype=float).tobytes())}
    for key in traj.keys():
        if key != "time":
            out[key] = digest(np.ascontiguousarray(traj[key], dtype=float).tobytes())
    out["rows"] = str(len(traj))
    return out


def run_entry(result: Any) -> dict[str, Any]:
    data = result.to_dict()
    data.pop("recording", None)
    return {
        "passed": result.passed,
        "metrics": exact(dict(result.metrics)),
        "spec": exact([row.to_dict() for row in result.spec]),
        "json": digest(json.dumps(data, sort_keys=True).encode()),
        "trajectory": trajectory_hashes(result.trajectory),
    }


def recording_hash(path: Path) -> dict[str, str]:
    """Per entity, a hash of every data row of the recording (row ids, log times and start time left out)."""
    from rerun.chunk import RrdReader

    rows: dict[str, list[str]] = {}
    for chunk in RrdReader(str(path)).stream():
        batch = chunk.to_record_batch()
        keep = []
        for field in batch.schema:
            meta = {k.decode(): v.decode() for k, v in (field.metadata or {}).items()}
            if meta.get("rerun:kind") == "control" or field.name in ("log_time", "RecordingInfo:start_time"):
                continue
            keep.append(field.name)
        columns = {name: _plain(batch.column(name)).to_pylist() for name in keep}
        for i in range(batch.num_rows):
            rows.setdefault(chunk.entity_path, []).append(
                json.dumps({name: columns[name][i] for name in sorted(keep)}, sort_keys=True, default=str)
            )
    return {entity: digest("\n".join(sorted(lines)).encode()) for entity, lines in sorted(rows.items())}


def _plain(column: Any) -> Any:
    """Durations and timestamps as their integer nanoseconds (Python's timedelta cannot hold them exactly)."""
    import pyarrow as pa

    if pa.types.is_duration(column.type) or pa.types.is_timestamp(column.type):
        return column.cast(pa.int64())
    return column


def controller_class(path: Path) -> str:
    """The one class with a ``step`` method that a controller file defines (as ``reglab check FILE`` finds it)."""
    import ast

    tree = ast.parse(path.read_text())
    found = [
        node.name
        for node in tree.body
        if isinstance(node, ast.ClassDef)
        and any(isinstance(f, ast.FunctionDef) and f.name == "step" for f in node.body)
    ]
    return found[0] if len(found) == 1 else ""


def attempt(make: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """``make(*args, **kwargs)``, or the refusal it raised."""
    try:
        return make(*args, **kwargs)
    except Exception as exc:  # a refusal is a result too: its message must not change either
        return {"error": type(exc).__name__, "message": str(exc)}


def check_function() -> Callable[..., Any]:
    import reglab

    found = getattr(reglab, "check", None)
    if callable(found):
        return found
    from reglab.teaching.check import check  # reglab 0.2

    return check


def _run(lab: str, scenario: str | None, recording: Path | None = None, **kwargs: Any) -> dict[str, Any]:
    import reglab

    entry = run_entry(reglab.run(lab, scenario, out=recording, **kwargs))
    if recording is not None:
        entry["recording"] = recording_hash(recording)
    return entry


def _linearization(lab: str, parameter_set: str, point: str, dt: float | None) -> dict[str, str]:
    import reglab

    system = reglab.load_lab(lab, parameter_set).linearize(point, dt)
    return {m: digest(np.ascontiguousarray(getattr(system, m), dtype=float).tobytes()) for m in "ABCD"}


def _environment(lab: str, steps: int) -> dict[str, str]:
    """Two episodes of the environment under the input held at zero (clipped into the action's range)."""
    import reglab

    env = reglab.make_environment(lab, seed=4)
    spec = env.action_spec()
    action = np.clip(np.zeros(spec.shape), spec.minimum, spec.maximum)
    rewards, observations = [], []
    for _ in range(2):
        env.reset()
        for _ in range(steps):
            step = env.step(action)
            rewards.append(float(step.reward))
            observations.append(np.concatenate([np.ravel(v) for v in step.observation.values()]))
    return {"rewards": digest(np.array(rewards).tobytes()), "observations": digest(np.array(observations).tobytes())}


def _check(lab: str, controller: str | None, **kwargs: Any) -> Any:
    return exact(check_function()(lab, controller, **kwargs).to_dict())


def _sweep(lab: str, grid: dict[str, Any]) -> Any:
    import reglab

    return exact([dict(row) for row in reglab.sweep(lab, grid=grid, seeds=2).rows])


#: JSON keys reglab 0.3 renamed, new -> old, put back before a command's output is hashed: an input port's
#: ``reference`` ('absolute' or 'deviation') is its ``variable`` (the word is the reference signal's alone).
RENAMED_KEYS = {"variable": "reference"}


def _renamed(value: Any) -> Any:
    if isinstance(value, dict):
        return {RENAMED_KEYS.get(k, k): _renamed(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_renamed(v) for v in value]
    return value


def _command(argv: list[str], folder: Path) -> dict[str, Any]:
    done = subprocess.run([sys.executable, "-m", "reglab", *argv], capture_output=True, text=True, cwd=folder)
    try:
        text = json.dumps(_renamed(json.loads(done.stdout)), sort_keys=True)
    except json.JSONDecodeError:
        text = done.stdout
    return {"status": done.returncode, "stdout": digest(text.encode())}


#: A plant parameter per lab for a sweep of the true plant.
PLANT = {"pendulum": "m", "tanks": "gamma1", "dc_motor": "J", "fivebar": "L1", "furuta": "pendulum_mass"}


def dump(quick: bool) -> dict[str, Any]:
    import reglab

    out: dict[str, Any] = {}
    seeds = SEEDS[:1] if quick else SEEDS
    scratch = Path(tempfile.mkdtemp(prefix="reglab_dump_", dir="/tmp"))
    names = list(reglab.lab_names())
    for lab in names:
        for parameter_set in reglab.lab_class(lab).parameter_sets:
            nominal = reglab.load_lab(lab, parameter_set)
            for scenario in nominal.scenarios:
                for seed in seeds:
                    key = f"run/{lab}/{parameter_set}/{scenario}/{seed}"
                    recording = scratch / f"{lab}-{parameter_set}-{scenario}.rrd" if seed == seeds[0] else None
                    start = time.perf_counter()
                    out[key] = attempt(_run, lab, scenario, recording, params=parameter_set, seed=seed)
                    print(f"{key}: {time.perf_counter() - start:.2f} s", file=sys.stderr, flush=True)
            for point in nominal.operating_points:
                for dt in (None, nominal.control_period):
                    out[f"linearize/{lab}/{parameter_set}/{point}/{dt}"] = attempt(
                        _linearization, lab, parameter_set, point, dt
                    )
        if lab in GAINS:
            name, values = GAINS[lab]
            for value in values:
                out[f"gain/{lab}/{name}={value}"] = attempt(_run, lab, None, overrides={name: value}, seed=3)
        for controller in CONTROLLERS.get(lab, ()):
            for scenario in reglab.load_lab(lab).scenarios:
                out[f"controller/{lab}/{scenario}/{controller}"] = attempt(
                    _run, lab, scenario, controller=controller, seed=5
                )
        out[f"environment/{lab}"] = attempt(_environment, lab, 50)
    for lab in names:
        for task in reglab.load_lab(lab).scenarios:
            if task == "linear-vs-nonlinear" and quick:
                continue
            out[f"check/{lab}/{task}"] = attempt(_check, lab, None, task=task, variations=5, seed=7)
            print(f"check/{lab}/{task}", file=sys.stderr, flush=True)
    # The exercises: each template and worked solution under check.
    for sheet in sorted(p for p in (ROOT / "exercises").iterdir() if p.is_dir()):
        lab = {"linearization": "tanks"}.get(sheet.name, sheet.name)
        for template in sorted(sheet.glob("*.py")):
            solution = ROOT / "tests" / "solutions" / sheet.name / template.name
            for kind, path in (("template", template), ("solution", solution)):
                for task in reglab.load_lab(lab).scenarios:
                    if task != "linear-vs-nonlinear":
                        out[f"exercise/{sheet.name}/{kind}/{task}"] = attempt(
                            _check, lab, f"{path}:{controller_class(path)}", task=task, variations=3, seed=2
                        )
                        print(f"exercise/{sheet.name}/{kind}/{task}", file=sys.stderr, flush=True)
    # Sweeps: a gain grid and a true-plant grid, two seeds each, in one process.
    for lab, (name, (lo, hi)) in GAINS.items():
        grids: list[dict[str, Any]] = [{name: (lo, hi, 3)}]
        if lab in PLANT:
            nominal_value = float(getattr(reglab.load_lab(lab).params, PLANT[lab]))
            grids.append({f"plant.{PLANT[lab]}": (0.9 * nominal_value, 1.1 * nominal_value, 3)})
        for grid in grids:
            key = f"sweep/{lab}/{'+'.join(grid)}"
            out[key] = attempt(_sweep, lab, grid)
            print(key, file=sys.stderr, flush=True)
    # The command line's JSON (a subprocess: what a user sees).
    commands = [["list", "--json"]]
    for lab in names:
        commands += [["list", lab, "--json"], ["run", lab, "--json", "--no-record"], ["linearize", lab, "--json"]]
    commands.append(
        ["compare", "pendulum", "default", "reglab.controllers:ObserverStateFeedback", "--json", "--no-record"]
    )
    for argv in commands:
        out["cli/" + " ".join(argv)] = _command(argv, scratch)
    return out


def load(path: Path) -> dict[str, Any]:
    """A dump, plain or gzipped (``.json.gz``: the committed baseline)."""
    import gzip

    data = gzip.decompress(path.read_bytes()) if path.suffix == ".gz" else path.read_bytes()
    return json.loads(data)


def _expected(key: str, old: Any, new: Any) -> bool:
    """Whether entry ``key`` differs only in the columns (and their recorded series) changed on purpose."""
    lab = key.split("/")[1] if "/" in key else ""
    columns = EXPECTED_CHANGES.get(lab, ())
    if not columns or not isinstance(old, dict) or not isinstance(new, dict) or set(old) != set(new):
        return False
    entities = {"/signals/" + c.replace(".", "/") for c in columns}
    for sub in old:
        a, b = old[sub], new[sub]
        if a == b:
            continue
        if sub not in ("trajectory", "recording") or set(a) != set(b):
            return False
        allowed = columns if sub == "trajectory" else entities
        if any(a[c] != b[c] and c not in allowed for c in a):
            return False
    return True


def compare(old_path: Path, new_path: Path, common: bool = False) -> int:
    old, new = load(old_path), load(new_path)
    differ = expected = 0
    keys = set(old) & set(new) if common else set(old) | set(new)
    for key in sorted(keys):
        if key in old and key in new and old[key] != new[key] and _expected(key, old[key], new[key]):
            expected += 1
            continue
        if key not in new:
            print(f"only in {old_path.name}: {key}")
            differ += 1
        elif key not in old:
            print(f"only in {new_path.name}: {key}")
            differ += 1
        elif old[key] != new[key]:
            differ += 1
            a, b = old[key], new[key]
            if isinstance(a, dict) and isinstance(b, dict):
                parts = [k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
                print(f"differs: {key}: {', '.join(parts)}")
            else:
                print(f"differs: {key}")
    same = len(keys & set(old) & set(new)) - sum(1 for k in keys & set(old) & set(new) if old[k] != new[k])
    print(
        f"{same} entries identical, {expected} differ only in the columns changed on purpose "
        f"({', '.join(sorted(EXPECTED_CHANGES))}: see EXPECTED_CHANGES), {differ} differ otherwise or are missing"
    )
    return 1 if differ else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", nargs="?", type=Path, help="where the dump goes (JSON)")
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("OLD", "NEW"))
    parser.add_argument("--quick", action="store_true", help="one seed, fewer variations (a smoke test)")
    parser.add_argument("--common", action="store_true", help="with --compare: only the entries both dumps have")
    args = parser.parse_args()
    if args.compare:
        return compare(*args.compare, common=args.common)
    if args.out is None:
        parser.error("give OUT.json, or --compare OLD NEW")
    data = dump(args.quick)
    args.out.write_text(json.dumps(data, indent=1, sort_keys=True))
    bad = [k for k, v in data.items() if isinstance(v, dict) and "error" in v]
    print(f"{len(data)} entries ({len(bad)} refusals) in {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
