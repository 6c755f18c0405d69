"""`reglab linearize` as a student runs it: every MuJoCo lab, every operating point, continuous and discrete.

The analytic linearizations are typed in from the thesis (docs/thesis.md) (pendulum, the four tanks'
(3.12)), not read from the labs; the discrete models are checked against the
continuous ones through their eigenvalues (``exp(lambda dt)``).
"""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

import reglab
from reglab.cli.commands import main

#: Every registered lab with a MuJoCo model (an LTI lab's linearize is its plant: tests/test_feedforward.py).
NAMES = [name for name in reglab.lab_names() if reglab.load_lab(name).model is not None]


def linearize(capsys, *argv) -> dict:
    code = main(["linearize", *argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


@pytest.mark.parametrize("name", NAMES)
def test_every_lab_linearizes_at_every_operating_point(capsys, name):
    lab = reglab.load_lab(name)
    m = lab.model
    n = 2 * m.nv + m.na
    dt = lab.control_period
    h = lab.plant.plant_timestep()
    for point in lab.operating_points:
        continuous = linearize(capsys, name, "--at", point)
        discrete = linearize(capsys, name, "--at", point, "--dt", str(dt))
        A, Ad = np.array(continuous["A"]), np.array(discrete["A"])
        assert A.shape == (n, n) and Ad.shape == (n, n) and np.all(np.isfinite(A)) and np.all(np.isfinite(Ad))
        assert np.array(continuous["B"]).shape == (n, m.nu) and continuous["dt"] is None
        assert discrete["dt"] == pytest.approx(dt) and continuous["operating_point"]["name"] == point
        assert continuous["states"] == discrete["states"] and len(continuous["outputs"]) == len(lab.outputs)
        assert np.allclose(A, lab.linearize(point).A, rtol=0, atol=0)
        # Each mode slow enough to be sampled (|lambda| dt < 0.5) reappears as exp(lambda dt).  The discrete
        # map is MuJoCo's semi-implicit Euler step composed dt / h times: (1 + lambda h)^(dt/h) differs from
        # exp(lambda dt) by about dt h lambda^2 / 2; the bound is twice that.
        mu = np.linalg.eigvals(Ad)
        for lam in np.linalg.eigvals(A):
            if abs(lam) * dt < 0.5:
                assert np.min(np.abs(mu - np.exp(lam * dt))) <= dt * h * abs(lam) ** 2 + 1e-6, (point, lam)


@pytest.mark.parametrize("params", ["thesis", "physical"])
@pytest.mark.parametrize("at", ["upright", "hanging"])
def test_pendulum_through_the_cli_against_spec(capsys, params, at):
    g = {"thesis": 1.0, "physical": 9.81}[params]
    # Thesis Lab 3: A = [[0, 1], [+-H m g / (2 J), 0]], B = [0, 1/J], C = [1, 0]; m = 1, H = 2, J = 4/3.
    A = np.array([[0.0, 1.0], [(1 if at == "upright" else -1) * 2 * 1 * g / (2 * 4 / 3), 0.0]])
    B = np.array([[0.0], [0.75]])
    data = linearize(capsys, "pendulum", "--params", params, "--at", at)
    assert np.allclose(data["A"], A, atol=1e-8) and np.allclose(data["B"], B, atol=1e-8)
    assert np.allclose(data["C"], [[1.0, 0.0]], atol=1e-8)
    dt = 0.01
    data = linearize(capsys, "pendulum", "--params", params, "--at", at, "--dt", str(dt))
    exact = control.c2d(control.ss(A, B, [[1.0, 0.0]], 0), dt)
    # Semi-implicit Euler at h = 1 ms composed 10 times: O(dt h ||A||^2) from the exact map.
    bound = 2 * dt * 1e-3 * max(np.abs(A).max() ** 2, 1.0)
    assert np.abs(np.array(data["A"]) - exact.A).max() < bound
    assert np.abs(np.array(data["B"]) - exact.B).max() < bound


def test_tanks_through_the_cli_against_3_12(capsys):
    # Thesis (3.12), typed in; printed to 4-6 significant digits, hence 1e-5.
    A = [[-0.03924, 0, 0.056057, 0], [0, -0.03924, 0, 0.056057], [0, 0, -0.056057, 0], [0, 0, 0, -0.056057]]
    B = [[0.03, 0], [0, 0.03], [0, 0.07], [0.07, 0]]
    data = linearize(capsys, "tanks", "--params", "thesis", "--at", "x0")
    assert np.allclose(data["A"], A, atol=1e-5) and np.allclose(data["B"], B, atol=1e-5)
    assert np.allclose(data["C"], np.eye(4)[:2], atol=1e-12)
    assert np.allclose(data["operating_point"]["act"], [1.27421, 1.27421, 0.624363, 0.624363], atol=1e-5)
    discrete = linearize(capsys, "tanks", "--params", "thesis", "--at", "x0", "--dt", "10")
    exact = control.c2d(control.ss(A, B, np.eye(4)[:2], 0), 10.0)
    # Ten RK4-model steps of 1 s linearized as Euler: O(dt h ||A||^2) = 10 * 1 * 0.056^2 = 0.03 from exact.
    assert np.abs(np.array(discrete["A"]) - exact.A).max() < 0.03
