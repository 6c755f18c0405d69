"""Two masses and a spring (thesis 2.4): MuJoCo against the eigenmode solution, and the delayed block diagram."""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest
from reglab.analysis import ReglabError
from reglab.labs.two_masses import TwoMassesLab, delayed_coupling

import reglab
from reglab.cli.commands import main

# The default parameters, typed in: m1 = 1 kg, m2 = 2 kg, K = 100 N/m, L = 0.5 m, F = 10 N for 1 s.
M1, M2, K, L, F0 = 1.0, 2.0, 100.0, 0.5, 10.0
W = math.sqrt(K * (M1 + M2) / (M1 * M2))  # 12.247 rad/s


@pytest.fixture(scope="module")
def run():
    lab = TwoMassesLab()
    return lab, reglab.run(lab)


def test_mujoco_matches_the_eigenmode_solution(run):
    lab, result = run
    assert lab.plant.frequency == pytest.approx(W, rel=1e-12)
    # RK4 at 1 ms: omega dt = 0.012, error ~ (omega dt)^4 per radian of phase: 1e-10 m here.
    assert result.metrics["position_error"] < 1e-8
    assert result.metrics["energy_error"] < 1e-9  # E = W: nothing dissipates
    assert result.metrics["frequency_error"] < 1e-4  # zero crossings between 10 ms samples
    assert result.passed, result.table()


def test_the_eigenmode_solution_is_the_linear_model_python_control_simulates(run):
    lab, result = run
    traj = result.trajectory
    A, B, C = lab.plant.analytic_linearization()
    plant = control.ss(A, B, C, 0)
    # Zero-order hold: the force is held over each 10 ms sample, as the runner holds it.
    discrete = control.c2d(plant, traj.sample_time, "zoh")
    # The linear model is in deviations from rest (x1 = 0, x2 = L), from which the push starts.
    y = control.forced_response(discrete, traj.time, traj["input.force"]).outputs
    assert np.max(np.abs(y[0] - traj["derived.x1_analytic"])) < 1e-10
    assert np.max(np.abs(y[1] + L - traj["derived.x2_analytic"])) < 1e-10


def test_momentum_is_the_impulse_and_the_centre_of_mass_coasts(run):
    _, result = run
    traj = result.trajectory
    t = traj.time
    momentum = M1 * traj["state.x1_dot"] + M2 * traj["state.x2_dot"]
    coasting = t > 1.0 + 1e-9
    assert np.max(np.abs(momentum[coasting] - F0 * 1.0)) < 1e-9
    # While pushed, the centre of mass accelerates at F / (m1 + m2) whatever the spring does.
    pushed = t <= 1.0 + 1e-9
    centre = (M1 * traj["state.x1"] + M2 * traj["state.x2"]) / (M1 + M2)
    expected = M2 * L / (M1 + M2) + F0 / (M1 + M2) * t**2 / 2
    assert np.max(np.abs(centre[pushed] - expected[pushed])) < 1e-9


def test_linearization_and_mode_shapes(capsys):
    lab = TwoMassesLab()
    plant = lab.linearize("rest")
    A, B, _ = lab.plant.analytic_linearization()
    # A linear model: central differences are exact up to round-off.
    assert np.allclose(plant.A, A, atol=1e-8) and np.allclose(plant.B, B, atol=1e-8)
    eig, vectors = np.linalg.eig(plant.A)
    oscillating = np.abs(eig.imag) > 1
    assert np.allclose(np.sort(eig.imag[oscillating]), [-W, W], rtol=1e-9)
    assert np.all(np.abs(eig[~oscillating]) < 1e-6)  # the rigid-body mode, eigenvalue 0 twice
    # The oscillation leaves the centre of mass still: m1 x1 + m2 x2 = 0 in its mode shape.
    for v in vectors[:, oscillating].T:
        assert abs(M1 * v[0] + M2 * v[1]) < 1e-9 * np.abs(v).max()
    code = main(["linearize", "two_masses", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and np.allclose(data["A"], A, atol=1e-8) and data["operating_point"]["qpos"] == [0.0, L]


def test_a_block_diagram_with_a_one_step_delay_breaks_newtons_third_law():
    lab = TwoMassesLab()
    results = [delayed_coupling(lab, h) for h in (1e-3, 5e-4)]
    # First order in the step: half the step, half the error.
    assert results[0].position_error / results[1].position_error == pytest.approx(2.0, rel=0.05)
    assert results[0].momentum_error / results[1].momentum_error == pytest.approx(2.0, rel=0.05)
    # At MuJoCo's own 1 ms step: 0.36 m off (MuJoCo: 1e-10 m), 0.87 N s of momentum from nowhere,
    # and the coasting oscillation gains energy it has no source for.
    assert results[0].position_error > 0.1
    assert results[0].momentum_error > 0.5
    assert results[0].energy_growth > 1.1
    with pytest.raises(ReglabError, match=r"h = 1 is not accepted"):
        delayed_coupling(lab, 1)


def test_run_through_the_cli(capsys, tmp_path):
    out = tmp_path / "two.rrd"
    code = main(["run", "two_masses", "--json", "--out", str(out)])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["passed"] and out.is_file()
    assert set(data["metrics"]) == {"position_error", "energy_error", "frequency_error"}
    physics = TwoMassesLab().physics()
    assert physics.spring_force() == 0.0 and np.allclose(physics.positions(), [0.0, L])
