"""Realizations: a transfer function as a state-space model that never differentiates its input.

:func:`observable_canonical_form` places the coefficients in the matrices exactly, where
python-control's ``observable_form(tf2ss(num, den))`` recomputes them (A from the eigenvalues of
``tf2ss``'s A, B through the observability matrices): the same form, off by up to about 2e-14
relative for the labs' transfer functions, enough to change results' last bits.  And it needs an
observable realization to start from: for a pole-zero pair that cancels (``num = [1, 1]``,
``den = [1, 3, 2]``) ``tf2ss`` without slycot keeps both states, and ``observable_form`` raises
``ValueError`` (transformation matrix singular), while ours returns the 2-state observable form, its
cancelled mode (here s = -1) uncontrollable.
"""

from __future__ import annotations

import control
import numpy as np
from numpy.typing import ArrayLike

from reglab.errors import ReglabError

__all__ = ["observable_canonical_form"]


def observable_canonical_form(num: ArrayLike, den: ArrayLike) -> control.StateSpace:
    """The observable canonical realization of ``num(s) / den(s)`` (a proper transfer function).

    With ``den = s^n + a1 s^(n-1) + ... + an`` (made monic) and the direct term
    ``d = num_n / den_n`` split off (biproper case) so that
    ``num / den = d + (b1 s^(n-1) + ... + bn) / den``::

        dx/dt = [[-a1, 1, 0, ..., 0],          [[b1],
                 [-a2, 0, 1, ..., 0],           [b2],
                 ...                      x  +   ...   u,      y = x1 + d u
                 [-an, 0, 0, ..., 0]]           [bn]]

    the form of the thesis's section 3.3.1 (and of python-control's
    ``canonical_form(sys, "observable")``).  No derivative of the input
    appears anywhere: a biproper transfer function passes a step through its
    direct term ``d`` and only *integrates* the rest.

    Parameters
    ----------
    num, den : sequence of float
        Coefficients in descending powers of s; ``len(num) <= len(den)``.

    Returns
    -------
    control.StateSpace
        Continuous, ``n = len(den) - 1`` states.
    """
    numerator = np.atleast_1d(np.asarray(num, dtype=float))
    denominator = np.atleast_1d(np.asarray(den, dtype=float))
    # Leading zeros (a numerator of lower degree written out in full) are not coefficients.
    nu = numerator[np.argmax(numerator != 0) :] if numerator.any() else numerator[-1:]
    de = denominator[np.argmax(denominator != 0) :] if denominator.any() else denominator[-1:]
    if de.size < 2:
        raise ReglabError("the denominator must have degree >= 1 for a state-space realization")
    if nu.size > de.size:
        raise ReglabError(
            f"the transfer function is improper (numerator degree {nu.size - 1} > denominator degree "
            f"{de.size - 1}): it has no state-space realization, and implementing it differentiates its input"
        )
    if not (np.all(np.isfinite(nu)) and np.all(np.isfinite(de))):
        raise ReglabError("transfer function coefficients must be finite")
    nu, de = nu / de[0], de / de[0]
    n = de.size - 1
    padded = np.concatenate([np.zeros(de.size - nu.size), nu])
    d = padded[0]
    b = padded[1:] - d * de[1:]
    A = np.zeros((n, n))
    A[:, 0] = -de[1:]
    A[:-1, 1:] = np.eye(n - 1)
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    return control.ss(A, b.reshape(n, 1), C, [[d]])
