"""reglab linearize's report: poles, zeros, DC gain, controllability and observability, traps, Bode plot.

Every expected number is computed here independently of reglab.analysis.report: from a transfer
function's coefficients by hand, from the quadratic formula, or from the lab's own parameters.
"""

from __future__ import annotations

import cmath
import json
import math
import warnings

import control
import numpy as np
import pytest
from conftest import cli
from reglab.analysis import bode_figure, invariant_zeros, linear_report, minimal_realization

import reglab
from reglab.errors import ReglabError

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def values(items):
    return np.array(sorted((complex(d["re"], d["im"]) for d in items), key=lambda z: (z.real, z.imag)))


def rotated(A, B, C, D, seed=0):
    """The same system in coordinates x = T z for a random orthogonal T: nothing structural left to see."""
    T, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((len(A), len(A))))
    return control.ss(T.T @ A @ T, T.T @ B, C @ T, D)


def quadratic_roots(a, b, c):
    d = cmath.sqrt(b * b - 4 * a * c)
    return sorted(((-b - d) / (2 * a), (-b + d) / (2 * a)), key=lambda z: z.real)


# ------------------------------------------------------------------ the DC motor: poles, zeros, gain
J, b, K, R, L = 0.01, 0.1, 0.01, 1.0, 0.5


def motor():
    """Speed omega from voltage V: states (omega, current), K/((Js+b)(Ls+R)+K^2)."""
    A = np.array([[-b / J, K / J], [-K / L, -R / L]])
    return control.ss(
        A, [[0.0], [1 / L]], [[1.0, 0.0]], [[0.0]], states=["omega", "current"], inputs=["voltage"], outputs=["omega"]
    )


def test_motor_poles_zeros_and_gain_against_its_transfer_function():
    report = linear_report(motor(), input_units=["V"], output_units=["rad/s"])
    # (Js + b)(Ls + R) + K^2 = JL s^2 + (JR + bL) s + bR + K^2
    expected = quadratic_roots(J * L, J * R + b * L, b * R + K**2)
    poles = sorted((p.value for p in report.poles), key=lambda z: z.real)
    assert np.allclose(poles, expected, rtol=1e-9)
    assert poles[0].real == pytest.approx(-9.9975, abs=1e-4) and poles[1].real == pytest.approx(-2.0025, abs=1e-4)
    for p, s in zip(sorted(report.poles, key=lambda p: p.value.real), expected, strict=True):
        assert p.natural_frequency == pytest.approx(abs(s)) and p.damping == pytest.approx(1.0)
        assert p.stability == "stable" and p.controllable and p.observable
    assert report.zeros == () and report.transmission_zeros == ()
    assert report.dc_gain[0][0] == pytest.approx(K / (b * R + K**2), rel=1e-12)
    assert report.dc_gain[0][0] == pytest.approx(0.0999, abs=1e-4)
    assert "DC gain omega/voltage: 0.0999001 rad/s per V" in report.text()
    assert report.stability == "asymptotically stable"
    assert report.controllability.stable_complement and report.observability.stable_complement


def test_damping_and_natural_frequency_of_a_complex_pair():
    wn, zeta = 3.0, 0.2
    sys = control.ss([[0.0, 1.0], [-(wn**2), -2 * zeta * wn]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    report = linear_report(sys)
    for p in report.poles:
        assert p.natural_frequency == pytest.approx(wn) and p.damping == pytest.approx(zeta)
    assert report.dc_gain[0][0] == pytest.approx(1 / wn**2)


def test_dc_motor_lab_through_the_cli(capsys):
    code, out, _ = cli(capsys, "linearize", "dc_motor", "--at", "rest", "--json")
    assert code == 0
    data = json.loads(out)
    p = data["params"]
    expected = quadratic_roots(p["J"] * p["L"], p["J"] * p["R"] + p["b"] * p["L"], p["b"] * p["R"] + p["K"] ** 2)
    poles = values(data["poles"])
    # theta (the flywheel's angle) adds an exact pole at 0 to the two of the motor.
    assert np.allclose(sorted(poles, key=lambda z: z.real), [*expected, 0.0], atol=1e-6)
    assert data["dc_gain"][0][0] == pytest.approx(p["K"] / (p["b"] * p["R"] + p["K"] ** 2), rel=1e-6)
    assert data["dc_gain_units"] == [["rad/s per V"]]
    assert data["observability"]["dimension"] == 2 and not data["observability"]["detectable"]
    assert np.allclose(values(data["observability"]["missing_modes"]), [0.0], atol=1e-9)
    assert data["controllability"]["dimension"] == 3 and data["controllability"]["stabilizable"]
    minimal = data["minimal_realization"]
    assert minimal["states"] == ["omega", "current"]
    assert np.allclose(sorted(values(minimal["poles"]), key=lambda z: z.real), expected, rtol=1e-6)
    # The only invariant zero is the unobservable mode: a decoupling zero, no zero of omega/V.
    assert [z["transmission"] for z in data["zeros"]] == [False] and data["transmission_zeros"] == []
    assert data["fast_modes"] is None and data["bode"] is None


def test_dc_motor_text_keeps_the_matrices_first_and_notes_the_integrator(capsys):
    code, out, _ = cli(capsys, "linearize", "dc_motor", "--at", "rest")
    assert code == 0
    lines = out.splitlines()
    assert lines[0].startswith("dc_motor linearized at rest (continuous)")
    assert lines[1] == "A  (rows: theta, omega, current; columns: theta, omega, current)"
    assert "pure integrator of omega [rad/s] that no output sees" in out and "state theta [rad]" in out
    assert "minimal realization: 2 of 3 states (omega, current)" in out
    assert "DC gain omega/voltage: 0.0999001 rad/s per V" in out
    code, out, _ = cli(capsys, "linearize", "dc_motor", "--at", "rest", "--reduce")
    assert code == 0 and "A  (rows: omega, current; columns: omega, current)" in out


def test_discrete_poles_map_to_log_z_over_dt(capsys):
    dt = 0.01
    code, out, _ = cli(capsys, "linearize", "dc_motor", "--at", "rest", "--dt", str(dt), "--json")
    data = json.loads(out)
    assert code == 0 and data["dt"] == pytest.approx(dt)
    for pole in data["poles"]:
        z = complex(pole["re"], pole["im"])
        assert complex(pole["s"]["re"], pole["s"]["im"]) == pytest.approx(cmath.log(z) / dt)
    assert sum(pole["at_origin"] for pole in data["poles"]) == 1  # theta: z = 1
    # A sampled model keeps the static gain: its fixed point is the continuous one's.
    p = data["params"]
    assert data["dc_gain"][0][0] == pytest.approx(p["K"] / (p["b"] * p["R"] + p["K"] ** 2), rel=1e-4)
    assert "pure integrator" in " ".join(data["notes"])


# ------------------------------------------------------------------ zeros
def test_tanks_right_half_plane_zero(capsys):
    code, out, _ = cli(capsys, "linearize", "tanks", "--at", "x0", "--json")
    assert code == 0
    data = json.loads(out)
    A, B = np.array(data["A"]), np.array(data["B"])
    # det G(s) = 0 with G11 = G22 = b11/(s + a1) and G12 = G21 = a13 b32/((s + a1)(s + a3)) (the four-tank
    # structure): b11 (s + a3) = +- a13 b32.
    a3, a13, b11, b32 = -A[2, 2], A[0, 2], B[0, 0], B[2, 1]
    expected = sorted([-a3 + a13 * b32 / b11, -a3 - a13 * b32 / b11])
    assert expected[1] == pytest.approx(0.0747, abs=1e-4)
    zeros = sorted(z["re"] for z in data["zeros"])
    assert np.allclose(zeros, expected, rtol=1e-8)
    assert [z["right_half_plane"] for z in sorted(data["zeros"], key=lambda z: z["re"])] == [False, True]
    assert all(z["transmission"] for z in data["zeros"])
    code, out, _ = cli(capsys, "linearize", "tanks", "--at", "x0")
    assert "0.074743 (right half plane: non-minimum phase)" in out
    assert "DC gain (output unit per input unit)" in out and "x1 [m]" in out and "u1 [V]" in out


def test_invariant_zeros_of_a_tall_system():
    """y = [(s + 2)/((s + 1)(s + 3)), (s + 2)/((s + 4)(s + 5))] u: the zero at -2 both outputs share."""
    # Controllable canonical form of each channel, stacked: one input drives both.
    A = np.zeros((4, 4))
    A[:2, :2] = [[0.0, 1.0], [-3.0, -4.0]]  # (s + 1)(s + 3) = s^2 + 4 s + 3
    A[2:, 2:] = [[0.0, 1.0], [-20.0, -9.0]]  # (s + 4)(s + 5) = s^2 + 9 s + 20
    B = np.array([[0.0], [1.0], [0.0], [1.0]])
    C = np.array([[2.0, 1.0, 0.0, 0.0], [0.0, 0.0, 2.0, 1.0]])  # numerator s + 2
    sys = rotated(A, B, C, np.zeros((2, 1)), seed=3)
    assert np.allclose(invariant_zeros(sys), [-2.0], atol=1e-9)
    # Each output alone has the zero too; a square 1x1 cross-check against python-control.
    assert np.allclose(control.zeros(control.ss(A[:2, :2], B[:2], C[:1, :2], 0)), [-2.0])


# ------------------------------------------------------------------ controllability and observability
def test_uncontrollable_mode_found_by_its_eigenvalue():
    # x2 is neither driven nor coupled to x1: the mode at -3 is uncontrollable; rotate so no zero entry shows it.
    A = np.array([[-1.0, 0.5], [0.0, -3.0]])
    sys = rotated(A, np.array([[1.0], [0.0]]), np.array([[1.0, 1.0]]), np.zeros((1, 1)), seed=1)
    report = linear_report(sys)
    assert np.allclose(report.controllability.missing_modes, [-3.0])
    assert report.controllability.dimension == 1 and report.controllability.stable_complement
    assert report.observability.missing_modes == ()
    by_value = {round(p.value.real, 6): p for p in report.poles}
    assert not by_value[-3.0].controllable and by_value[-3.0].controllability_margin < 1e-12
    assert by_value[-1.0].controllable
    assert report.minimal.sys.nstates == 1 and np.allclose(report.minimal.poles, [-1.0])
    # An unstable uncontrollable mode: not stabilizable.
    unstable = linear_report(rotated(np.diag([-1.0, 2.0]), np.array([[1.0], [0.0]]), np.ones((1, 2)), 0 * np.eye(1)))
    assert np.allclose(unstable.controllability.missing_modes, [2.0]) and not unstable.controllability.stable_complement


def test_unobservable_mode_found_by_its_eigenvalue():
    A = np.array([[-1.0, 0.0], [0.7, -4.0]])  # x1 drives x2, but C reads only x1: the mode at -4 is unseen
    sys = rotated(A, np.array([[1.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1)), seed=2)
    report = linear_report(sys)
    assert np.allclose(report.observability.missing_modes, [-4.0]) and report.observability.stable_complement
    assert report.controllability.missing_modes == ()
    assert report.minimal.sys.nstates == 1 and np.allclose(report.minimal.poles, [-1.0])
    assert report.dc_gain[0][0] == pytest.approx(1.0)  # 1/(s + 1) at s = 0
    marginal = linear_report(control.ss(np.diag([-1.0, 0.0]), [[1.0], [1.0]], [[1.0, 0.0]], [[0.0]]))
    assert np.allclose(marginal.observability.missing_modes, [0.0]) and not marginal.observability.stable_complement


def test_repeated_eigenvalue_one_mode_controllable_one_not():
    """Two modes at -1, one input: PBH by eigenvalue alone cannot say which; the staircase keeps one."""
    sys = rotated(-np.eye(2), np.array([[1.0], [0.0]]), np.array([[1.0, 1.0]]), np.zeros((1, 1)), seed=4)
    minimal = minimal_realization(sys)
    assert minimal.sys.nstates == 1 and np.allclose(minimal.poles, [-1.0]) and np.allclose(minimal.dropped, [-1.0])
    s = 0.3 + 2.0j  # same transfer function: 1/(s + 1)
    G = minimal.sys.C @ np.linalg.solve(s * np.eye(1) - minimal.sys.A, minimal.sys.B) + minimal.sys.D
    assert G[0, 0] == pytest.approx(1 / (s + 1))


def test_dc_gain_not_defined_with_a_seen_pole_at_zero():
    sys = control.ss([[0.0, 1.0], [0.0, -2.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])  # 1/(s (s + 2))
    report = linear_report(sys)
    assert report.dc_gain is None and report.dc_gain_note == "not defined (pole at s = 0)"
    assert "DC gain: not defined (pole at s = 0)" in report.text()
    discrete = linear_report(control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]], 0.1))  # a summer: pole at z = 1
    assert discrete.dc_gain is None and discrete.dc_gain_note == "not defined (pole at z = 1)"
    assert discrete.poles[0].stability == "marginal" and discrete.poles[0].at_origin


def test_unstable_and_marginal_poles_are_named():
    report = linear_report(control.ss(np.diag([1.5, 0.0, -2.0]), np.ones((3, 1)), np.ones((1, 3)), [[0.0]]))
    kinds = {round(p.value.real, 6): p.stability for p in report.poles}
    assert kinds == {1.5: "unstable", 0.0: "marginal", -2.0: "stable"}
    assert report.stability == "unstable" and "unstable: 1.5" in report.text()


# ------------------------------------------------------------------ fast modes
def test_fast_mode_by_spread_on_a_hand_made_system():
    A = np.diag([-1.0, -2.0, -1000.0])
    sys = rotated(A, np.ones((3, 1)), np.ones((1, 3)), np.zeros((1, 1)), seed=5)
    report = linear_report(sys)
    fast = report.fast_modes
    assert fast is not None and np.allclose(fast.poles, [-1000.0])
    assert fast.spread == pytest.approx(1000.0 / np.median([1.0, 2.0]))
    assert fast.constraint is None
    assert fast.slow is not None and np.allclose(sorted(fast.slow.poles.real), [-2.0, -1.0])
    assert "666 times faster" in report.text() or "667 times faster" in report.text()
    assert (
        linear_report(control.ss(np.diag([-1.0, -2.0, -50.0]), np.ones((3, 1)), np.ones((1, 3)), 0)).fast_modes is None
    )


def test_fivebar_constraint_modes(capsys):
    from reglab.model.registry import load_lab

    code, out, _ = cli(capsys, "linearize", "fivebar", "--at", "start", "--json")
    assert code == 0
    data = json.loads(out)
    # The connect constraint's violation has a double pole at -1/timeconst (critically damped, solimp's d at
    # both ends the same): from the model's own solref, not from the report.
    model = load_lab("fivebar").mujoco_model()
    timeconst = max(float(model.eq_solref[0, 0]), 2 * float(model.opt.timestep))
    fast = values(data["fast_modes"]["poles"])
    assert len(fast) == 4 and np.allclose(fast, -1 / timeconst, rtol=0.05)
    assert data["fast_modes"]["constraint"] is not None and data["fast_modes"]["spread"] is None
    # The other four poles are the free mechanism's (no gravity, no damping): a double integrator per degree
    # of freedom, at 0 within the linearization's resolution.
    slow = [p for p in data["poles"] if p["at_origin"]]
    assert len(slow) == 4 and max(abs(complex(p["re"], p["im"])) for p in slow) < 1e-2
    assert data["slow_model"]["states"] and len(data["slow_model"]["states"]) == 4
    assert data["dc_gain"] is None
    # The controllability matrix's rank is wrong here; the staircase is not.
    assert data["controllability"]["dimension"] == 8 and data["controllability"]["matrix_rank"] < 8
    code, out, _ = cli(capsys, "linearize", "fivebar", "--at", "start")
    assert "equality constraint's stabilization (solref), not the mechanism's dynamics" in out
    assert "no spread can be measured" in out


# ------------------------------------------------------------------ Bode plot
def test_bode_writes_a_png(capsys, tmp_path):
    path = tmp_path / "bode.png"
    code, out, err = cli(capsys, "linearize", "tanks", "--at", "x0", "--bode", str(path))
    assert code == 0, err
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE and len(data) > 20_000
    assert f"Bode plot: {path} (4 of 4 input-output pairs" in out
    code, out, _ = cli(capsys, "linearize", "dc_motor", "--bode", str(tmp_path / "m.png"), "--json")
    assert code == 0 and json.loads(out)["bode"]["pairs"] == [["voltage", "omega"]]


def resolvent_response(sys, w, dt=None):
    """D + C (zI - A)^-1 B at z = j w (continuous) or exp(j w dt): the formula bode_figure once looped over."""
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (sys.A, sys.B, sys.C, sys.D))
    z = 1j * w if dt is None else np.exp(1j * w * dt)
    return np.stack([D + C @ np.linalg.solve(zk * np.eye(len(A)) - A, B) for zk in z], axis=-1)


@pytest.mark.parametrize("dt", [None, 1.0])
def test_bode_response_is_the_resolvent_formula(tmp_path, dt):
    """python-control's frequency_response (bode_figure's) against D + C (zI - A)^-1 B, MIMO tanks."""
    sys = reglab.load_lab("tanks").linearize()
    if dt is not None:
        sys = control.c2d(sys, dt)
    assert sys.ninputs == 2 and sys.noutputs == 2
    top = 10.0 if dt is None else math.pi / dt  # discrete: up to the Nyquist frequency, z = exp(j w dt)
    w = np.logspace(-4, math.log10(top), 300)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="__call__: evaluation above Nyquist frequency")
        response = np.asarray(control.frequency_response(sys, w).frdata)
    expected = resolvent_response(sys, w, dt)
    assert response.shape == expected.shape == (2, 2, len(w))
    error = np.abs(response - expected).max(axis=(0, 1))
    assert np.all(error <= 1e-9 * np.abs(expected).max(axis=(0, 1)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning, however the top of the default range (pi/dt) rounds
        plot = bode_figure(sys, tmp_path / "tanks.png", input_units=["V", "V"], output_units=["m", "m"])
    assert (tmp_path / "tanks.png").read_bytes()[:8] == PNG_SIGNATURE
    assert len(plot.pairs) == 4 and not plot.skipped
    assert dt is None or plot.omega[1] == pytest.approx(math.pi / dt)


def test_bode_skips_pairs_with_zero_gain(tmp_path):
    sys = control.ss([[-1.0]], [[1.0]], [[1.0], [0.0]], [[0.0], [0.0]], inputs=["u"], outputs=["y", "nothing"])
    plot = bode_figure(sys, tmp_path / "b.png", input_units=["V"], output_units=["m", "m"])
    assert plot.pairs == (("u", "y"),) and plot.skipped == (("u", "nothing"),)
    assert (tmp_path / "b.png").read_bytes()[:8] == PNG_SIGNATURE


@pytest.mark.parametrize(
    "where, message",
    [
        ("missing/bode.png", "does not exist; give a path in an existing folder"),
        ("bode.jpg", "must end in .png"),
    ],
)
def test_bode_bad_path_is_one_line_exit_2(capsys, tmp_path, where, message):
    code, out, err = cli(capsys, "linearize", "dc_motor", "--bode", str(tmp_path / where))
    assert code == 2 and out == ""
    assert err.startswith("reglab: error: --bode ") and message in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_report_errors_are_reglab_errors():
    with pytest.raises(ReglabError, match="input_units has 2 entries; the system has 1"):
        linear_report(motor(), input_units=["V", "A"])
    with pytest.raises(ReglabError, match=r"control\.StateSpace"):
        linear_report(control.tf([1], [1, 1]))


def test_json_has_the_new_keys_and_keeps_the_old(capsys):
    code, out, _ = cli(capsys, "linearize", "pendulum", "--at", "upright", "--json")
    data = json.loads(out)
    assert code == 0
    old = {"lab", "params", "operating_point", "dt", "states", "inputs", "outputs", "A", "B", "C", "D"}
    new = {"poles", "zeros", "transmission_zeros", "dc_gain", "dc_gain_units", "controllability", "observability"}
    new |= {"minimal_realization", "fast_modes", "slow_model", "notes", "bode", "stability"}
    assert old | new <= set(data)
    # theta'' = 0.75 theta + 0.75 U (the pendulum upright, g = 1): poles +-sqrt(0.75), gain -1 rad per N m.
    A, B = np.array(data["A"]), np.array(data["B"])
    assert np.allclose(sorted(p["re"] for p in data["poles"]), [-math.sqrt(A[1, 0]), math.sqrt(A[1, 0])])
    assert data["dc_gain"][0][0] == pytest.approx(-B[1, 0] / A[1, 0])
    assert data["stability"] == "unstable"
    assert {p["stability"] for p in data["poles"]} == {"stable", "unstable"}
