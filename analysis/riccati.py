"""The thesis's solver for the continuous algebraic Riccati equation.

Hagernäs (2009, section 3.4.1) solved

    A^T S + S A + M^T Q1 M - S B Q2^-1 B^T S = 0                       (3.10)

in Mathematica (``SolveARES``) by theorem 9.3 of Glad & Ljung, *Reglerteori*:
the stabilizing solution is ``S = W2 W1^-1`` where the columns of ``[W1; W2]``
span the stable invariant subspace of the Hamiltonian

    H = [[A, -B Q2^-1 B^T], [-M^T Q1 M, -A^T]].

This module is that solver, with the checks the thesis made (each matrix's
dimensions, with a message naming the bad matrix) and the ones it only gestured
at: its stabilizability test (``Det[A - B L] == 0`` for a symbolic ``L``) does
not test stabilizability, so here it is the PBH rank test.  A stabilizing
solution exists exactly when ``(A, B)`` is stabilizable and ``(A, Q1^(1/2) M)``
has no unobservable mode on the imaginary axis (unobservable modes elsewhere
are fine: an unpenalized unstable mode is still stabilized, at the least input
energy), so those are the two conditions checked, the second by the same PBH
test; :func:`is_detectable` stays as a helper, but the solver does not demand it.

The problem is balanced first, by a diagonal similarity on the state chosen
from H the way SciPy chooses it from its Hamiltonian pencil, so that the tests'
tolerances and the eigenvector computation see a well-scaled problem whatever
the state's units.
The same function solves the Kalman filter's equation (3.5) by duality:
``solve_are(A.T, C.T, N.T, R1, R2)``.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import scipy.linalg

from reglab.errors import RiccatiError
from reglab.validation import as_matrix

__all__ = ["RiccatiError", "care_residual", "is_detectable", "is_stabilizable", "solve_are"]

_Region = Literal["closed right half plane", "imaginary axis"]


def _refuse_complex(value: Any, name: str) -> None:
    """Refuse complex input: converting it to float would silently drop the imaginary part."""
    try:
        is_complex = np.iscomplexobj(value)
    except (TypeError, ValueError):
        return  # not an array at all: the conversion that follows says so, naming the argument
    if is_complex:
        raise RiccatiError(f"{name} must be a real matrix; got a complex array (only real matrices are accepted)")


def _real_matrix(value: Any, name: str, *, vector: Literal["column", "row", "diag"] | None = None) -> np.ndarray:
    """``value`` as a finite real 2-D float array (:func:`reglab.validation.as_matrix`), complex refused."""
    _refuse_complex(value, name)
    return as_matrix(value, name, error=RiccatiError, vector=vector)


def _state_scaling(A: np.ndarray, G: np.ndarray, Qz: np.ndarray) -> np.ndarray:
    """Powers of two ``t`` such that ``x = diag(t) x_bal`` balances the Hamiltonian ``[[A, -G], [-Qz, -A^T]]``.

    ``matrix_balance`` (LAPACK's ``gebal``, scaling only) equalizes the row and
    column norms of ``|H|`` (diagonal left out: a similarity cannot change
    it).  Its scaling ``diag(d_x, d_p)`` is not symplectic, so, as in
    ``scipy.linalg.solve_continuous_are``, the state gets the geometric mean
    ``t = sqrt(d_x / d_p)`` and the costate ``1 / t``, which keeps H
    Hamiltonian: ``A -> T^-1 A T``, ``G -> T^-1 G T^-1``, ``Qz -> T Qz T``.
    SciPy balances its extended pencil, with ``B`` and ``Q2`` apart; ``H``
    holds ``G = B Q2^-1 B^T``, so this scaling also evens out the size of the
    cost against the input weight (``Q1`` and ``Q2`` both 1e-12, say), which
    the pencil's balancing leaves to its QZ step.  Rounding ``log2 t`` keeps
    the similarity exact in floating point.
    """
    n = A.shape[0]
    K = np.abs(np.block([[A, G], [Qz, A.T]]))
    np.fill_diagonal(K, 0.0)
    _, (d, _) = scipy.linalg.matrix_balance(K, permute=False, separate=True)
    log_d = np.log2(d)
    return np.asarray(2.0 ** np.round((log_d[:n] - log_d[n:]) / 2), dtype=float)


def _pbh_unreachable(A: np.ndarray, B: np.ndarray, tol: float, region: _Region) -> list[complex]:
    """Eigenvalues of ``A`` in ``region`` that ``B`` cannot reach, by the PBH rank test.

    The caller balances ``(A, B)``; here the columns of ``B`` are rescaled to
    the norm of ``A`` (a change of input units, which cannot change what ``B``
    reaches), so that ``tol`` is relative to the problem and no absolute floor
    (the old ``max(1, ||A||)``) makes the test depend on the time scale or on
    the units of the inputs.
    """
    n = A.shape[0]
    scale = float(np.linalg.norm(A, 2))
    if scale == 0.0:
        scale = 1.0  # A = 0: every mode is at 0, and B alone decides
    norms = np.linalg.norm(B, axis=0)
    B = B[:, norms > 0] * (scale / norms[norms > 0])
    eigenvalues = np.linalg.eigvals(A)
    if region == "closed right half plane":
        candidates = eigenvalues[eigenvalues.real >= -tol * scale]
    else:
        candidates = eigenvalues[np.abs(eigenvalues.real) <= tol * scale]
    bad = []
    for lam in candidates:
        pencil = np.hstack([A - lam * np.eye(n), B])
        if np.linalg.svd(pencil, compute_uv=False)[-1] <= tol * scale * n:
            bad.append(complex(lam))
    return bad


def _balanced_pair(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` balanced as an LQ problem with unit weights (for the public PBH helpers)."""
    t = _state_scaling(A, B @ B.T, np.eye(A.shape[0]))
    return A * t / t[:, None], B / t[:, None]


def is_stabilizable(A: np.ndarray, B: np.ndarray, tol: float = 1e-9) -> bool:
    """Whether every mode of ``A`` with Re >= 0 is controllable from ``B``.

    Parameters
    ----------
    A : (n, n) array_like
        Real system matrix.
    B : (n, nu) array_like
        Real input matrix (a 1-D array is one column).
    tol : float
        Relative tolerance of the PBH rank test, applied after balancing the
        state (so the answer does not depend on the state's units).

    Returns
    -------
    bool
    """
    A = _real_matrix(A, "A")
    B = _real_matrix(B, "B", vector="column").reshape(A.shape[0], -1)
    return not _pbh_unreachable(*_balanced_pair(A, B), tol, "closed right half plane")


def is_detectable(A: np.ndarray, C: np.ndarray, tol: float = 1e-9) -> bool:
    """Whether every mode of ``A`` with Re >= 0 is observable from ``C`` (the dual of :func:`is_stabilizable`).

    :func:`solve_are` needs less than detectability of ``(A, Q1^(1/2) M)``:
    only that no unobservable mode lies on the imaginary axis.

    Parameters
    ----------
    A : (n, n) array_like
        Real system matrix.
    C : (ny, n) array_like
        Real output matrix (a 1-D array is one row).
    tol : float
        Relative tolerance of the PBH rank test, applied after balancing.

    Returns
    -------
    bool
    """
    A = _real_matrix(A, "A")
    C = _real_matrix(C, "C", vector="row").reshape(-1, A.shape[0])
    return not _pbh_unreachable(*_balanced_pair(A.T, C.T), tol, "closed right half plane")


def _symmetric_sqrt(Q: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(Q)
    return np.asarray((V * np.sqrt(np.clip(w, 0.0, None))) @ V.T)


def care_residual(A, B, M, Q1, Q2, S) -> float:
    """Relative residual of (3.10): ``||A^T S + S A + M^T Q1 M - S B Q2^-1 B^T S|| / ||terms||``.

    Every argument must be real (a complex ``S`` is refused, not truncated).
    """
    for value, name in zip((A, B, M, Q1, Q2, S), ("A", "B", "M", "Q1", "Q2", "S"), strict=True):
        _refuse_complex(value, name)
    A, B, M, Q1, Q2, S = (np.asarray(x, dtype=float) for x in (A, B, M, Q1, Q2, S))
    terms = [A.T @ S, S @ A, M.T @ Q1 @ M, S @ B @ np.linalg.solve(Q2, B.T) @ S]
    residual = terms[0] + terms[1] + terms[2] - terms[3]
    scale = sum(np.linalg.norm(t) for t in terms)
    return float(np.linalg.norm(residual) / scale) if scale > 0 else float(np.linalg.norm(residual))


def solve_are(
    A,
    B,
    M=None,
    Q1=None,
    Q2=None,
    *,
    method: str = "eigenvectors",
    tol: float = 1e-9,
) -> np.ndarray:
    """Stabilizing solution S of ``A^T S + S A + M^T Q1 M - S B Q2^-1 B^T S = 0``.

    Parameters
    ----------
    A : (n, n) array_like
        Real system matrix.
    B : (n, nu) array_like
        Real input matrix.
    M : (nz, n) array_like, optional
        Maps the state to the penalized signal ``z = M x``; identity by default.
    Q1 : (nz, nz) array_like, optional
        Symmetric positive semidefinite weight on ``z``; identity by default.
    Q2 : (nu, nu) array_like, optional
        Symmetric positive definite weight on the input; identity by default.
    method : {"eigenvectors", "schur"}
        ``"eigenvectors"`` is the thesis's method: eigenvectors of the stable
        eigenvalues of the Hamiltonian.  ``"schur"`` spans the same subspace by
        an ordered real Schur form, which stays accurate when H has repeated or
        nearly defective eigenvalues (where W1 from eigenvectors is ill
        conditioned).
    tol : float
        Relative tolerance of the rank tests and of the imaginary-axis tests,
        relative to the norms of the balanced problem.

    Returns
    -------
    S : (n, n) ndarray
        The unique symmetric positive semidefinite stabilizing solution (``A -
        B Q2^-1 B^T S`` is Hurwitz); tiny imaginary parts left by complex
        eigenvectors are removed.

    Raises
    ------
    RiccatiError
        A matrix is complex or has the wrong shape (the message names it),
        (A, B) is not stabilizable, (A, Q1^(1/2) M) has an unobservable mode on
        the imaginary axis, or H has eigenvalues on the imaginary axis.

    Notes
    -----
    The state is first scaled, ``x = T x_bal`` with ``T`` diagonal (powers of
    two, see :func:`_state_scaling`), the balanced problem ``(T^-1 A T, T^-1 B,
    M T)`` is tested and solved, and ``S = T^-T S_bal T^-1``.  Without it the
    tolerances see the state's units (a state scaled by 10^3 made genuinely
    stabilizable systems look uncontrollable), and the Schur vectors of an
    unbalanced H lost up to eight digits of S.
    """
    if method not in ("eigenvectors", "schur"):
        raise RiccatiError(f"method must be 'eigenvectors' or 'schur', got {method!r}")
    A = _real_matrix(A, "A")
    n = A.shape[0]
    if A.shape != (n, n) or n == 0:
        raise RiccatiError(f"A must be square and non-empty; got shape {A.shape}")
    B = _real_matrix(B, "B", vector="column")
    if B.shape[0] != n:
        raise RiccatiError(f"B must have as many rows as A (n = {n}); got shape {B.shape}")
    nu = B.shape[1]
    M = np.eye(n) if M is None else _real_matrix(M, "M", vector="row")
    if M.shape[1] != n:
        raise RiccatiError(f"M must have as many columns as A (n = {n}); got shape {M.shape}")
    nz = M.shape[0]
    Q1 = np.eye(nz) if Q1 is None else _real_matrix(Q1, "Q1", vector="diag")
    if Q1.shape != (nz, nz):
        raise RiccatiError(f"Q1 must be {nz}x{nz} to match the rows of M; got shape {Q1.shape}")
    Q2 = np.eye(nu) if Q2 is None else _real_matrix(Q2, "Q2", vector="diag")
    if Q2.shape != (nu, nu):
        raise RiccatiError(f"Q2 must be {nu}x{nu} to match the columns of B; got shape {Q2.shape}")
    for name, Q in (("Q1", Q1), ("Q2", Q2)):
        # Relative to the weight's own size: scaling a cost must not change the verdict.
        if not np.allclose(Q, Q.T, rtol=1e-10, atol=1e-12 * np.abs(Q).max()):
            raise RiccatiError(f"{name} must be symmetric")
    if np.linalg.eigvalsh(Q1).min() < -tol * np.abs(Q1).max():
        raise RiccatiError("Q1 must be positive semidefinite")
    if np.linalg.eigvalsh(Q2).min() <= 0:
        raise RiccatiError("Q2 must be positive definite")

    # Balance: x = diag(t) x_bal.  Powers of two, so the balanced problem is the
    # given one exactly, and its eigenvalues (named in the messages) are A's.
    Qz = M.T @ Q1 @ M
    Qz = (Qz + Qz.T) / 2
    G = B @ np.linalg.solve(Q2, B.T)
    G = (G + G.T) / 2
    t = _state_scaling(A, G, Qz)
    A_b = A * t / t[:, None]  # diag(t)^-1 A diag(t)
    B_b = B / t[:, None]
    M_b = M * t
    Qz_b = Qz * t * t[:, None]

    uncontrollable = _pbh_unreachable(A_b, B_b, tol, "closed right half plane")
    if uncontrollable:
        raise RiccatiError(
            f"(A, B) is not stabilizable: the mode(s) at {_fmt(uncontrollable)} cannot be reached by B"
            " (every mode with Re >= 0 must be reachable)"
        )
    # Only unobservable modes ON the imaginary axis rule out a stabilizing
    # solution: the cost does not see them, so moving them off the axis can be
    # made as cheap as we like but never free (H has eigenvalues on the axis and
    # the optimum is not attained).  An unobservable unstable mode is fine: the
    # stable subspace of H mirrors it into the left half plane.
    unobservable = _pbh_unreachable(A_b.T, (_symmetric_sqrt(Q1) @ M_b).T, tol, "imaginary axis")
    if unobservable:
        raise RiccatiError(
            f"(A, Q1^(1/2) M) has unobservable mode(s) on the imaginary axis at {_fmt(unobservable)}:"
            " no stabilizing solution; unpenalized modes are accepted only off the axis"
        )

    G_b = G / t / t[:, None]
    H = np.block([[A_b, -G_b], [-Qz_b, -A_b.T]])
    # Relative to the balanced H, without the old floor of 1 (which made the
    # test depend on the time scale).
    scale = float(np.linalg.norm(H, 1))
    if method == "eigenvectors":
        eigenvalues, vectors = np.linalg.eig(H)
        if np.any(np.abs(eigenvalues.real) <= tol * scale):
            raise RiccatiError("the Hamiltonian has eigenvalues on the imaginary axis: no stabilizing solution")
        W = vectors[:, eigenvalues.real < 0]
    else:
        T, Z, sdim = scipy.linalg.schur(H, output="real", sort="lhp")
        if np.any(np.abs(np.linalg.eigvals(T).real) <= tol * scale):
            raise RiccatiError("the Hamiltonian has eigenvalues on the imaginary axis: no stabilizing solution")
        W = Z[:, :sdim]
    if W.shape[1] != n:
        raise RiccatiError(f"the Hamiltonian has {W.shape[1]} stable eigenvalues, expected {n}")
    W1, W2 = W[:n], W[n:]
    if np.linalg.cond(W1) > 1.0 / np.finfo(float).eps ** 0.75:
        if method == "eigenvectors":
            raise RiccatiError("W1 is singular to working precision (defective Hamiltonian); try method='schur'")
        raise RiccatiError(
            "W1 is singular to working precision: (A, B) is too close to losing stabilizability for a solution"
        )
    S_b = np.linalg.solve(W1.T, W2.T).T
    if np.iscomplexobj(S_b):
        if np.abs(S_b.imag).max() > 1e-8 * np.abs(S_b).max():
            raise RiccatiError("the solution has a significant imaginary part: no real stabilizing solution")
        S_b = S_b.real
    S_b = (S_b + S_b.T) / 2
    # The tests above are numerical; this one is the definition.
    closed_loop = np.linalg.eigvals(A_b - G_b @ S_b).real.max()
    if not closed_loop < 0:
        raise RiccatiError(
            f"the computed S does not stabilize A - B Q2^-1 B^T S (an eigenvalue has Re = {closed_loop:.3g}):"
            " the problem is too close to having no stabilizing solution"
        )
    # S = T^-T S_bal T^-1 with T = diag(t).
    return np.asarray(S_b / t / t[:, None])


def _fmt(values: list[complex]) -> str:
    return ", ".join(f"{v.real:.6g}" if abs(v.imag) < 1e-12 else f"{v:.6g}" for v in values)
