"""The structure of a state-space model without slycot: Kalman decomposition, minimal realization, invariant zeros.

Plain functions on python-control ``StateSpace`` objects, continuous or discrete::

    from reglab.analysis import invariant_zeros, minimal_realization
    minimal_realization(lab.linearize("rest")).sys   # the controllable and observable part
    invariant_zeros(lab.linearize("rest"))            # s (z when discrete), sorted

Why this module exists: python-control's ``minreal`` needs slycot (``tb01pd``)
and its ``zeros()`` needs slycot (``ab08nd``) for a system with a different
number of inputs and outputs; reglab does not depend on slycot (a Fortran
build).  Everything here uses orthogonal transformations only:

* controllable and observable subspaces by the orthogonal staircase (block
  Krylov with re-orthogonalization, Van Dooren 1981) on a diagonally balanced
  model, and per eigenvalue the PBH margin ``sigma_min([A - lambda I, B])``
  beside it (a mode the staircase keeps but PBH nearly loses is *weakly*
  controllable: the report shows both numbers rather than one hidden behind
  the other);
* invariant zeros as the finite generalized eigenvalues of the Rosenbrock
  pencil ``[[A - sI, B], [C, D]]`` (python-control's scipy QZ for a square
  system), non-square systems squared down by fixed random projections first,
  every candidate verified by the rank drop of the original pencil;
* the minimal realization by the staircase, and fast modes split off by an
  ordered real Schur form and a Sylvester equation (modal truncation).

The kernel knows nothing of MuJoCo or of the report's text; the helpers the rest
of :mod:`reglab.analysis` shares (:func:`sorted_values`, :func:`classify`, ...)
are public here but not part of ``reglab.analysis``'s own namespace.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
import scipy.linalg

from reglab.errors import ReglabError

__all__ = [
    "ORIGIN_RTOL",
    "RANK_RTOL",
    "ReducedModel",
    "Subspace",
    "classify",
    "complex_dict",
    "continuous_equivalent",
    "decomposition",
    "drop_modes",
    "invariant_zeros",
    "krylov_basis",
    "match_values",
    "matrices",
    "minimal_from",
    "minimal_realization",
    "origin_tolerance",
    "sample_time",
    "sorted_values",
]

# Relative rank tolerance of the staircase and PBH tests.  A MuJoCo linearization is a finite
# difference, accurate to about 1e-10 of its entries; a direction weaker than 1e-8 of ||A|| cannot be
# told from an exactly uncontrollable one.
RANK_RTOL = 1e-8
# A pole this many times slower than the fastest (or below sqrt(eps) ||A||) is taken as at s = 0: a
# double integrator's Jordan block splits by the square root of the linearization's error.
ORIGIN_RTOL = 1e-5


# ----------------------------------------------------------------------------------------- data classes
def complex_dict(z: complex) -> dict[str, float]:
    """A complex number as plain data, ``{"re": ..., "im": ...}`` (for JSON)."""
    return {"re": float(z.real), "im": float(z.imag)}


@dataclass(frozen=True)
class Subspace:
    """The controllable (or observable) part: its dimension by the staircase, the controllability
    (observability) matrix's numerical rank, the modes left out by eigenvalue, and whether every one of
    them is asymptotically stable (stabilizable; detectable)."""

    dimension: int
    matrix_rank: int
    states: int
    missing_modes: tuple[complex, ...]
    stable_complement: bool

    def to_dict(self) -> dict[str, Any]:
        return {
            "dimension": self.dimension,
            "matrix_rank": self.matrix_rank,
            "states": self.states,
            "missing_modes": [complex_dict(z) for z in self.missing_modes],
        }


@dataclass(frozen=True)
class ReducedModel:
    """A reduced model: ``sys`` (labelled), the poles it left out and why.

    Its states are original states (``x[idx]`` on the kept subspace) when those coordinates are well
    conditioned, ``z1, z2, ...`` otherwise (``labelled`` says which).
    """

    sys: Any
    dropped: tuple[complex, ...]
    why: str
    labelled: bool

    @property
    def poles(self) -> np.ndarray:
        return sorted_values(np.linalg.eigvals(self.sys.A)) if self.sys.nstates else np.zeros(0, complex)

    def to_dict(self) -> dict[str, Any]:
        return {
            "states": list(self.sys.state_labels),
            "labelled": self.labelled,
            "why": self.why,
            "dropped": [complex_dict(z) for z in self.dropped],
            "poles": [complex_dict(z) for z in self.poles],
            "A": np.asarray(self.sys.A).tolist(),
            "B": np.asarray(self.sys.B).tolist(),
            "C": np.asarray(self.sys.C).tolist(),
            "D": np.asarray(self.sys.D).tolist(),
        }


# ------------------------------------------------------------------------------------------- numerics
def sorted_values(values: np.ndarray) -> np.ndarray:
    """Complex values by magnitude, conjugate pairs together (positive imaginary part first)."""
    values = np.asarray(values, dtype=complex)
    return values[np.lexsort((-values.imag, np.round(-values.real, 12), np.round(np.abs(values), 9)))]


def matrices(sys: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C, D)`` of ``sys`` as 2-D float arrays."""
    return tuple(np.atleast_2d(np.asarray(M, dtype=float)) for M in (sys.A, sys.B, sys.C, sys.D))  # type: ignore[return-value]


def sample_time(sys: Any) -> float | None:
    """``sys.dt`` in seconds for a discrete system, None for a continuous one.

    Raises
    ------
    ReglabError
        A discrete system without a numeric sample time (``dt=True``).
    """
    if not control.isdtime(sys, strict=True):
        return None
    if sys.dt is True:
        raise ReglabError("a discrete system needs a numeric sample time dt (got dt=True); give dt in seconds")
    return float(sys.dt)


def continuous_equivalent(values: np.ndarray, dt: float | None) -> np.ndarray:
    """Continuous (equivalent) poles: the values themselves, or log(z) / dt (-inf for z = 0)."""
    values = np.asarray(values, dtype=complex)
    if dt is None:
        return values
    s = np.full(values.shape, -np.inf, dtype=complex)
    nonzero = values != 0
    s[nonzero] = np.log(values[nonzero]) / dt
    return s


def _balancing(A: np.ndarray) -> np.ndarray:
    """Diagonal scaling t (powers of 2) with T^-1 A T better balanced, T = diag(t).

    Entries at rounding level (a finite difference's 1e-15 where the physics has an exact zero) are
    ignored: balancing would otherwise scale a state by 1e9 to make them count.
    """
    if A.size == 0 or not np.any(A):
        return np.ones(A.shape[0])
    cleaned = np.where(np.abs(A) > 1e-12 * np.abs(A).max(), A, 0.0)
    _, (scale, _) = scipy.linalg.matrix_balance(cleaned, permute=False, separate=True)
    return np.asarray(scale, dtype=float)


def _unit_columns(M: np.ndarray) -> np.ndarray:
    norms = np.linalg.norm(M, axis=0)
    return M / np.where(norms > 0, norms, 1.0)


def krylov_basis(A: np.ndarray, B: np.ndarray, rtol: float) -> np.ndarray:
    """Orthonormal basis of span{B, AB, A^2 B, ...}: the staircase's controllable subspace.

    Each step keeps the directions of ``A @ (new block)`` that are new by more than ``rtol`` of the
    scale; it is the orthogonal staircase of Van Dooren, without forming the badly scaled A^k B.
    """
    n = A.shape[0]
    basis = np.zeros((n, 0))
    scale = max(float(np.linalg.norm(A, 2)) if n else 0.0, float(np.linalg.norm(B, 2)) if B.size else 0.0)
    if n == 0 or scale == 0.0:
        return basis
    block = B
    while basis.shape[1] < n and block.shape[1]:
        for _ in range(2):  # twice: one Gram-Schmidt pass loses orthogonality when the block is nearly in the basis
            block = block - basis @ (basis.T @ block)
        U, s, _ = np.linalg.svd(block, full_matrices=False)
        rank = int(np.sum(s > rtol * scale))
        if rank == 0:
            break
        new = U[:, :rank]
        basis = np.hstack([basis, new])
        block = A @ new
    return basis[:, :n]


def _complement(V: np.ndarray, n: int) -> np.ndarray:
    if V.shape[1] == 0:
        return np.eye(n)
    if V.shape[1] >= n:
        return np.zeros((n, 0))
    return scipy.linalg.null_space(V.T)


def _pbh_margin(A: np.ndarray, B: np.ndarray, lam: complex) -> float:
    n = A.shape[0]
    pencil = np.hstack([A - lam * np.eye(n), B])
    scale = max(float(np.linalg.norm(np.hstack([A, B]), 2)), 1e-300)
    return float(np.linalg.svd(pencil, compute_uv=False)[-1] / scale)


def match_values(values: Sequence[complex], targets: Sequence[complex], rtol: float, atol: float) -> list[bool]:
    """For each of ``values``, whether it pairs off with one of ``targets`` (each target used once)."""
    left = list(targets)
    found = []
    for v in values:
        if not left:
            found.append(False)
            continue
        distances = [abs(v - t) for t in left]
        k = int(np.argmin(distances))
        if distances[k] <= atol + rtol * max(abs(v), abs(left[k])):
            found.append(True)
            left.pop(k)
        else:
            found.append(False)
    return found


def origin_tolerance(A: np.ndarray, dt: float | None) -> float:
    """|s| (1/s) below which a pole is taken as at s = 0, and |Re s| below which it is on the axis."""
    n = A.shape[0]
    if n == 0:
        return 0.0
    norm = float(np.linalg.norm(A - np.eye(n), 2)) / dt if dt is not None else float(np.linalg.norm(A, 2))
    s = continuous_equivalent(np.linalg.eigvals(A), dt)
    finite = np.abs(s[np.isfinite(s)])
    radius = float(finite.max()) if finite.size else 0.0
    return max(math.sqrt(np.finfo(float).eps) * norm, ORIGIN_RTOL * radius)


def classify(s: complex, tol: float) -> tuple[str, bool]:
    """``(stability, at_origin)`` of a continuous (equivalent) pole ``s``, with the origin tolerance ``tol``.

    ``stability`` is ``"stable"``, ``"marginal"`` (``|Re s| <= tol``) or ``"unstable"``; ``s = -inf``
    (z = 0, a pure delay) is stable.
    """
    if not np.isfinite(s):
        return "stable", False  # z = 0: a pure delay
    if s.real > tol:
        return "unstable", False
    if s.real >= -tol:
        return "marginal", abs(s) <= tol
    return "stable", False


# --------------------------------------------------------------------------------- Kalman decomposition
def _relabel(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, E: np.ndarray, dropped: np.ndarray, names: Sequence[str]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str], bool]:
    """The reduced model ``(A, B, C)`` (coordinates z, ``x = E z``) in coordinates ``x[idx]``, if well conditioned.

    The states chosen are those the dropped directions (columns of ``dropped``) touch least, so that
    ``x[idx]`` of the full model stays close to the reduced state when the dropped modes are excited;
    ties and the rest go by how independent they are (each must add to the rank of ``E[idx]``).
    """
    k = A.shape[0]
    if k == 0:
        return A, B, C, [], True
    rows = np.linalg.norm(E, axis=1)
    touched = np.linalg.norm(dropped, axis=1) if dropped.size else np.zeros(len(rows))
    share = touched / np.maximum(touched + rows, 1e-300)
    idx: list[int] = []
    for i in np.lexsort((-rows, np.round(share, 6))):
        if rows[i] <= 1e-12 * rows.max():
            continue
        trial = E[[*idx, int(i)]]
        sv = np.linalg.svd(trial / np.linalg.norm(trial, axis=1, keepdims=True), compute_uv=False)
        if sv[-1] > 1e-3:
            idx.append(int(i))
        if len(idx) == k:
            break
    if len(idx) < k:
        return A, B, C, [f"z{i + 1}" for i in range(k)], False
    idx.sort()
    T = E[idx]
    if np.linalg.cond(T) > 1e6:
        return A, B, C, [f"z{i + 1}" for i in range(k)], False
    A_r = T @ np.linalg.solve(T.T, A.T).T
    return A_r, T @ B, np.linalg.solve(T.T, C.T).T, [names[i] for i in idx], True


def _model(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, dt: float | None, sys: Any, states) -> Any:
    return control.ss(
        A,
        B,
        C,
        D,
        0 if dt is None else dt,
        states=list(states) if A.shape[0] else 0,
        inputs=list(sys.input_labels),
        outputs=list(sys.output_labels),
    )


def decomposition(sys: Any, rtol: float) -> dict[str, Any]:
    """Controllable and observable subspaces, their missing modes, and the minimal realization.

    The keys: ``eig`` (eigenvalues of A, unsorted), ``V`` and ``W`` (orthonormal bases of the
    controllable and observable subspaces, balanced coordinates), ``uncontrollable`` and
    ``unobservable`` (the missing modes, sorted), ``minimal`` (the pieces :func:`minimal_from` takes),
    ``dropped`` (the modes the minimal realization leaves out, sorted), and ``ctrb_margin`` and
    ``obsv_margin`` (the PBH margins, per entry of ``eig``).
    """
    A, B, C, D = matrices(sys)
    n = A.shape[0]
    t = _balancing(A)
    Ab = A * t[None, :] / t[:, None]
    Bb, Cb = B / t[:, None], C * t[None, :]
    Bn, Cn = _unit_columns(Bb), _unit_columns(Cb.T)
    V = krylov_basis(Ab, Bn, rtol)
    W = krylov_basis(Ab.T, Cn, rtol)
    U, N = _complement(V, n), _complement(W, n)
    uncontrollable = np.linalg.eigvals(U.T @ Ab @ U) if U.shape[1] else np.zeros(0, complex)
    unobservable = np.linalg.eigvals(N.T @ Ab @ N) if N.shape[1] else np.zeros(0, complex)
    # The minimal realization: the controllable part (restriction to an invariant subspace), then its
    # observable part (the quotient by the unobservable subspace), both by orthonormal bases.
    Ac, Bc, Cc = V.T @ Ab @ V, V.T @ Bb, Cb @ V
    Wc = krylov_basis(Ac.T, _unit_columns(Cc.T), rtol)
    Nc = _complement(Wc, Wc.shape[0])
    Am, Bm, Cm = Wc.T @ Ac @ Wc, Wc.T @ Bc, Cc @ Wc
    E = t[:, None] * (V @ Wc)
    # What the quotient drops: unobservable directions the input does reach.
    hidden = t[:, None] * (V @ Nc)
    dropped = np.concatenate([uncontrollable, np.linalg.eigvals(Nc.T @ Ac @ Nc) if Nc.shape[1] else []])
    eig = np.linalg.eigvals(A) if n else np.zeros(0, complex)
    return {
        "eig": eig,
        "V": V,
        "W": W,
        "uncontrollable": sorted_values(uncontrollable),
        "unobservable": sorted_values(unobservable),
        "minimal": (Am, Bm, Cm, D, E, hidden),
        "dropped": sorted_values(dropped),
        "ctrb_margin": [_pbh_margin(Ab, Bn, lam) for lam in eig],
        "obsv_margin": [_pbh_margin(Ab.T, Cn, np.conj(lam)) for lam in eig],
    }


def minimal_realization(sys: Any, *, rtol: float = RANK_RTOL) -> ReducedModel:
    """The controllable and observable part of ``sys``: the minimal realization, without slycot.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous or discrete.
    rtol : float
        Relative rank tolerance of the staircase (on the balanced model, inputs and outputs scaled to
        unit norm).

    Returns
    -------
    ReducedModel
        Same transfer function, fewer states where modes were uncontrollable or unobservable; its
        states are original ones when the kept subspace allows it.
    """
    return minimal_from(sys, decomposition(sys, rtol))


def minimal_from(sys: Any, parts: dict[str, Any]) -> ReducedModel:
    """The minimal realization of ``sys`` from its :func:`decomposition` ``parts``."""
    Am, Bm, Cm, D, E, hidden = parts["minimal"]
    why = "uncontrollable or unobservable modes removed (the same transfer function)"
    if Am.shape[0] == sys.nstates:
        # Nothing to remove: the model itself, not a rotation of it that blurs its repeated eigenvalues.
        return ReducedModel(
            _model(*matrices(sys), sample_time(sys), sys, sys.state_labels),
            (),
            "nothing to remove: the model is minimal",
            True,
        )
    A_r, B_r, C_r, names, labelled = _relabel(Am, Bm, Cm, E, hidden, list(sys.state_labels))
    dropped = tuple(complex(z) for z in parts["dropped"])
    return ReducedModel(_model(A_r, B_r, C_r, D, sample_time(sys), sys, names), dropped, why, labelled)


def drop_modes(model: ReducedModel, fast: Callable[[complex], bool], dt: float | None, why: str) -> ReducedModel | None:
    """``model`` without the modes for which ``fast(s)`` holds: a modal truncation (ordered real Schur).

    ``s`` is the continuous (equivalent) pole; None when no mode is dropped (or ``model`` has no states).
    """
    sys = model.sys
    A, B, C, D = matrices(sys)
    n = sys.nstates
    if n == 0:
        return None

    def keep(re: float, im: float) -> bool:
        return not fast(complex(continuous_equivalent(np.array([re + 1j * im]), dt)[0]))

    T, Z, k = scipy.linalg.schur(A, output="real", sort=keep)
    if k == n:
        return None
    T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
    X = scipy.linalg.solve_sylvester(T11, -T22, -T12)
    left = Z[:, :k].T - X @ Z[:, k:].T
    E = Z[:, :k]
    A_r, B_r, C_r, names, labelled = _relabel(T11, left @ B, C @ E, E, E @ X + Z[:, k:], list(sys.state_labels))
    dropped = np.linalg.eigvals(T22)
    return ReducedModel(
        _model(A_r, B_r, C_r, D, dt, sys, names),
        tuple(complex(z) for z in sorted_values(dropped)),
        why,
        labelled and model.labelled,
    )


# ----------------------------------------------------------------------------------------------- zeros
def invariant_zeros(sys: Any, *, rtol: float = 1e-6) -> np.ndarray:
    """Invariant zeros of ``sys``: where ``[[A - sI, B], [C, D]]`` drops below its normal rank.

    The candidates are the finite generalized eigenvalues of the pencil, from python-control's
    ``StateSpace.zeros()``: without slycot it runs scipy's QZ on ``[[A, B], [C, D]]`` against
    ``[[I, 0], [0, 0]]``, but only for a square system.  A square system of full normal rank gives it
    ``sys`` itself; a non-square one (or one of deficient normal rank r) is first squared down to r
    inputs and r outputs by fixed random orthonormal projections, whose zeros contain the true ones.
    Either way each candidate is kept only if the original pencil loses rank there (its (n + r)-th
    singular value below ``rtol`` of its largest), and candidates beyond ``1e8 ||[[A, B], [C, D]]||``
    (or 1e12: numerically infinite eigenvalues) are not zeros.  The results are bit for bit those of
    the QZ reglab ran itself before (the same LAPACK call on the same matrices); with slycot
    installed python-control would use ``ab08nd`` instead, whose candidates differ in the last bits.

    Returns
    -------
    ndarray of complex
        The zeros (z-domain for a discrete system), sorted; empty when there are none.
    """
    A, B, C, D = matrices(sys)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if n == 0:
        return np.zeros(0, complex)
    rng = np.random.default_rng(20090101)

    def pencil(s: complex) -> np.ndarray:
        return np.block([[A - s * np.eye(n), B], [C, D]])

    scale = max(1.0, float(np.linalg.norm(np.block([[A, B], [C, D]]), 2)))
    probe = scale * complex(rng.uniform(0.5, 1.5), rng.uniform(0.5, 1.5))
    sv = np.linalg.svd(pencil(probe), compute_uv=False)
    rank = int(np.sum(sv > 1e-10 * sv[0])) - n
    if rank <= 0:
        return np.zeros(0, complex)
    if p == m == rank and isinstance(sys, control.StateSpace):
        square = sys
    else:
        left = np.eye(p) if p == rank else np.linalg.qr(rng.standard_normal((p, rank)))[0].T
        right = np.eye(m) if m == rank else np.linalg.qr(rng.standard_normal((m, rank)))[0]
        square = control.ss(A, B @ right, left @ C, left @ D @ right)
    candidates = np.asarray(square.zeros(), dtype=complex)
    # python-control drops the infinite eigenvalues (beta = 0) only; those at |z| >= 1e12 are infinite too.
    candidates = candidates[np.abs(candidates) < 1e12]
    zeros = []
    for z in candidates:
        if abs(z) > 1e8 * scale:
            continue
        sv = np.linalg.svd(pencil(z), compute_uv=False)
        if sv[n + rank - 1] <= rtol * sv[0]:
            zeros.append(complex(z.real, 0.0) if abs(z.imag) <= 1e-12 * max(1.0, abs(z)) else complex(z))
    return sorted_values(np.array(zeros, dtype=complex))
