"""LQ and Kalman design on python-control StateSpace objects.

Continuous-time designs use the thesis's Riccati solver (:func:`reglab.analysis.solve_are`);
discrete-time designs use SciPy's DARE solver, through one gain function (:func:`discrete_lq`).
The zero-order-hold discretization of the plant is python-control's ``c2d``; Van Loan's method is
used only where python-control has no equivalent, for the sampled cost and the sampled noise.  ``sampled_lq`` and
``sampled_kalman`` design in discrete time for a plant that is sampled with a
zero-order hold: the continuous cost and the continuous process noise are
integrated over one sample exactly (Van Loan, "Computing integrals involving the
matrix exponential", IEEE TAC 1978), so the gain is optimal for what actually
runs, and tends to the continuous design as the sample time goes to zero.

Notation follows the thesis: ``u = -L x`` with ``L = Q2^-1 B^T S``; the
observer ``dxhat/dt = A xhat + B u + K (y - C xhat)`` with ``K = P C^T R2^-1``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Literal

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike
from reglab.analysis.riccati import solve_are

from reglab.errors import ReglabError, RiccatiError
from reglab.simulation.memo import memoized
from reglab.validation import as_matrix, real_part, sample_time

__all__ = [
    "KalmanDesign",
    "LQDesign",
    "dare_residual",
    "discrete_lq",
    "kalman",
    "lq",
    "sampled_cost",
    "sampled_kalman",
    "sampled_lq",
    "sampled_noise",
    "static_prefilter",
    "zoh",
]


@dataclass(frozen=True)
class LQDesign:
    """An LQ state-feedback design ``u = -gain @ x``.

    Attributes
    ----------
    gain : (nu, n) ndarray
        The feedback gain L.
    riccati : (n, n) ndarray
        The Riccati solution S.
    poles : (n,) ndarray
        Eigenvalues of ``A - B L`` (continuous) or of ``Ad - Bd L`` (discrete).
    Q1, Q2 : ndarray
        The weights that produced the gain (for sampled designs, the continuous ones).
    dt : float or None
        Sample time in s; None for a continuous design.
    """

    gain: np.ndarray
    riccati: np.ndarray
    poles: np.ndarray
    Q1: np.ndarray
    Q2: np.ndarray
    dt: float | None


@dataclass(frozen=True)
class KalmanDesign:
    """A Kalman observer design.

    Attributes
    ----------
    gain : (n, ny) ndarray
        Continuous: K in ``dxhat/dt = A xhat + B u + K (y - C xhat)``.
        Discrete: the predictor gain in ``xhat[k+1|k] = Ad xhat[k|k-1] + Bd u + K (y - C xhat[k|k-1])``.
    filter_gain : (n, ny) ndarray or None
        Discrete only: the measurement-update gain ``M`` in
        ``xhat[k|k] = xhat[k|k-1] + M (y[k] - C xhat[k|k-1])``; ``gain = Ad M``.
    covariance : (n, n) ndarray
        The Riccati solution P (discrete: the one-step prediction error covariance).
    poles : (n,) ndarray
        Eigenvalues of ``A - K C``.
    R1, R2 : ndarray
        Process noise intensity (continuous) and measurement noise covariance.
    dt : float or None
        Sample time in s; None for a continuous design.
    """

    gain: np.ndarray
    filter_gain: np.ndarray | None
    covariance: np.ndarray
    poles: np.ndarray
    R1: np.ndarray
    R2: np.ndarray
    dt: float | None


# ------------------------------------------------------------------ argument checks
# Tolerances of the weight checks, relative to the matrix's largest entry: loose enough for the
# round-off of a computed weight (M^T Q1 M, a Van Loan integral: a few ulps), tight enough that a
# typing slip (0.3333 against 0.33333) or a genuinely indefinite weight is refused by name.
_SYMMETRY_RTOL = 1e-10
_SEMIDEFINITE_RTOL = 1e-9
# Relative tolerance of the discrete PBH rank tests (the one riccati.py uses for the continuous ones).
_PBH_TOL = 1e-9
_METHODS = ("eigenvectors", "schur")


def _matrix(value: Any, name: str, vector: Literal["column", "row", "diag"] | None = None) -> np.ndarray:
    """:func:`reglab.validation.as_matrix`, accepting as its real part a complex array whose imaginary part
    is zero (what ``np.linalg.eigvals`` returns for real eigenvalues); other complex arrays are refused
    with the size of their imaginary parts.
    """
    return as_matrix(real_part(value, name), name, vector=vector)


def _check_weight(Q: np.ndarray, name: str, *, definite: bool) -> None:
    """Refuse a weight or covariance that is not symmetric, or not positive (semi)definite, naming it.

    SciPy's DARE solver would raise a bare ``ValueError`` ("Matrix q should be symmetric") or solve a
    meaningless problem (an indefinite Q1, Q2 = 0), and the Riccati solver would name the dual
    problem's matrices; this names the argument the user passed.
    """
    if Q.size == 0:
        return
    scale = float(np.abs(Q).max())
    asymmetry = np.abs(Q - Q.T)
    if float(asymmetry.max()) > _SYMMETRY_RTOL * scale:
        i, j = np.unravel_index(int(np.argmax(asymmetry)), Q.shape)
        raise ReglabError(
            f"{name} must be symmetric (to {_SYMMETRY_RTOL:g} of its largest entry); "
            f"{name}[{i}, {j}] = {Q[i, j]:.6g} but {name}[{j}, {i}] = {Q[j, i]:.6g}"
        )
    eigenvalues = np.linalg.eigvalsh((Q + Q.T) / 2)
    smallest, largest = float(eigenvalues[0]), float(eigenvalues[-1])
    if definite:
        # Relative, like SciPy's singularity test: a Q2 of diag(1, 1e-20) is singular in floating point.
        if not smallest > largest * Q.shape[0] * np.finfo(float).eps:
            detail = (
                f"it is numerically singular (eigenvalues from {smallest:.3g} to {largest:.3g})"
                if smallest > 0
                else f"its smallest eigenvalue is {smallest:.3g}"
            )
            raise ReglabError(f"{name} must be positive definite; {detail}")
    elif smallest < -_SEMIDEFINITE_RTOL * scale:
        raise ReglabError(f"{name} must be positive semidefinite; its smallest eigenvalue is {smallest:.3g}")


def _for_scipy(Q: np.ndarray) -> np.ndarray:
    """``Q`` itself where SciPy's DARE solver accepts it as symmetric, else its symmetric part.

    SciPy refuses an asymmetry above 100 ulp of ``||Q||_1``, far tighter than :func:`_check_weight`;
    a weight between the two is passed as ``(Q + Q^T) / 2``.  Anything SciPy accepted before goes
    through untouched, so existing designs keep their numbers to the bit.
    """
    if Q.size == 0:
        return Q
    norm = float(np.linalg.norm(Q, 1))
    if float(np.linalg.norm(Q - Q.T, 1)) > float(np.spacing(norm)) * 100:
        return (Q + Q.T) / 2
    return Q


def _plant(plant: Any, *, need: Literal["inputs", "outputs"] | None = None) -> control.StateSpace:
    if not isinstance(plant, control.StateSpace):
        raise ReglabError(f"plant must be a control.StateSpace; got {type(plant).__name__}")
    if plant.nstates == 0:
        raise ReglabError("plant has no states (a static gain): there is nothing to design a feedback or observer for")
    if need == "inputs" and plant.ninputs == 0:
        raise ReglabError("plant has no inputs: there is nothing to feed back to")
    if need == "outputs" and plant.noutputs == 0:
        raise ReglabError("plant has no outputs: an observer needs at least one measurement")
    return plant


def _is_discrete(plant: control.StateSpace) -> bool:
    # python-control: dt = 0 continuous; None "unspecified" (what it gives a static system), taken as
    # continuous as before; True discrete with an unspecified sample time (formerly taken as continuous).
    return plant.dt is not None and plant.dt != 0


def _discrete_dt(plant: control.StateSpace) -> float:
    """The sample time of a discrete plant; refused when python-control has it as ``True`` (unspecified)."""
    if plant.dt is True:
        raise ReglabError(
            "plant is discrete-time with an unspecified sample time (dt = True); "
            "give it one in s: control.ss(A, B, C, D, dt)"
        )
    return float(plant.dt)


def _check_method(method: Any) -> None:
    # Checked here too, not only by the Riccati solver: a discrete plant never reaches it, and a
    # misspelt method would then pass silently.
    if not (isinstance(method, str) and method in _METHODS):
        raise ReglabError(f"method must be 'eigenvectors' or 'schur'; got {method!r}")


def _fmt_modes(values: list[complex]) -> str:
    return ", ".join(f"{v.real:.6g}" if abs(v.imag) < 1e-12 else f"{v:.6g}" for v in values)


@memoized
def _unreachable_unstable(A: np.ndarray, B: np.ndarray) -> list[complex]:
    """Eigenvalues of A on or outside the unit circle that B cannot reach (discrete PBH rank test).

    The discrete counterpart of riccati.py's test: SciPy's DARE solver only says "Failed to find a
    finite solution" for an unstabilizable pair.  Remembered in a sweep: a gain sweep's members
    share (Ad, Bd), and the test's SVDs cost more than the Riccati equation.
    """
    n = A.shape[0]
    scale = max(1.0, float(np.linalg.norm(A, 2)), float(np.linalg.norm(B, 2)) if B.size else 0.0)
    bad = []
    eigenvalues = np.linalg.eigvals(A)
    for lam in eigenvalues[np.abs(eigenvalues) >= 1.0 - _PBH_TOL]:
        singular_values = np.linalg.svd(np.hstack([A - lam * np.eye(n), B]), compute_uv=False)
        if singular_values[-1] <= _PBH_TOL * scale * n:
            bad.append(complex(lam))
    return bad


def _check_finite(matrices: tuple[np.ndarray, ...], dt: float) -> None:
    if not all(np.all(np.isfinite(m)) for m in matrices):
        raise ReglabError(
            f"dt = {dt:g} s is too long for this plant: the matrix exponential over one sample overflows; "
            "use a shorter sample time"
        )


def _expm(X: np.ndarray, dt: float) -> np.ndarray:
    """``expm(X * dt)``, with an overflow (a huge dt) reported as such instead of as NaN further on."""
    with np.errstate(over="ignore", invalid="ignore"):  # the check below reports it
        E = scipy.linalg.expm(X * dt)
    _check_finite((E,), dt)
    return E


def _weights(plant: control.StateSpace, Q1: Any, Q2: Any, M: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n, nu = plant.nstates, plant.ninputs
    M = np.eye(n) if M is None else _matrix(M, "M", vector="row")
    if M.shape[1] != n:
        raise ReglabError(f"M must have {n} columns (one per state); got shape {M.shape}")
    Q1 = _matrix(Q1, "Q1", vector="diag")
    if Q1.shape != (M.shape[0],) * 2:
        raise ReglabError(f"Q1 must be {M.shape[0]}x{M.shape[0]} to match M; got shape {Q1.shape}")
    Q2 = _matrix(Q2, "Q2", vector="diag")
    if Q2.shape != (nu, nu):
        raise ReglabError(f"Q2 must be {nu}x{nu} (one row per input); got shape {Q2.shape}")
    _check_weight(Q1, "Q1", definite=False)
    _check_weight(Q2, "Q2", definite=True)
    return M, Q1, Q2


def _process_noise(plant: control.StateSpace, R1: Any, N: Any) -> tuple[np.ndarray, np.ndarray]:
    n = plant.nstates
    N = np.eye(n) if N is None else _matrix(N, "N", vector="column")
    if N.shape[0] != n:
        raise ReglabError(f"N must have {n} rows (one per state); got shape {N.shape}")
    R1 = _matrix(R1, "R1", vector="diag")
    if R1.shape != (N.shape[1],) * 2:
        raise ReglabError(f"R1 must be {N.shape[1]}x{N.shape[1]} to match the columns of N; got shape {R1.shape}")
    _check_weight(R1, "R1", definite=False)
    return N, R1


def _noise(plant: control.StateSpace, R1: Any, R2: Any, N: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ny = plant.noutputs
    N, R1 = _process_noise(plant, R1, N)
    R2 = _matrix(R2, "R2", vector="diag")
    if R2.shape != (ny, ny):
        raise ReglabError(f"R2 must be {ny}x{ny} (one row per output); got shape {R2.shape}")
    _check_weight(R2, "R2", definite=True)
    return N, R1, R2


@memoized
def lq(
    plant: control.StateSpace, Q1: ArrayLike, Q2: ArrayLike, *, M: ArrayLike | None = None, method: str = "eigenvectors"
) -> LQDesign:
    """LQ state feedback minimizing the integral (or sum) of ``z^T Q1 z + u^T Q2 u``, ``z = M x``.

    Continuous plants are solved with the thesis's Hamiltonian method
    (:func:`reglab.analysis.solve_are`, ``method`` passed on); discrete plants with
    SciPy's DARE solver (the cost is then a sum over samples).

    Parameters
    ----------
    plant : control.StateSpace
        Continuous (dt = 0) or discrete (dt > 0) plant with at least one state and one input.
    Q1 : (nz, nz) array_like
        Symmetric positive semidefinite weight on ``z``; a 1-D array is its diagonal.
    Q2 : (nu, nu) array_like
        Symmetric positive definite weight on the input; a 1-D array is its diagonal.
    M : (nz, n) array_like, optional
        ``z = M x``; the identity by default.
    method : {"eigenvectors", "schur"}
        The continuous solver's method (see :func:`reglab.analysis.solve_are`).

    Raises
    ------
    ReglabError
        A matrix of the wrong shape, a weight that is not symmetric or not positive (semi)definite
        (the message names it), a discrete plant without a sample time, or no stabilizing solution.
    """
    plant = _plant(plant, need="inputs")
    _check_method(method)
    M, Q1, Q2 = _weights(plant, Q1, Q2, M)
    A, B = plant.A, plant.B
    if _is_discrete(plant):
        return discrete_lq(A, B, M.T @ Q1 @ M, Q2, dt=_discrete_dt(plant), Q1=Q1, Q2_reported=Q2)
    if M.shape[0] == 0:  # the Riccati solver fails on the empty weight with numpy's own error
        raise ReglabError("M has no rows (nothing penalized); to weigh no state, give M one row and Q1 = 0")
    S = solve_are(A, B, M, Q1, Q2, method=method)
    L = np.linalg.solve(Q2, B.T @ S)
    return LQDesign(L, S, np.linalg.eigvals(A - B @ L), Q1, Q2, None)


@memoized
def discrete_lq(
    Ad: ArrayLike,
    Bd: ArrayLike,
    Qd: ArrayLike,
    Q2d: ArrayLike,
    *,
    N: ArrayLike | None = None,
    dt: float,
    Q1: ArrayLike | None = None,
    Q2_reported: ArrayLike | None = None,
) -> LQDesign:
    """The discrete LQ gain minimizing ``sum x^T Qd x + 2 x^T N u + u^T Q2d u`` for ``x[k+1] = Ad x + Bd u``.

    ``L = (Q2d + Bd^T S Bd)^-1 (Bd^T S Ad + N^T)`` with S from SciPy's DARE solver: the one place every
    discrete design of reglab (plain, sampled, with integral action) computes its gain.  ``Q1`` and
    ``Q2_reported`` are the weights the design reports (the continuous ones of a sampled design).

    Raises
    ------
    ReglabError
        A matrix of the wrong shape; Qd not symmetric positive semidefinite, Q2d not symmetric
        positive definite, or the whole weight ``[[Qd, N], [N^T, Q2d]]`` not positive
        semidefinite; ``dt`` not a positive number of seconds; (Ad, Bd) not stabilizable; or no
        stabilizing solution (a mode on the unit circle that the cost does not weigh).
    """
    Ad = _matrix(Ad, "Ad")
    n = Ad.shape[0]
    if Ad.shape != (n, n) or n == 0:
        raise ReglabError(f"Ad must be square and non-empty; got shape {Ad.shape}")
    Bd = _matrix(Bd, "Bd", vector="column")
    if Bd.shape[0] != n or Bd.shape[1] == 0:
        raise ReglabError(f"Bd must have {n} rows (one per state) and at least one column; got shape {Bd.shape}")
    nu = Bd.shape[1]
    Qd = _matrix(Qd, "Qd", vector="diag")
    if Qd.shape != (n, n):
        raise ReglabError(f"Qd must be {n}x{n} (one row per state); got shape {Qd.shape}")
    Q2d = _matrix(Q2d, "Q2d", vector="diag")
    if Q2d.shape != (nu, nu):
        raise ReglabError(f"Q2d must be {nu}x{nu} (one row per input); got shape {Q2d.shape}")
    _check_weight(Qd, "Qd", definite=False)
    _check_weight(Q2d, "Q2d", definite=True)
    Qd, Q2d = _for_scipy(Qd), _for_scipy(Q2d)
    if N is not None:
        N = _matrix(N, "N", vector="column")
        if N.shape != (n, nu):
            raise ReglabError(f"N must be {n}x{nu} (states x inputs, like Bd); got shape {N.shape}")
        # With a cross term the cost is a quadratic form in [x; u]: it is bounded below only when
        # that form is, and SciPy would otherwise solve the indefinite problem without a word.
        joint = np.block([[Qd, N], [N.T, Q2d]])
        smallest = float(np.linalg.eigvalsh((joint + joint.T) / 2)[0])
        if smallest < -_SEMIDEFINITE_RTOL * float(np.abs(joint).max()):
            raise ReglabError(
                f"the weight [[Qd, N], [N^T, Q2d]] must be positive semidefinite (N is too large for Qd and Q2d); "
                f"its smallest eigenvalue is {smallest:.3g}"
            )
    dt = sample_time(dt)
    reported_Q1 = Qd if Q1 is None else _matrix(Q1, "Q1", vector="diag")
    reported_Q2 = Q2d if Q2_reported is None else _matrix(Q2_reported, "Q2_reported", vector="diag")
    unreachable = _unreachable_unstable(Ad, Bd)
    if unreachable:
        raise ReglabError(
            f"(Ad, Bd) is not stabilizable: the mode(s) at z = {_fmt_modes(unreachable)} "
            "(on or outside the unit circle) cannot be reached by Bd"
        )
    try:
        S = scipy.linalg.solve_discrete_are(Ad, Bd, Qd, Q2d, s=N)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ReglabError(
            f"the discrete LQ Riccati equation has no stabilizing solution (SciPy: {exc}); (Ad, Bd) is "
            "stabilizable, so a mode on the unit circle is not weighed by the cost: weigh it in Qd"
        ).caused_by(exc) from exc
    cross = 0.0 if N is None else N.T
    L = np.linalg.solve(Q2d + Bd.T @ S @ Bd, Bd.T @ S @ Ad + cross)
    poles = np.linalg.eigvals(Ad - Bd @ L)
    _check_stabilizing(poles, (S, L), "LQ gain")
    return LQDesign(L, S, poles, reported_Q1, reported_Q2, dt)


def _check_stabilizing(poles: np.ndarray, results: tuple[np.ndarray, ...], what: str) -> None:
    # The checks before SciPy are numerical and SciPy's answer is too: this one is the definition
    # (as riccati.py's last check), so a badly scaled problem cannot return a gain that does not work.
    radius = float(np.abs(poles).max()) if np.all(np.isfinite(poles)) else math.inf
    if not (radius < 1.0 and all(np.all(np.isfinite(r)) for r in results)):
        raise ReglabError(
            f"the discrete {what} does not stabilize (largest closed-loop |z| = {radius:.6g}): the problem is "
            "too badly scaled or too close to having no stabilizing solution"
        )


# The continuous Kalman filter is the LQ problem of the dual system, solve_are(A^T, C^T, N^T, R1, R2):
# the Riccati solver's messages name the LQ roles (Q1, Q2, M, B, (A, B) stabilizable...), which a
# filter's user never wrote.  Translated here, the mode(s) kept; riccati.py itself is left as it is.
_DUAL_WORDS = (
    (
        re.compile(r"the computed S does not stabilize A - B Q2\^-1 B\^T S"),
        "the computed P does not stabilize A - P C^T R2^-1 C",
    ),
    (re.compile(r"\(A, B\) is too close to losing stabilizability"), "(A, C) is too close to losing detectability"),
    (re.compile(r"\bQ1\b"), "R1"),
    (re.compile(r"\bQ2\b"), "R2"),
    (re.compile(r"the rows of M\b"), "the columns of N"),
    (re.compile(r"the columns of B\b"), "the outputs (rows of C)"),
    (re.compile(r"^M must have as many columns as A"), "N must have as many rows as A"),
    (re.compile(r"^B must have as many rows as A"), "C must have as many columns as A"),
)
# The modes a message names: "... the mode(s) at 2 cannot ...", "... mode(s) on the imaginary axis at 0: ...".
_MODES = re.compile(r"\bat (?P<modes>[^:;]+?)(?: cannot| can not| are| is|:|;|$)")


def _filter_message(message: str) -> str:
    """The Riccati solver's message about the dual LQ problem, in the Kalman filter's own names.

    Matched on the solver's leading words, which name the mathematical condition (stable across
    rewordings of the rest); anything not recognized keeps its words behind a prefix saying it is
    about the filter's dual problem, rather than being guessed at.
    """
    found = _MODES.search(message)
    at = f" at {found.group('modes')}" if found else ""
    if message.startswith("(A, B) is not stabilizable"):
        return (
            f"(A, C) is not detectable: the mode(s){at} (Re >= 0) are not seen by C, "
            "so no observer gain makes their estimation error decay"
        )
    if message.startswith("(A, Q1^(1/2) M)"):
        if "imaginary axis" in message:
            return (
                f"(A, N R1^(1/2)) has mode(s) on the imaginary axis{at} that the process noise N v1 does not drive: "
                "the filter's Riccati equation has no stabilizing solution; put noise on them (N, R1)"
            )
        return (
            f"(A, N R1^(1/2)) is not stabilizable: the mode(s){at} get no process noise N v1, "
            "so the filter would trust the model there and never correct it; put noise on them (N, R1)"
        )
    translated = message
    for pattern, words in _DUAL_WORDS:
        translated = pattern.sub(words, translated)
    if translated != message:
        return translated
    return f"the Kalman filter's Riccati equation (the dual LQ problem of (A^T, C^T)): {message}"


@memoized
def kalman(
    plant: control.StateSpace, R1: ArrayLike, R2: ArrayLike, *, N: ArrayLike | None = None, method: str = "eigenvectors"
) -> KalmanDesign:
    """Kalman observer for ``dx/dt = A x + B u + N v1``, ``y = C x + v2`` (thesis 3.5).

    ``R1`` is the intensity of ``v1`` and ``R2`` the covariance (intensity, for
    a continuous plant) of ``v2``.  A continuous plant is solved by duality
    with the thesis's solver: ``P = solve_are(A^T, C^T, N^T, R1, R2)``.

    Parameters
    ----------
    plant : control.StateSpace
        Continuous (dt = 0) or discrete (dt > 0) plant with at least one state and one output.
    R1 : (nv, nv) array_like
        Symmetric positive semidefinite intensity of ``v1``; a 1-D array is its diagonal.
    R2 : (ny, ny) array_like
        Symmetric positive definite covariance of ``v2``; a 1-D array is its diagonal.
    N : (n, nv) array_like, optional
        How ``v1`` enters the state; the identity by default.
    method : {"eigenvectors", "schur"}
        The continuous solver's method.

    Raises
    ------
    ReglabError
        A matrix of the wrong shape or a noise matrix that is not symmetric, or not positive
        (semi)definite (named); (A, C) not detectable or (A, N R1^(1/2)) not stabilizable (the
        modes named); a discrete plant without a sample time.
    """
    plant = _plant(plant, need="outputs")
    _check_method(method)
    N, R1, R2 = _noise(plant, R1, R2, N)
    A, C = plant.A, plant.C
    if _is_discrete(plant):
        return _dkalman(A, C, N @ R1 @ N.T, R1, R2, _discrete_dt(plant), a_name="A")
    if N.shape[1] == 0:  # the Riccati solver fails on the empty intensity with numpy's own error
        raise ReglabError("N has no columns (no process noise); for none, give N one column and R1 = 0")
    try:
        P = solve_are(A.T, C.T, N.T, R1, R2, method=method)
    except RiccatiError as exc:
        raise RiccatiError(_filter_message(str(exc))).caused_by(exc) from exc
    K = P @ C.T @ np.linalg.inv(R2)
    return KalmanDesign(K, None, P, np.linalg.eigvals(A - K @ C), R1, R2, None)


def _dkalman(
    Ad: np.ndarray, C: np.ndarray, Qd: np.ndarray, R1: np.ndarray, R2: np.ndarray, dt: float, *, a_name: str = "Ad"
) -> KalmanDesign:
    # Detectability first: SciPy says only "Failed to find a finite solution" for an unobservable
    # unstable mode.  ``a_name`` is what the caller's user calls the matrix (the plant's A or e^(A dt)).
    unobservable = _unreachable_unstable(Ad.T, C.T)
    if unobservable:
        raise ReglabError(
            f"({a_name}, C) is not detectable: the mode(s) at z = {_fmt_modes(unobservable)} "
            "(on or outside the unit circle) are not seen by C"
        )
    Qd, R2s = _for_scipy(Qd), _for_scipy(R2)
    try:
        P = scipy.linalg.solve_discrete_are(Ad.T, C.T, Qd, R2s)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ReglabError(
            f"the Kalman filter's Riccati equation has no stabilizing solution (SciPy: {exc}); ({a_name}, C) is "
            "detectable, so a mode on the unit circle gets no process noise: put noise on it (N, R1)"
        ).caused_by(exc) from exc
    P = (P + P.T) / 2
    Mf = P @ C.T @ np.linalg.inv(C @ P @ C.T + R2s)
    K = Ad @ Mf
    poles = np.linalg.eigvals(Ad - K @ C)
    _check_stabilizing(poles, (P, K), "Kalman gain")
    return KalmanDesign(K, Mf, P, poles, R1, R2, dt)


@memoized
def zoh(plant: control.StateSpace, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Ad, Bd)``: the plant's zero-order-hold discretization at sample time ``dt`` (python-control's ``c2d``).

    Raises
    ------
    ReglabError
        The plant is not a continuous-time StateSpace, ``dt`` is not a positive number of seconds,
        or ``exp(A dt)`` overflows.
    """
    plant = _continuous(plant)
    dt = sample_time(dt)
    n = plant.nstates
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported by _check_finite
        sampled = control.c2d(control.ss(plant.A, plant.B, np.zeros((1, n)), 0), dt, method="zoh")
    Ad, Bd = np.asarray(sampled.A), np.asarray(sampled.B)
    _check_finite((Ad, Bd), dt)
    return Ad, Bd


def _van_loan_cost(A: np.ndarray, B: np.ndarray, Wx: np.ndarray, Wu: np.ndarray, dt: float) -> np.ndarray:
    """The weight on ``[x; u]`` of one ZOH sample of the continuous cost ``integral x^T Wx x + u^T Wu u``.

    Van Loan, "Computing integrals involving the matrix exponential" (IEEE TAC 1978): python-control
    has no equivalent.
    """
    n, nu = B.shape
    F = np.zeros((n + nu, n + nu))
    F[:n, :n], F[:n, n:] = A, B
    big = np.zeros((2 * (n + nu),) * 2)
    big[: n + nu, : n + nu] = -F.T
    # The block-diagonal weight diag(Wx, Wu), written in place (scipy's block_diag costs more here).
    big[:n, n + nu : 2 * n + nu] = Wx
    big[n : n + nu, 2 * n + nu :] = Wu
    big[n + nu :, n + nu :] = F
    E = _expm(big, dt)
    Wd = E[n + nu :, n + nu :].T @ E[: n + nu, n + nu :]
    return (Wd + Wd.T) / 2


def _continuous(plant: Any, *, need: Literal["inputs", "outputs"] | None = None) -> control.StateSpace:
    plant = _plant(plant, need=need)
    if _is_discrete(plant):
        raise ReglabError(
            f"the plant must be continuous-time (dt = 0); got dt = {plant.dt}: "
            "pass the continuous plant and sample it with the dt argument instead"
        )
    return plant


def sampled_cost(
    plant: control.StateSpace, Q1: ArrayLike, Q2: ArrayLike, dt: float, *, M: ArrayLike | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The discrete weights ``(Qd, Q2d, Nd)`` equal to the continuous cost over one ZOH sample.

    ``sum_k x_k^T Qd x_k + 2 x_k^T Nd u_k + u_k^T Q2d u_k`` equals
    ``integral (x^T M^T Q1 M x + u^T Q2 u) dt`` for piecewise-constant u.  The weights are checked
    as :func:`sampled_lq` checks them (Q1 positive semidefinite, Q2 positive definite).
    """
    plant = _continuous(plant, need="inputs")
    dt = sample_time(dt)
    M, Q1, Q2 = _weights(plant, Q1, Q2, M)
    n = plant.nstates
    Wd = _van_loan_cost(plant.A, plant.B, M.T @ Q1 @ M, Q2, dt)
    return Wd[:n, :n], Wd[n:, n:], Wd[:n, n:]


def sampled_noise(plant: control.StateSpace, R1: ArrayLike, dt: float, *, N: ArrayLike | None = None) -> np.ndarray:
    """Covariance over one sample of the state driven by continuous white noise ``N v1`` of intensity R1.

    ``R1`` must be symmetric positive semidefinite (an intensity); ``N`` has one row per state.
    """
    plant = _continuous(plant)
    dt = sample_time(dt)
    n = plant.nstates
    N, R1 = _process_noise(plant, R1, N)
    A = plant.A
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n], big[:n, n:], big[n:, n:] = -A, N @ R1 @ N.T, A.T
    E = _expm(big, dt)
    Qd = E[n:, n:].T @ E[:n, n:]
    return (Qd + Qd.T) / 2


@memoized
def sampled_lq(
    plant: control.StateSpace, Q1: ArrayLike, Q2: ArrayLike, dt: float, *, M: ArrayLike | None = None
) -> LQDesign:
    """Discrete LQ for a continuous plant under zero-order hold at sample time ``dt`` (s).

    Minimizes the continuous cost ``integral (z^T Q1 z + u^T Q2 u) dt`` over
    piecewise-constant inputs, exactly: the plant is discretized exactly and the
    cost integrated over each sample (with the cross term it produces).  Q1 must be symmetric
    positive semidefinite and Q2 symmetric positive definite; the sampled plant must be stabilizable.
    """
    plant = _continuous(plant, need="inputs")
    dt = sample_time(dt)
    M, Q1, Q2 = _weights(plant, Q1, Q2, M)
    n = plant.nstates
    Wd = _van_loan_cost(plant.A, plant.B, M.T @ Q1 @ M, Q2, dt)
    Ad, Bd = zoh(plant, dt)
    return discrete_lq(Ad, Bd, Wd[:n, :n], Wd[n:, n:], N=Wd[:n, n:], dt=dt, Q1=Q1, Q2_reported=Q2)


@memoized
def sampled_kalman(
    plant: control.StateSpace, R1: ArrayLike, R2: ArrayLike, dt: float, *, N: ArrayLike | None = None
) -> KalmanDesign:
    """Discrete Kalman observer for a continuous plant whose output is sampled every ``dt`` s.

    ``R1`` is the intensity of the continuous process noise ``N v1``, integrated
    over a sample exactly (:func:`sampled_noise`); ``R2`` is the covariance of
    the noise on each sample of ``y`` (for uniform noise of width ``a``,
    ``a^2 / 12``).  The returned ``gain`` is the predictor gain and
    ``filter_gain`` the measurement update.  R1 must be symmetric positive semidefinite, R2
    symmetric positive definite, and ``(Ad, C)`` detectable.
    """
    plant = _continuous(plant, need="outputs")
    dt = sample_time(dt)
    N, R1, R2 = _noise(plant, R1, R2, N)
    Ad, _ = zoh(plant, dt)
    Qd = sampled_noise(plant, R1, dt, N=N)
    return _dkalman(Ad, plant.C, Qd, R1, R2, dt)


def dare_residual(A: ArrayLike, C: ArrayLike, Q: ArrayLike, R: ArrayLike, P: ArrayLike) -> float:
    """Relative residual of the filter DARE ``P = A P A^T - A P C^T (C P C^T + R)^-1 C P A^T + Q``.

    ``A``, ``Q`` and ``P`` are n x n, ``C`` is ny x n (a 1-D array is a row), ``R`` ny x ny (a number
    for one output).  All terms zero gives the absolute residual, 0.
    """
    A = _matrix(A, "A")
    n = A.shape[0]
    if A.shape != (n, n) or n == 0:
        raise ReglabError(f"A must be square and non-empty; got shape {A.shape}")
    C = _matrix(C, "C", vector="row")
    if C.shape[1] != n:
        raise ReglabError(f"C must have {n} columns (one per state); got shape {C.shape}")
    ny = C.shape[0]
    Q = _matrix(Q, "Q", vector="diag")
    R = _matrix(R, "R", vector="diag")
    P = _matrix(P, "P")
    for name, matrix, size in (("Q", Q, n), ("R", R, ny), ("P", P, n)):
        if matrix.shape != (size, size):
            raise ReglabError(f"{name} must be {size}x{size}; got shape {matrix.shape}")
    try:
        gain_term = A @ P @ C.T @ np.linalg.solve(C @ P @ C.T + R, C @ P @ A.T)
    except np.linalg.LinAlgError:
        raise ReglabError("C P C^T + R is singular: the residual is undefined (R must be positive definite)") from None
    residual = A @ P @ A.T - gain_term + Q - P
    scale = sum(np.linalg.norm(t) for t in (A @ P @ A.T, gain_term, Q, P))
    # As care_residual: all terms zero (P = Q = 0) is an exact solution, not 0/0.
    return float(np.linalg.norm(residual) / scale) if scale > 0 else float(np.linalg.norm(residual))


def static_prefilter(plant: control.StateSpace, gain: ArrayLike, *, M: ArrayLike | None = None) -> np.ndarray:
    """Static prefilter ``Lr`` making ``u = -L x + Lr r`` give unit static gain from r to ``z = M x``.

    Continuous: ``Lr = (M (B L - A)^-1 B)^-1`` (thesis 3.6 for the pendulum,
    the Lr of Lab 4).  Discrete: ``Lr = (M (I - Ad + Bd L)^-1 Bd)^-1`` (also for a plant with
    ``dt = True``: the formula needs no sample time).  ``M`` defaults to the plant's C.

    Raises
    ------
    ReglabError
        ``gain`` or ``M`` of the wrong shape; as many references (rows of M) as inputs are needed;
        the closed loop has a pole at s = 0 (z = 1) or a zero there, so no static gain to invert.
    """
    plant = _plant(plant, need="inputs")
    A, B = plant.A, plant.B
    n = plant.nstates
    M = plant.C if M is None else _matrix(M, "M", vector="row")
    if M.shape[1] != n:
        raise ReglabError(f"M must have {n} columns (one per state); got shape {M.shape}")
    L = _matrix(gain, "gain", vector="row")
    if L.shape != (plant.ninputs, n):
        raise ReglabError(f"gain must be {plant.ninputs}x{n}; got shape {L.shape}")
    closed = (np.eye(n) - A + B @ L) if _is_discrete(plant) else (B @ L - A)
    # A pole at s = 0 (z = 1) makes `closed` singular; in floating point it is only nearly so, and
    # solve() would return a huge static gain whose inverse, a prefilter of ~0, looks like an answer.
    with np.errstate(divide="ignore", invalid="ignore"):
        singular = not np.linalg.cond(closed) < 1e12
    try:
        static = None if singular else M @ np.linalg.solve(closed, B)
    except np.linalg.LinAlgError:
        static = None
    if static is None:
        where = "z = 1" if _is_discrete(plant) else "s = 0"
        raise ReglabError(
            f"the closed loop with this gain has a pole at {where} (an integrator): it has no static gain, "
            "so no prefilter makes it one"
        )
    if static.shape[0] != static.shape[1]:
        raise ReglabError(
            f"a static prefilter needs as many references as inputs; M has {static.shape[0]} rows "
            f"and the plant {plant.ninputs} inputs"
        )
    if np.linalg.cond(static) > 1e12:
        raise ReglabError("the closed loop has no static gain to invert (a zero at s = 0 or z = 1)")
    return np.linalg.inv(static)
