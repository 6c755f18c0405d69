"""The thesis's ARE solver against python-control, and its checks."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg
from reglab.analysis import RiccatiError, care_residual, is_detectable, is_stabilizable, solve_are


def random_stabilizable(rng: np.random.Generator):
    n = int(rng.integers(1, 7))
    return _stabilizable_problem(rng, n, int(rng.integers(1, n + 1)))


def _stabilizable_problem(rng: np.random.Generator, n: int, nu: int):
    """A random (A, B, M, Q1, Q2): (A, B) stabilizable, (A, M) detectable, Q1 and Q2 positive definite."""
    nz = int(rng.integers(1, n + 1))
    while True:
        A = rng.normal(size=(n, n))
        B = rng.normal(size=(n, nu))
        M = rng.normal(size=(nz, n))
        if is_stabilizable(A, B) and is_detectable(A, M):
            break
    R1 = rng.normal(size=(nz, nz))
    Q1 = R1 @ R1.T + 0.1 * np.eye(nz)
    R2 = rng.normal(size=(nu, nu))
    Q2 = R2 @ R2.T + 0.1 * np.eye(nu)
    return A, B, M, Q1, Q2


@pytest.mark.parametrize("method", ["eigenvectors", "schur"])
def test_matches_python_control_on_random_systems(method):
    rng = np.random.default_rng(20090611)
    worst = 0.0
    for _ in range(150):
        A, B, M, Q1, Q2 = random_stabilizable(rng)
        S = solve_are(A, B, M, Q1, Q2, method=method)
        Qz = M.T @ Q1 @ M
        S_ref, _, _ = control.care(A, B, (Qz + Qz.T) / 2, Q2)
        worst = max(worst, np.linalg.norm(S - S_ref) / max(1.0, np.linalg.norm(S_ref)))
        assert care_residual(A, B, M, Q1, Q2, S) < 1e-9
        # The stabilizing solution: A - B Q2^-1 B^T S is Hurwitz.
        assert np.linalg.eigvals(A - B @ np.linalg.solve(Q2, B.T @ S)).real.max() < 0
    # Both solvers are backward stable; agreement is limited by the conditioning of random AREs.
    assert worst < 1e-7


def test_solution_is_real_symmetric_with_complex_eigenvectors():
    # A lightly damped oscillator gives complex Hamiltonian eigenvectors.
    A = np.array([[0.0, 1.0], [-4.0, -0.01]])
    B = np.array([[0.0], [1.0]])
    S = solve_are(A, B, np.eye(2), np.eye(2), [[1.0]])
    assert S.dtype == float
    assert np.allclose(S, S.T)
    assert np.linalg.eigvalsh(S).min() > 0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"A": np.ones((2, 3))}, "A must be square"),
        ({"B": np.ones((3, 1))}, "B must have as many rows as A"),
        ({"M": np.ones((1, 3))}, "M must have as many columns as A"),
        ({"Q1": np.eye(3)}, "Q1 must be 2x2"),
        ({"Q2": np.eye(2)}, "Q2 must be 1x1"),
        ({"A": [[np.nan, 0], [0, 1]]}, "A must be finite"),
        ({"Q1": [[1.0, 2.0], [0.0, 1.0]]}, "Q1 must be symmetric"),
        ({"Q1": [[-1.0, 0.0], [0.0, 1.0]]}, "Q1 must be positive semidefinite"),
        ({"Q2": [[0.0]]}, "Q2 must be positive definite"),
    ],
)
def test_dimension_and_value_checks_name_the_matrix(kwargs, name):
    args = {"A": [[0.0, 1.0], [0.75, 0.0]], "B": [[0.0], [0.75]], "M": np.eye(2), "Q1": np.eye(2), "Q2": [[1.0]]}
    args.update(kwargs)
    with pytest.raises(RiccatiError, match=name):
        solve_are(args["A"], args["B"], args["M"], args["Q1"], args["Q2"])


def test_unstabilizable_system_is_refused():
    A = np.diag([1.0, -1.0])  # the unstable mode at +1 is not reached by B
    B = np.array([[0.0], [1.0]])
    with pytest.raises(RiccatiError, match=r"not stabilizable.*1"):
        solve_are(A, B)


def test_unpenalized_unstable_mode_is_stabilized():
    # Not detectable (the mode at +1 is not penalized), yet a stabilizing solution exists: only
    # unobservable modes on the imaginary axis rule it out.  Mode 1: 2s - s^2 = 0 -> s = 2 (not 0,
    # which leaves it unstable); mode 2: -2s + 1 - s^2 = 0 -> s = sqrt(2) - 1.
    A = np.diag([1.0, -1.0])
    B = np.eye(2)
    assert not is_detectable(A, [[0.0, 1.0]])
    for method in ("eigenvectors", "schur"):
        S = solve_are(A, B, M=[[0.0, 1.0]], Q1=[[1.0]], Q2=np.eye(2), method=method)
        assert np.allclose(S, np.diag([2.0, np.sqrt(2.0) - 1.0]), atol=1e-12)


@pytest.mark.parametrize("method", ["eigenvectors", "schur"])
def test_zero_state_weight_gives_the_stabilizing_solution(method):
    # A = 1, B = 1, Q1 = 0, Q2 = 1: 2S - S^2 = 0 has S = 0 and S = 2; only S = 2 makes A - B S = -1 stable.
    S = solve_are(1.0, 1.0, 1.0, 0.0, 1.0, method=method)
    assert np.allclose(S, [[2.0]], atol=1e-12)


@pytest.mark.parametrize(
    ("A", "B", "M", "mode"),
    [
        # An integrator that the cost does not see: S = 0 "solves" it but nothing stabilizes it optimally.
        (np.diag([0.0, -1.0]), [[1.0], [1.0]], [[0.0, 1.0]], r"at 0\b"),
        # An undamped oscillator with no state weight: modes at +-1j.
        ([[0.0, 1.0], [-1.0, 0.0]], [[0.0], [1.0]], np.zeros((1, 2)), r"at 0\+1j, 0-1j"),
    ],
)
def test_unobservable_mode_on_the_imaginary_axis_is_refused(A, B, M, mode):
    for method in ("eigenvectors", "schur"):
        with pytest.raises(RiccatiError, match=r"unobservable mode\(s\) on the imaginary axis " + mode) as info:
            solve_are(A, B, M, [[1.0]], [[1.0]], method=method)
        assert "\n" not in str(info.value)


def test_stable_uncontrollable_mode_is_fine():
    # Stabilizable (the uncontrollable mode at -1 is stable): a solution exists.
    A = np.diag([1.0, -1.0])
    B = np.array([[1.0], [0.0]])
    S = solve_are(A, B)
    S_ref, _, _ = control.care(A, B, np.eye(2), np.eye(1))
    assert np.allclose(S, S_ref, atol=1e-10)


def test_thesis_pendulum_gain():
    # Thesis 3.4: A = [[0, 1], [0.75, 0]], B = [0, 0.75]^T, Q1 = diag(1000, 1000), Q2 = 1.
    A = np.array([[0.0, 1.0], [0.75, 0.0]])
    B = np.array([[0.0], [0.75]])
    S = solve_are(A, B, np.eye(2), np.diag([1000.0, 1000.0]), [[1.0]])
    L = B.T @ S
    assert np.allclose(L, [[32.6386, 32.9702]], atol=1e-4)


@pytest.mark.parametrize("name", ["A", "B", "M", "Q1", "Q2"])
def test_complex_input_is_refused_not_truncated(name):
    args = {"A": [[0.0, 1.0], [0.75, 0.0]], "B": [[0.0], [0.75]], "M": np.eye(2), "Q1": np.eye(2), "Q2": [[1.0]]}
    # A complex array with the same real part: converting it to float would silently drop 1e-3j.
    args[name] = np.asarray(args[name]) + 1e-3j
    with pytest.raises(RiccatiError, match=rf"^{name} must be a real matrix; got a complex array .*real matrices"):
        solve_are(args["A"], args["B"], args["M"], args["Q1"], args["Q2"])


def test_helpers_refuse_complex_input():
    with pytest.raises(RiccatiError, match="B must be a real matrix"):
        is_stabilizable(np.eye(2), [[1.0], [1j]])
    with pytest.raises(RiccatiError, match="C must be a real matrix"):
        is_detectable(np.eye(2), [[1.0, 1j]])
    with pytest.raises(RiccatiError, match="S must be a real matrix"):
        care_residual(1.0 * np.eye(1), np.eye(1), np.eye(1), np.eye(1), np.eye(1), np.eye(1) + 1j)


def badly_scaled(rng: np.random.Generator):
    """A random stabilizable-detectable system (n 2..6, m 1..3) in badly scaled units: x_new = diag(10^k) x."""
    n, nu = int(rng.integers(2, 7)), int(rng.integers(1, 4))
    A, B, M, Q1, Q2 = _stabilizable_problem(rng, n, nu)
    d = 10.0 ** rng.uniform(-3.0, 3.0, size=n)
    return A * d[:, None] / d, B * d[:, None], M / d, Q1, Q2


def test_matches_scipy_on_badly_scaled_systems():
    # The old solver's absolute tolerances refused 5 of these 50 (and its Schur method was 8e-6 from
    # SciPy on others); balancing makes each the unscaled problem again, up to exact powers of two.
    rng = np.random.default_rng(20090611)
    compared = 0
    for _ in range(50):
        A, B, M, Q1, Q2 = badly_scaled(rng)
        # The helpers balance too: the units of the state cannot change what B reaches or M sees.
        assert is_stabilizable(A, B) and is_detectable(A, M)
        Qz = M.T @ Q1 @ M
        S_ref = scipy.linalg.solve_continuous_are(A, B, (Qz + Qz.T) / 2, Q2)
        if care_residual(A, B, M, Q1, Q2, S_ref) >= 1e-8:
            continue  # SciPy's own answer is not accurate enough to compare against
        compared += 1
        for method in ("eigenvectors", "schur"):
            S = solve_are(A, B, M, Q1, Q2, method=method)
            # The same tolerance as for the unscaled random systems above, and for the same reason:
            # both solvers are backward stable on the balanced problem, which is such a random system,
            # so their agreement is limited only by its conditioning (over 1000 systems of this kind
            # the worst was 3e-7, where SciPy itself is 1e-7 from the unscaled problem's solution).
            assert np.linalg.norm(S - S_ref) / np.linalg.norm(S_ref) < 1e-7
            assert care_residual(A, B, M, Q1, Q2, S) < 1e-9
            assert np.linalg.eigvals(A - B @ np.linalg.solve(Q2, B.T @ S)).real.max() < 0
    assert compared >= 45


def test_weights_scale_the_solution():
    # Scaling the whole cost by c scales S by c; with the old absolute floors a tiny cost (c = 1e-12)
    # was tested against tolerances meant for unit weights.
    A = np.array([[0.0, 1.0], [0.75, 0.0]])
    B = np.array([[0.0], [0.75]])
    S = solve_are(A, B, np.eye(2), np.diag([1000.0, 1000.0]), [[1.0]])
    for c in (1e-12, 1e12):
        S_c = solve_are(A, B, np.eye(2), c * np.diag([1000.0, 1000.0]), [[c]])
        assert np.allclose(S_c / c, S, rtol=1e-10, atol=0)
