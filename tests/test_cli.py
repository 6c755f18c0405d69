"""The reglab command: output formats, determinism, and one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pytest
from conftest import cli

from reglab import Lab, Reference, Requirement, Scenario, Spec
from reglab.cli.commands import main
from reglab.model.plant_model import MujocoPlantModel
from reglab.model.task import Task

BROKEN_XML = "<mujoco><worldbody><body name='b'><joint type='hinge'/><geom size='-1'/></body></worldbody></mujoco>"


class BrokenPlant(MujocoPlantModel):
    """A plant whose MJCF does not compile (negative geom size)."""

    mjcf = ""  # set by the fixture


class BrokenTask(Task):
    default_scenario = "s"

    def make_scenarios(self) -> Mapping[str, Scenario]:
        return {"s": Scenario("s", "", 1.0, Reference(()), Spec((Requirement("x", 1.0),)))}


class BrokenLab(Lab):
    name = "broken"
    title = "does not compile"
    plant_type = BrokenPlant
    task_type = BrokenTask


@pytest.fixture
def broken_lab(monkeypatch, tmp_path):
    path = tmp_path / "broken.xml"
    path.write_text(BROKEN_XML)
    monkeypatch.setattr(BrokenPlant, "mjcf", str(path))


def test_list(capsys):
    code, out, _ = cli(capsys, "list")
    assert code == 0
    assert "pendulum" in out and "balance" in out and "thesis, physical" in out
    code, out, _ = cli(capsys, "list", "--json")
    entry = next(e for e in json.loads(out)["labs"] if e["name"] == "pendulum")
    plant = {p["name"]: p for p in entry["parameters"]["plant"]}
    assert plant["m"]["unit"] == "kg" and entry["default_scenario"] == "balance"


def test_list_one_lab_prints_its_ports_as_tables(capsys):
    code, out, _ = cli(capsys, "list", "pendulum")
    assert code == 0
    rows = [line.split() for line in out.splitlines()]
    # inputs: name, unit, range (the actuator's ctrlrange), what (and absolute or deviation)
    assert ["torque", "N", "m", "[-20,", "20]", "N", "m", "hinge", "torque", "U", "(absolute)"] in rows
    assert any(r[:3] == ["theta", "rad", "any"] and "noise" in " ".join(r) for r in rows)  # the measured angle
    assert ["theta_dot", "rad/s", "[-1000,", "1000]", "rad/s", "angular", "velocity"] in rows  # a state's range
    for heading in ("inputs", "outputs", "references", "states", "parameters (--set NAME=VALUE)", "metrics"):
        assert f"  {heading}" in out.splitlines()
    code, out, _ = cli(capsys, "list", "pendulum", "--json")
    data = json.loads(out)
    assert data["ports"]["inputs"] == [
        {
            "name": "torque",
            "unit": "N m",
            "low": -20.0,
            "high": 20.0,
            "range": "[-20, 20] N m",
            "description": "hinge torque U",
            "actuator": "torque",
            "variable": "absolute",
            "operating_value": 0.0,
        }
    ]
    assert [p["name"] for p in data["ports"]["states"]] == ["theta", "theta_dot"]
    assert {p["name"] for group in data["parameters"].values() for p in group} >= {"m", "H", "J", "g", "timestep"}
    code, _, err = cli(capsys, "list", "pendulm")
    assert code == 2 and "unknown lab 'pendulm'" in err and err.count("\n") == 1


def test_run_json_is_one_object_with_everything(capsys, tmp_path):
    out_file = tmp_path / "p.rrd"
    code, out, _err = cli(
        capsys, "run", "pendulum", "--params", "physical", "--set", "m=1.0", "--json", "--out", str(out_file)
    )
    assert code == 0
    data = json.loads(out)  # exactly one object: json.loads refuses trailing data
    assert data["lab"] == "pendulum" and data["scenario"] == "balance" and data["params"]["g"] == 9.81
    assert data["seed"] == 0 and data["passed"] is True and data["recording"] == str(out_file)
    assert {row["name"] for row in data["spec"]} == set(data["metrics"])
    assert {"name", "value", "bound", "passed"} <= set(data["spec"][0])
    design = data["design"]
    for key in ("L", "Lr", "Q1", "Q2", "K_predictor", "K_filter", "R1", "R2", "L_continuous"):
        assert key in design
    assert out_file.is_file()


def test_same_seed_gives_the_same_json_bit_for_bit(capsys):
    _, first, _ = cli(capsys, "run", "pendulum", "--seed", "5", "--json", "--no-record")
    _, second, _ = cli(capsys, "run", "pendulum", "--seed", "5", "--json", "--no-record")
    _, other, _ = cli(capsys, "run", "pendulum", "--seed", "6", "--json", "--no-record")
    assert first == second
    assert json.loads(first)["metrics"] != json.loads(other)["metrics"]


def test_table_and_exit_status_of_a_failing_spec(capsys):
    # An observer that trusts the noisy measurement too much: noisy estimate, saturating torque.
    code, out, _ = cli(capsys, "run", "pendulum", "--set", "process_noise=1000", "--no-record")
    assert code == 1
    assert "estimate_error_rms" in out and "FAIL" in out


def test_linearize_json_and_discrete(capsys):
    code, out, _ = cli(capsys, "linearize", "pendulum", "--at", "upright", "--json")
    data = json.loads(out)
    assert code == 0 and data["dt"] is None
    assert np.allclose(data["A"], [[0.0, 1.0], [0.75, 0.0]], atol=1e-8)
    assert data["states"] == ["theta", "theta_dot"] and data["inputs"] == ["torque"] and data["outputs"] == ["theta"]
    assert data["operating_point"]["name"] == "upright"
    code, out, _ = cli(capsys, "linearize", "pendulum", "--dt", "0.01", "--json")
    assert json.loads(out)["dt"] == pytest.approx(0.01)
    code, out, _ = cli(capsys, "linearize", "pendulum", "--at", "hanging")
    assert code == 0 and "A  (rows: theta, theta_dot" in out


def test_student_controller_from_a_file(capsys, tmp_path):
    script = tmp_path / "my_ctrl.py"
    script.write_text(
        "import numpy as np\n"
        "class PD:\n"
        "    def __init__(self, lab):\n"
        "        self.sample_time = 0.01\n"
        "        self.prev = None\n"
        "    def step(self, t, y, r):\n"
        "        e = r[0] - y[0]\n"
        "        d = 0.0 if self.prev is None else (e - self.prev) / 0.01\n"
        "        self.prev = e\n"
        "        return 30.0 * e + 5.0 * d + 1.0 * r[0]\n"
    )
    code, out, err = cli(capsys, "run", "pendulum", "--controller", f"{script}:PD", "--json", "--no-record")
    data = json.loads(out)
    assert data["controller"] == "PD" and data["design"] == {}
    assert code in (0, 1) and not err.count("Traceback")


BAD_INPUT = [
    (["run", "pendulm"], "unknown lab 'pendulm'; use one of dc_motor, "),
    (
        ["run", "pendulum", "--scenario", "swing"],
        "unknown scenario 'swing' for lab pendulum; use one of balance, linear-vs-nonlinear",
    ),
    (["run", "pendulum", "--params", "moon"], "unknown parameter set 'moon'"),
    (["run", "pendulum", "--set", "mass=2"], "unknown parameter 'mass'"),
    (["run", "pendulum", "--set", "m"], "malformed --set 'm': use NAME=VALUE"),
    (["run", "pendulum", "--set", "m=heavy"], "parameter m must be a number in [1e-06, 10000] kg; got 'heavy'"),
    (["run", "pendulum", "--duration", "nan"], "duration = nan is not accepted; use a number in (0, 100000] s"),
    (["run", "pendulum", "--duration", "-2"], "duration = -2.0 is not accepted"),
    (["run", "pendulum", "--duration", "1e12"], "duration = 1000000000000.0 is not accepted"),
    (["run", "pendulum", "--duration", "soon"], "--duration must be a number of seconds"),
    (["run", "pendulum", "--seed", "x"], "--seed must be a non-negative integer"),
    (["run", "pendulum", "--controller", "nofile.py:C"], "controller file 'nofile.py' does not exist"),
    (["run", "pendulum", "--out", "runs/x.txt"], "must end in .rrd"),
    (["linearize", "pendulum", "--at", "sideways"], "unknown operating point 'sideways'"),
    (["linearize", "pendulum", "--dt", "-1"], "dt = -1.0 is not accepted; use a number in (0, 10000] s"),
    (["run"], "the following arguments are required: lab"),
    (["fly"], "invalid choice: 'fly'"),
]


@pytest.mark.parametrize(("argv", "message"), BAD_INPUT)
def test_bad_input_is_one_line_with_exit_2(capsys, argv, message):
    code, out, err = cli(capsys, *argv)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("reglab: error: ")
    assert message in err
    assert out == ""


def _controller_file(tmp_path, body: str) -> str:
    path = tmp_path / "ctrl.py"
    path.write_text("import numpy as np\n" + body)
    return str(path)


@pytest.mark.parametrize(
    ("body", "cls", "message"),
    [
        (
            "class C:\n    def step(self, t, y, r):\n        return 0.0\n",
            "Missing",
            "has no class 'Missing'; it defines C",
        ),
        (
            "class C:\n    def step(self, t, y, r):\n        return np.zeros(3)\n",
            "C",
            "returned shape (3,) at t = 0 s; lab pendulum takes 1 input (torque)",
        ),
        (
            "class C:\n    def step(self, t, y, r):\n        return float('nan')\n",
            "C",
            "returned a non-finite value for input torque",
        ),
        ("class C:\n    pass\n", "C", "has no step(t, y, r) method"),
        ("import nonexistent_module\n", "C", "failed to import: ModuleNotFoundError"),
        (
            "from reglab.controllers import ObserverStateFeedback\n"
            "class C(ObserverStateFeedback):\n"
            "    def __init__(self, lab):\n"
            "        super().__init__(lab.linearize(), 0.01, Q1=np.eye(3), Q2=1, R1=1, R2=1e-6, N=[[0], [1]])\n",
            "C",
            "Q1 must be 2x2 to match M; got shape (3, 3)",
        ),
    ],
)
def test_bad_controllers_are_one_line_with_exit_2(capsys, tmp_path, body, cls, message):
    code, _out, err = cli(
        capsys, "run", "pendulum", "--controller", f"{_controller_file(tmp_path, body)}:{cls}", "--no-record"
    )
    assert code == 2, err
    assert err.count("\n") == 1 and message in err


def test_mjcf_that_does_not_compile(capsys, broken_lab):
    code, _, err = cli(capsys, "run", "test_cli:BrokenLab", "--no-record")  # a lab as MODULE:CLASS
    assert code == 2
    assert err.count("\n") == 1 and "the MJCF of lab broken (broken.xml) does not compile" in err


def test_bad_input_does_not_touch_an_existing_recording(capsys, tmp_path):
    path = tmp_path / "keep.rrd"
    cli(capsys, "run", "pendulum", "--out", str(path))
    before = path.read_bytes()
    for argv in (["--set", "m=-1"], ["--duration", "nan"], ["--controller", "nofile.py:C"]):
        code, _, _ = cli(capsys, "run", "pendulum", "--out", str(path), *argv)
        assert code == 2
        assert path.read_bytes() == before


def test_divergence_is_one_line_and_keeps_the_recording(capsys, tmp_path):
    ctrl = _controller_file(tmp_path, "class C:\n    def step(self, t, y, r):\n        return 20.0\n")
    path = tmp_path / "div.rrd"
    code, _, err = cli(
        capsys,
        "run",
        "pendulum",
        "--controller",
        f"{ctrl}:C",
        "--out",
        str(path),
        "--set",
        "noise_width=0",
        "--duration",
        "100",
    )
    assert code == 2 and err.count("\n") == 1
    assert "diverged" in err and "samples before it are in" in err
    assert path.stat().st_size > 1000


def test_real_process_exit_status_and_no_traceback(tmp_path):
    env_run = [sys.executable, "-m", "reglab"]
    bad = subprocess.run([*env_run, "run", "pendulum", "--set", "m=-1"], capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and bad.stderr.count("\n") == 1
    good = subprocess.run([*env_run, "run", "pendulum", "--json"], capture_output=True, text=True, cwd=tmp_path)
    assert good.returncode == 0, good.stderr
    assert json.loads(good.stdout)["recording"] == str(Path("runs") / "pendulum.rrd")
    assert (tmp_path / "runs" / "pendulum.rrd").is_file()


def test_a_run_of_ones_own_controller_records_beside_the_reference(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "mine.py"
    path.write_text("class Mine:\n    def step(self, t, y, r):\n        return 0.0\n")
    assert main(["run", "pendulum", "--duration", "0.5"]) in (0, 1)
    reference = (tmp_path / "runs" / "pendulum.rrd").read_bytes()
    main(["run", "pendulum", "--duration", "0.5", "--controller", f"{path}:Mine"])
    assert (tmp_path / "runs" / "pendulum-Mine.rrd").is_file()
    assert (tmp_path / "runs" / "pendulum.rrd").read_bytes() == reference
    capsys.readouterr()


def test_a_controllers_error_names_the_students_own_line_and_traceback_prints_it_all(capsys, tmp_path):
    path = tmp_path / "deep.py"
    path.write_text(
        "import numpy as np\n"
        "class Deep:\n"
        "    def __init__(self, lab):\n"
        "        self.gain = np.ones(3)\n"
        "    def step(self, t, y, r):\n"
        "        return np.linalg.solve(np.zeros((2, 2)), self.gain[:2])\n"
    )
    code = main(["run", "pendulum", "--controller", f"{path}:Deep", "--no-record"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "LinAlgError" in err and "(deep.py line 6)" in err
    code = main(["run", "pendulum", "--controller", f"{path}:Deep", "--no-record", "--traceback"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback (most recent call last)" in err and "numpy" in err and 'deep.py", line 6' in err
    path.write_text(
        "class Bad:\n"
        "    def __init__(self, lab):\n"
        "        self.x = lab.params.nope\n"
        "    def step(self, t, y, r):\n"
        "        return 0.0\n"
    )
    code = main(["run", "pendulum", "--controller", f"{path}:Bad", "--no-record"])
    err = capsys.readouterr().err
    assert code == 2 and "controller Bad(lab) failed: AttributeError" in err and "(deep.py line 3)" in err
