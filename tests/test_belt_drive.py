"""The belt drive (thesis 2.3): MuJoCo's joint equality constraint against the reduced ODE and its own theory."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest
from conftest import cli
from reglab.analysis import ReglabError
from reglab.labs.belt_drive import BeltDriveLab
from rerun.chunk import RrdReader

import reglab

# The default parameters, typed in (not read from the lab): r1/r2 = 1/3, J1 = 1e-3, J2 = 5e-2, M = 0.1.
RATIO, J1, J2, M = 1 / 3, 1e-3, 5e-2, 0.1
JEFF = J1 + J2 * RATIO**2


@pytest.fixture(scope="module")
def run():
    lab = BeltDriveLab()
    return lab, reglab.run(lab)


def test_mujoco_follows_the_reduced_ode(run):
    lab, result = run
    traj = result.trajectory
    t, theta1 = traj.time, traj["state.theta1"]
    assert lab.plant.effective_inertia == pytest.approx(JEFF, rel=1e-12)
    # Constant torque from rest: theta1 = M t^2 / (2 Jeff), 30.5 rad at t = 2 s.
    k = np.searchsorted(t, 2.0)
    assert theta1[k] == pytest.approx(M * 2.0**2 / (2 * JEFF), abs=1e-5)
    # The reduced ODE beside it (exact for the held torque): within the spec's 1e-5 rad all along.
    assert result.metrics["theta1_error"] < 1e-5
    # The belt holds: away from the torque's steps (50 ms = 25 tc) the large wheel turns r1/r2 as fast,
    # to round-off; right after a step the slip changes by 2 |steady slip| at the mode's rate, ~1/tc.
    steady = np.min(np.abs(t[:, None] - np.array([0.0, 2.0, 3.0])), axis=1) > 0.05
    speed_ratio = traj["state.theta2_dot"][steady] / traj["state.theta1_dot"][steady]
    assert np.max(np.abs(speed_ratio - RATIO)) < 1e-9
    slip_rate = traj["state.theta2_dot"] - RATIO * traj["state.theta1_dot"]
    assert np.max(np.abs(slip_rate)) < 2 * 1.04e-6 / 2e-3
    assert result.passed, result.table()


def test_the_slip_is_what_the_soft_constraint_predicts(run):
    lab, result = run
    traj = result.trajectory
    t, slip = traj.time, traj["derived.slip"]
    c = lab.plant.soft_constraint()
    # MuJoCo's own numbers (efc_R and efc_KBIP), derived from solref/solimp.
    d = mujoco_data(lab)
    assert d.efc_R[0] == pytest.approx(c["R"], rel=1e-9) and d.efc_KBIP[0, 2] == pytest.approx(0.999)
    assert d.efc_KBIP[0, 0] * d.efc_KBIP[0, 2] == pytest.approx(c["k"], rel=1e-9)
    # Steady slip under +M and -M: R a0 / (A k), a0 = -(r1/r2) M / J1.
    steady = c["R"] * (-RATIO * M / J1) / (c["A"] * c["k"])
    assert steady == pytest.approx(-1.0373e-6, rel=1e-3)
    for when, sign in ((1.9, 1.0), (2.9, -1.0)):
        assert slip[np.searchsorted(t, when)] == pytest.approx(sign * steady, rel=1e-6)
    assert result.metrics["constraint_violation"] == pytest.approx(abs(steady), rel=1e-3)
    # Momentum: J1 theta1'' + (r1/r2) J2 theta2'' = M exactly, so theta1 - reduced = -(r1/r2)(J2/Jeff) slip.
    identity = traj["derived.theta1_error"] + RATIO * J2 / JEFF * slip
    assert np.max(np.abs(identity)) < 1e-10


def test_the_belt_force_and_its_transient(run):
    lab, result = run
    traj = result.trajectory
    t, force, reduced = traj.time, traj["derived.belt_force"], traj["derived.belt_force_reduced"]
    F = J2 * RATIO * M / (0.15 * JEFF)  # J2 r1 M / (r2^2 Jeff) = J2 (r1/r2) M / (r2 Jeff)
    assert reduced[np.searchsorted(t, 1.0)] == pytest.approx(F, rel=1e-12)
    steady = (np.abs(t - 1.0) < 0.9) | (np.abs(t - 2.5) < 0.4)
    assert np.max(np.abs(force[steady] - reduced[steady])) < 1e-6 * F
    # At the reversal (M -> -M) the belt carries only A / (A + R) of the change at once.
    k = np.searchsorted(t, 2.0)
    carried = lab.plant.soft_constraint()["carried"]
    assert force[k] == pytest.approx(F - carried * 2 * F, rel=1e-4)
    assert result.metrics["force_error"] == pytest.approx(2 * (1 - carried), rel=1e-3)


def mujoco_data(lab):
    import mujoco

    d = mujoco.MjData(lab.model)
    d.ctrl[0] = M
    mujoco.mj_forward(lab.model, d)
    return d


def test_a_softer_belt_slips_as_tc_squared_and_fails_the_spec(run):
    _, stiff = run
    soft = reglab.run(BeltDriveLab(overrides={"constraint_timeconst": 0.01}))
    # k = 1 / (d tc^2) and nothing else depends on tc at steady state: 5x tc, 25x slip.
    ratio = soft.metrics["constraint_violation"] / stiff.metrics["constraint_violation"]
    assert ratio == pytest.approx(25.0, rel=2e-3)
    assert not soft.passed


def test_linearization_is_the_reduced_model_plus_the_belts_mode(capsys):
    lab = BeltDriveLab()
    plant = lab.linearize("rest")
    c = lab.plant.soft_constraint()
    eig = np.sort_complex(np.linalg.eigvals(plant.A))
    # The slip's mode: s^2 + A/(A+R) (b s + k) = 0, -497 +- 41j.
    mode = np.sort_complex(np.roots([1.0, c["carried"] * c["b"], c["carried"] * c["k"]]))
    assert np.allclose(eig[:2], mode, rtol=1e-6)
    assert np.all(np.abs(eig[2:]) < 1e-3)  # the rigid rotation: a double integrator
    # Well below the belt's mode, theta1 / M is the reduced ODE's 1 / (Jeff s^2): (w / 500)^2 apart.
    A, B, C = lab.plant.analytic_linearization()
    reduced = control.ss(A, B, C, 0)
    for w in (0.1, 1.0, 10.0):
        full = control.evalfr(plant[0, 0], 1j * w)
        assert full == pytest.approx(control.evalfr(reduced, 1j * w), rel=3 * (w / 500) ** 2 + 1e-9)
    code, out, _ = cli(capsys, "linearize", "belt_drive", "--at", "rest", "--json")
    data = json.loads(out)
    assert code == 0 and np.allclose(data["A"], plant.A) and data["states"][:2] == ["theta1", "theta2"]


def test_run_through_the_cli_with_a_recording(capsys, tmp_path):
    out = tmp_path / "belt.rrd"
    code, text, _ = cli(capsys, "run", "belt_drive", "--json", "--out", str(out))
    data = json.loads(text)
    assert code == 0 and data["passed"] and data["scenario"] == "spin-up"
    entities = set(RrdReader(str(out)).store().schema().entity_paths())
    assert {"/world/wheel1", "/world/wheel2", "/signals/derived/slip", "/signals/derived/theta1_reduced"} <= entities


def test_bad_parameters_are_refused_in_one_line():
    with pytest.raises(ReglabError, match=r"constraint_timeconst = 0.001 s is below 2 timestep"):
        BeltDriveLab(overrides={"constraint_timeconst": 1e-3})
    assert BeltDriveLab().physics().slip(RATIO) == 0.0
