"""The catalogue of bad inputs and faults: each is a clean refusal, and nothing already recorded is touched.

One row per case: the command line (run in a scratch folder holding an earlier recording
``runs/pendulum.rrd`` and the controllers below), the exit status it must give, words its one line must
hold, and the files that must come out byte for byte as they went in.  A command that exits 2 prints
exactly one line on stderr and no traceback; one that exits 1 ran and failed its spec.  Add a row with
every new command or option: ``test_every_command_is_in_the_catalogue`` fails until there is one.

The second table holds the Python API's cases: a call and the words of the ReglabError it must raise.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

import reglab
from reglab.cli.commands import _parser, main

#: Controllers that misbehave, one per class, in one file of the scratch folder.
CONTROLLERS = textwrap.dedent("""
    import sys
    import numpy as np

    class Silent:
        def step(self, t, y, r):
            return None

    class TwoInputs:
        def step(self, t, y, r):
            return np.zeros(2)

    class Text:
        def step(self, t, y, r):
            return "torque"

    class NotFinite:
        def step(self, t, y, r):
            return np.array([np.nan])

    class Raises:
        def step(self, t, y, r):
            return 1 / 0

    class BadInit:
        def __init__(self, lab):
            raise KeyError("gain")

        def step(self, t, y, r):
            return 0.0

    class Exits:
        def step(self, t, y, r):
            sys.exit(0)

    class ResetRaises:
        def reset(self):
            raise RuntimeError("no")

        def step(self, t, y, r):
            return 0.0

    class NoSignals:
        signal_names = ("a",)

        def step(self, t, y, r):
            return 0.0

    class SignalsRaise:
        signal_names = ("a",)

        def signals(self):
            raise KeyError("a")

        def step(self, t, y, r):
            return 0.0

    class ShortSignals:
        signal_names = ("a", "b")

        def signals(self):
            return (1.0,)

        def step(self, t, y, r):
            return 0.0

    class TextSignalNames:
        signal_names = "abc"

        def signals(self):
            return (1.0, 2.0, 3.0)

        def step(self, t, y, r):
            return 0.0

    class DesignMethod:
        def design(self, r):
            return None

        def step(self, t, y, r):
            return 0.0

    class DesignNumber:
        design = 3.0

        def step(self, t, y, r):
            return 0.0

    class DesignObjects:
        design = {"plant": object(), "gain": np.array([1.0, 2.0])}

        def step(self, t, y, r):
            return 0.0

    class BadEstimate:
        state_estimate = np.zeros(3)

        def step(self, t, y, r):
            return 0.0

    class WrongPort:
        outputs = ("phi",)

        def step(self, t, y, r):
            return 0.0
""")

#: A controller file that exits while it is imported.
EXITS_ON_IMPORT = "import sys\nsys.exit(0)\n\nclass X:\n    def step(self, t, y, r):\n        return 0.0\n"

REFERENCE = "runs/pendulum.rrd"


@dataclass(frozen=True)
class Case:
    """One row of the catalogue."""

    argv: tuple[str, ...]
    status: int
    words: tuple[str, ...]
    untouched: tuple[str, ...] = (REFERENCE,)
    stdout_json: bool = False
    note: str = field(default="", compare=False)

    @property
    def id(self) -> str:
        return " ".join(self.argv)[:70]


def c(line: str, status: int, *words: str, **kw) -> Case:
    import shlex

    return Case(tuple(shlex.split(line)), status, words, **kw)


RUN = "run pendulum --no-record"
C = "c.py"

CATALOGUE = [
    # ---------------------------------------------------------------- sweep: refused before anything runs
    c("sweep nosuchlab", 2, "unknown lab 'nosuchlab'"),
    c("sweep pendulum --grid nope=1:2:3", 2, "unknown parameter 'nope'", "q_theta"),
    c("sweep pendulum --grid q_theta=1:2", 2, "NAME=LO:HI:N"),
    c("sweep pendulum --grid q_theta=1:2:0", 2, "N must be a whole number of values >= 1"),
    c("sweep pendulum --grid q_theta=1:2:x", 2, "N must be a whole number"),
    c("sweep pendulum --grid q_theta=a:2:3", 2, "'a' is not a number"),
    c("sweep pendulum --grid q_theta=2:1:3", 2, "empty range 2:1", "LO < HI"),
    c("sweep pendulum --grid q_theta=-5:1:3", 2, "q_theta = -5.0 is not accepted", "use a number"),
    c("sweep pendulum --grid plant.q_theta=1:2:2", 2, "only plant parameters", "sweep it as q_theta"),
    c("sweep pendulum --grid q_theta=1:2:2 --set q_theta=3", 2, "both fixed (--set) and swept"),
    c("sweep pendulum --random m=0.5:1.5", 2, "random axes need samples"),
    c("sweep pendulum --random m=1.5:0.5 --samples 3", 2, "empty range 1.5:0.5"),
    c("sweep pendulum --samples 3", 2, "give random axes"),
    c("sweep pendulum --random m=0.5:1.5 --samples 0", 2, "samples must be a whole number >= 1"),
    c("sweep pendulum --grid q_theta=1:2:1000 --grid q_omega=1:2:1000", 2, "1,000,000 members", "--yes"),
    c("sweep pendulum --seeds 0", 2, "seeds must be a whole number >= 1"),
    c("sweep pendulum --workers 0", 2, "workers must be a whole number >= 1"),
    c("sweep pendulum --workers two", 2, "--workers must be a whole number"),
    c("sweep pendulum --out results.txt", 2, ".parquet or .csv"),
    c("sweep pendulum --out nodir/results.csv", 2, "does not exist"),
    c("sweep pendulum --plot sweep.jpg", 2, "must end in .png"),
    c("sweep pendulum --address 127.0.0.1:6379", 2, "give it with executor 'ray'"),
    c("sweep pendulum --executor dask", 2, "invalid choice: 'dask'"),
    c("sweep pendulum --executor ray --address 127.0.0.1:1", 2, "could not start or reach the Ray cluster"),
    c(f"sweep pendulum --controller {C}:Raises --duration 0.2", 0, "stopped by an error", "ZeroDivisionError"),
    # ---------------------------------------------------------------- what to run
    c("run nosuchlab", 2, "unknown lab 'nosuchlab'", "use one of"),
    c("run", 2, "required: lab"),
    c("run pendulum --scenario nope --no-record", 2, "unknown scenario 'nope'", "balance"),
    c("run pendulum --scenario '' --no-record", 2, "unknown scenario ''"),
    c("run pendulum --params '' --no-record", 2, "unknown parameter set ''", "thesis"),
    c("run pendulum --params nope --no-record", 2, "unknown parameter set 'nope'"),
    c(f"{RUN} --set m=abc", 2, "m", "number"),
    c(f"{RUN} --set m", 2, "malformed --set 'm'", "NAME=VALUE"),
    c(f"{RUN} --set nope=1", 2, "unknown parameter 'nope'"),
    c(f"{RUN} --set m=-1", 2, "m = '-1'", "not accepted", "[1e-06, 10000] kg"),
    c(f"{RUN} --set J=0.1", 2, "parallel-axis", "J >="),
    c(f"{RUN} --seed -1", 2, "seed", "non-negative integer"),
    c(f"{RUN} --seed 1.5", 2, "seed", "non-negative integer"),
    c(f"{RUN} --duration 0", 2, "duration", "not accepted"),
    c(f"{RUN} --duration abc", 2, "duration"),
    c(f"{RUN} --duration 1e9", 2, "duration", "not accepted"),
    c(f"{RUN} --duration 100000", 2, "GiB", "use a duration up to"),
    c("run belt_drive --duration 0.01 --no-record", 1, "not judged"),
    c("run pendulum --scenario linear-vs-nonlinear --duration 0.02 --no-record", 1, "not judged"),
    # --------------------------------------------------------- recordings and plots
    c("run pendulum --out ''", 2, "--out '' is empty"),
    c("run pendulum --out x.txt", 2, "must end in .rrd"),
    c("run pendulum --out runs", 2, "'runs' must end in .rrd"),
    c(f"run pendulum --out {REFERENCE} --controller {C}:Silent", 2, "returned None"),
    c(f"{RUN} --plot x.txt", 2, "plot path 'x.txt' must end in"),
    c(f"{RUN} --plot nodir/x.png", 2, "does not exist"),
    c("plot pendulum --out x.txt", 2, "must end in"),
    c("plot pendulum --out nodir/x.png", 2, "does not exist"),
    c(f"{RUN} --connect {1}", 2, "no rerun viewer listens"),
    c(f"{RUN} --connect http://x:1/proxy", 2, "viewer URL's scheme"),
    c(f"{RUN} --connect localhost", 2, "not a viewer address"),
    # ------------------------------------------------------------- controllers
    c(f"{RUN} --controller nope.py:X", 2, "nope.py"),
    c(f"{RUN} --controller {C}:Missing", 2, "has no class 'Missing'"),
    c(f"{RUN} --controller {C}", 2, "FILE.py:CLASS"),
    c(f"{RUN} --controller {C}:TwoInputs", 2, "shape (2,)", "takes 1 input"),
    c(f"{RUN} --controller {C}:Text", 2, "returned str"),
    c(f"{RUN} --controller {C}:NotFinite", 2, "non-finite value for input torque"),
    c(f"{RUN} --controller {C}:Raises", 2, "ZeroDivisionError", "c.py line"),
    c(f"{RUN} --controller {C}:BadInit", 2, "BadInit(lab) failed", "KeyError"),
    c(f"{RUN} --controller {C}:Exits", 2, "SystemExit"),
    c(f"{RUN} --controller exits.py:X", 2, "failed to import", "SystemExit"),
    c(f"{RUN} --controller {C}:ResetRaises", 2, "reset raised RuntimeError"),
    c(f"{RUN} --controller {C}:NoSignals", 2, "no signals() method"),
    c(f"{RUN} --controller {C}:SignalsRaise", 2, "signals raised KeyError"),
    c(f"{RUN} --controller {C}:ShortSignals", 2, "signals() of shape (1,)", "needs 2 values"),
    c(f"{RUN} --controller {C}:TextSignalNames", 2, "signal_names must be a sequence of names"),
    c(f"{RUN} --controller {C}:DesignMethod", 2, "design is a method", "rename"),
    c(f"{RUN} --controller {C}:DesignNumber", 2, "design must be a dict", "float"),
    c(f"{RUN} --controller {C}:DesignObjects --json", 1, "", stdout_json=True),
    c(f"{RUN} --controller {C}:BadEstimate", 2, "state_estimate of shape (3,)", "theta, theta_dot"),
    c(f"{RUN} --controller {C}:WrongPort", 2, "'phi'", "theta"),
    c(f"{RUN} --controller reglab.nope:X", 2, "does not import"),
    # -------------------------------------------------- the true plant and the start
    c(f"{RUN} --plant nope=1", 2, "unknown parameter 'nope'"),
    c(f"{RUN} --plant q_theta=1", 2, "controller parameter", "only the plant's"),
    c(f"{RUN} --initial nope=1", 2, "unknown state 'nope'"),
    c(f"{RUN} --initial theta=abc", 2, "--initial theta"),
    # ---------------------------------- in-range parameters the lab cannot design for or integrate
    c("run tanks --set A1=1e-9 --no-record", 2, "time constant", "timestep"),
    c("run tanks --set a1=1e9 --no-record", 2, "time constant"),
    c("run tanks --set a1=0 --no-record", 2, "a1 = 0", "without an outlet"),
    c("run tanks --set pump1_op=0 --set pump2_op=0 --no-record", 2, "empty", "pump voltages"),
    c("run tanks --set pump1_op=11 --no-record", 2, "beyond the pumps' range"),
    c("run tanks --set gamma1=1 --no-record", 2, "x4 empty"),
    c("run dc_motor --set J=1e-9 --no-record", 2, "diverged", "--set timestep"),
    c("run furuta --set arm_damping=1000 --no-record", 2, "cannot be designed", "arm_damping = 1000"),
    # ----------------------------------------------------------------- compare
    c("compare pendulum default nowhere.py:X", 2, "nowhere.py"),
    c("compare pendulum default default --out ''", 2, "--out '' is empty"),
    c("compare pendulum default default --scenario nope", 2, "unknown scenario 'nope'"),
    c("compare pendulum default", 2, "required: B"),
    # ------------------------------------------------------------------- check
    c(f"check pendulum {C}:Missing", 2, "has no class 'Missing'"),
    c(f"check pendulum {C}", 2, "defines", "classes"),
    c("check pendulum --variations 0", 2, "variations = 0", "not accepted"),
    c("check pendulum --variations abc", 2, "variations"),
    c("check pendulum --threshold 2", 2, "threshold = 2", "[0, 1]"),
    c("check pendulum --task nope", 2, "unknown scenario 'nope'"),
    c("check pendulum --params ''", 2, "unknown parameter set ''"),
    c("check pendulum --seed x", 2, "seed"),
    # ------------------------------------------------------------------- grade
    c("grade pendulum nodir", 2, "does not exist"),
    c("grade pendulum subs --out x.txt", 2, ".csv or .json"),
    c("grade pendulum subs --timeout 0", 2, "timeout"),
    c("grade pendulum empty", 2, "holds no .py files"),
    # --------------------------------------------------------------- linearize
    c("linearize pendulum --at nope", 2, "unknown operating point 'nope'"),
    c("linearize pendulum --at ''", 2, "unknown operating point ''"),
    c("linearize pendulum --dt 10000", 2, "overflows", "smaller dt"),
    c("linearize pendulum --dt 0", 2, "dt = 0", "not accepted"),
    c("linearize pendulum --dt abc", 2, "--dt"),
    c("linearize pendulum --bode nodir/x.png", 2, "does not exist"),
    c("linearize nosuchlab", 2, "unknown lab"),
    # ---------------------------------------------------------- figures, list, demo
    c("figures --out afile 3.4", 2, "is a file"),
    c("figures --out figs 9.9", 2, "no figure 9.9"),
    c("list nosuchlab", 2, "unknown lab 'nosuchlab'"),
    c("demo --out-dir afile", 2, "afile"),
    c("nosuchcommand", 2, "invalid choice"),
]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> bytes:
    """A real recording of the pendulum: what must survive every bad command unchanged."""
    path = tmp_path_factory.mktemp("reference") / "pendulum.rrd"
    reglab.run("pendulum", duration=1.0, out=path)
    return path.read_bytes()


@pytest.fixture
def scratch(tmp_path, monkeypatch, reference) -> Path:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").mkdir()
    (tmp_path / REFERENCE).write_bytes(reference)
    (tmp_path / C).write_text(CONTROLLERS, encoding="utf-8")
    (tmp_path / "exits.py").write_text(EXITS_ON_IMPORT, encoding="utf-8")
    (tmp_path / "afile").write_text("", encoding="utf-8")
    (tmp_path / "subs").mkdir()
    (tmp_path / "subs" / "one.py").write_text(CONTROLLERS, encoding="utf-8")
    (tmp_path / "empty").mkdir()
    return tmp_path


def invoke(argv: tuple[str, ...]) -> int:
    try:
        return main(list(argv))
    except SystemExit as exit:  # argparse's own refusals
        return int(exit.code or 0)


def test_the_catalogue_has_at_least_sixty_cases():
    assert len(CATALOGUE) >= 60
    assert len({case.argv for case in CATALOGUE}) == len(CATALOGUE), "a case is listed twice"


@pytest.mark.parametrize("case", CATALOGUE, ids=lambda case: case.id)
def test_a_bad_input_is_one_clean_line_and_leaves_the_files_alone(case: Case, scratch: Path, capsys):
    before = {name: (scratch / name).read_bytes() for name in case.untouched}
    status = invoke(case.argv)
    out, err = capsys.readouterr()
    # Progress lines ("reglab: pendulum/balance ...") are not the message.
    lines = [line for line in err.splitlines() if not line.startswith("reglab: ") or "error" in line]
    assert status == case.status, f"{case.id}: exit {status}, wanted {case.status}\n{err}"
    assert "Traceback" not in err and "warning" not in err.lower(), err
    if status == 2:
        assert len(lines) == 1 and lines[0].startswith("reglab: error: "), err
        message = lines[0]
    else:
        message = out
    for words in case.words:
        assert words in message, f"{case.id}: {words!r} not in {message!r}"
    if case.stdout_json:
        json.loads(out)
    for name, content in before.items():
        assert (scratch / name).read_bytes() == content, f"{case.id} changed {name}"
    assert not list(scratch.rglob("*.partial-*")), "a partial recording was left behind"


def test_every_command_is_in_the_catalogue():
    commands = _parser()._subparsers._group_actions[0].choices  # the sub-commands argparse knows
    listed = {case.argv[0] for case in CATALOGUE if case.argv}
    assert set(commands) <= listed, f"no catalogue case for {sorted(set(commands) - listed)}"


def test_an_interrupted_start_exits_130_without_a_traceback(monkeypatch, capsys):
    import reglab.cli.commands as cli
    import reglab.model.registry

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt  # Ctrl-C while the lab's model loads

    monkeypatch.setattr(reglab.model.registry, "load_lab", interrupted)
    assert cli.main(["run", "pendulum", "--no-record"]) == 130
    monkeypatch.setattr(cli, "main", lambda argv=None: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(SystemExit) as exit:
        cli.entry()  # an interrupt before main's own handler is in place
    assert exit.value.code == 130
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("reglab: interrupted") == 2


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # the partial file, read while it grows
def test_sigterm_ends_a_run_like_ctrl_c_with_its_recording_whole(tmp_path):
    out = tmp_path / "long.rrd"
    proc = subprocess.Popen(
        [sys.executable, "-m", "reglab", "run", "pendulum", "--duration", "20000", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )

    def flushed() -> int:
        """Rows of the angle the partial file holds so far (0 until it can be read)."""
        try:
            partial = next(tmp_path.glob("long.partial-*.rrd"))
            chunks = RrdReader(str(partial)).stream()
            return sum(c.num_rows for c in chunks if c.entity_path == "/signals/state/theta" and not c.is_static)
        except Exception:  # not there yet, or ending mid-message
            return 0

    # Terminated once the run has flushed a block: triggered by what the file holds, not by the clock (the
    # deadline only turns a hung run into a failure).
    deadline = time.monotonic() + 600
    while proc.poll() is None and flushed() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "reglab: interrupted" in err
    verify = subprocess.run(
        [str(Path(sys.executable).with_name("rerun")), "rrd", "verify", str(out)], capture_output=True, text=True
    )
    assert verify.returncode == 0, (err, sorted(p.name for p in tmp_path.iterdir()))  # the footer: a whole file
    rows = sum(c.num_rows for c in RrdReader(str(out)).stream() if c.entity_path == "/signals/state/theta")
    assert rows > 0 and not list(tmp_path.glob("*.partial-*"))


# ------------------------------------------------------------------------------------ the Python API
def _run(**kwargs):
    return lambda: reglab.run("pendulum", duration=0.05, **kwargs)


def _env_step(action):
    def call():
        env = reglab.make_environment("pendulum", seed=0)
        env.reset()
        env.step(action)

    return call


def _analysis(name, *args, **kwargs):
    def call():
        import reglab.analysis as analysis

        getattr(analysis, name)(*args, **kwargs)

    return call


def _plant():
    import control

    return control.ss([[0.0, 1.0], [0.75, 0.0]], [[0.0], [0.75]], [[1.0, 0.0]], 0)


API = [
    ("run(seed=1.7)", _run(seed=1.7), "seed must be a non-negative integer"),
    ("run(seed=True)", _run(seed=True), "seed must be a non-negative integer"),
    ("run(overrides=[...])", _run(overrides=[("m", 2.0)]), "overrides must be a mapping"),
    ("run(out=5)", _run(out=5), "out must be a path"),
    ("run(out='')", _run(out=""), "the recording path is empty"),
    ("run(plant=[...])", _run(plant=[1]), "plant must be a mapping"),
    ("run(initial=str)", _run(initial={"theta": "a"}), "initial theta must be a number"),
    ("run(duration=-1)", lambda: reglab.run("pendulum", duration=-1), "duration"),
    ("run(controller=3)", _run(controller=3), "no step(t, y, r) method"),
    ("env.step('abc')", _env_step("abc"), "the action must be numbers"),
    ("env.step([nan])", _env_step([np.nan]), "is NaN"),
    ("env.step(zeros(3))", _env_step(np.zeros(3)), "shape (1,)"),
    ("lq(Q1 not symmetric)", _analysis("lq", _plant(), [[1.0, 0.5], [0.0, 1.0]], [[1.0]]), "Q1 must be symmetric"),
    ("lq(Q1 indefinite)", _analysis("lq", _plant(), [[1.0, 0.0], [0.0, -1.0]], [[1.0]]), "Q1"),
    (
        "discrete lq(Q2 = 0)",
        _analysis("sampled_lq", _plant(), np.eye(2), [[0.0]], 0.01),
        "Q2 must be positive definite",
    ),
    ("kalman(R2 = 0)", _analysis("kalman", _plant(), [[1.0]], [[0.0]], N=[[0.0], [1.0]]), "R2"),
    ("settling_time([], [])", _analysis("settling_time", [], [], 1.0), "at least 2"),
    ("settling_time(t, y) lengths", _analysis("settling_time", np.arange(5.0), np.zeros(4), 1.0), "same length"),
    ("solve_are(complex A)", _analysis("solve_are", [[1j]], [[1.0]], [[1.0]], [[1.0]], [[1.0]]), "real matrix"),
    ("as_matrix(None)", lambda: __import__("reglab.validation").validation.as_matrix(None, "Q1"), "got None"),
    (
        "as_matrix(ragged)",
        lambda: __import__("reglab.validation").validation.as_matrix([[1.0, 0.0], [1.0]], "Mr"),
        "Mr must be a real matrix; got list",
    ),
]


@pytest.mark.parametrize(("what", "call", "words"), API, ids=[a[0] for a in API])
def test_a_bad_argument_to_the_api_is_a_reglab_error_naming_it(what, call, words):
    with pytest.raises(reglab.ReglabError) as info:
        call()
    message = str(info.value)
    assert words in message and "\n" not in message, message


def test_a_huge_finite_input_is_clipped_like_any_other():
    class Huge:
        def step(self, t, y, r):
            return np.array([1e200])

    class AtTheLimit:
        def step(self, t, y, r):
            return np.array([20.0])

    runs = []
    for controller in (Huge(), AtTheLimit()):
        with pytest.raises(reglab.DivergenceError) as info:
            reglab.run("pendulum", controller=controller)
        runs.append(info.value.trajectory)
    assert len(runs[0]) == len(runs[1])
    np.testing.assert_array_equal(runs[0]["state.theta"], runs[1]["state.theta"])
