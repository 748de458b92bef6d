"""State-space realizations of SISO rational functions: the one companion form synth uses.

Every realization of a coefficient pair ``num/den`` in synth starts from
:func:`companion` (the controllable canonical form, the same matrices as
:func:`scipy.signal.tf2ss`), optionally followed by the diagonal similarity of
:func:`balance_diagonal`, which equalizes row and column norms without changing
the transfer function.  Minimal and balanced realizations of stable systems
are built on top of these by :mod:`synth.core.balance`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["companion", "balance_diagonal"]


def companion(num, den) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Controllable canonical realization ``(A, B, C, d)`` of a proper ``num/den``.

    Parameters
    ----------
    num : array_like
        Numerator coefficients, descending powers, ``len(num) <= len(den)``.
    den : array_like
        Denominator coefficients, descending powers, ``den[0] != 0``.

    Returns
    -------
    A : numpy.ndarray
        ``n x n`` with first row ``-den[1:] / den[0]`` and ones on the subdiagonal.
    B : numpy.ndarray
        ``n x 1``, the first unit vector.
    C : numpy.ndarray
        ``1 x n``, ``num[1:] - d den[1:]`` (after normalizing and padding ``num``).
    d : float
        Feedthrough ``num[0] / den[0]`` of the padded numerator.

    Raises
    ------
    ValueError
        For an improper pair or a vanishing leading denominator coefficient.
    """
    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.atleast_1d(np.asarray(den, dtype=float))
    if den.size == 0 or den[0] == 0.0:
        raise ValueError("the leading denominator coefficient must be nonzero")
    if num.size > den.size:
        raise ValueError(f"improper pair: numerator degree {num.size - 1} > denominator degree {den.size - 1}")
    if den[0] != 1.0:
        num, den = num / den[0], den / den[0]
    n = den.size - 1
    if num.size < n + 1:
        num = np.concatenate([np.zeros(n + 1 - num.size), num])
    d = float(num[0])
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    if n:
        A[0, :] = -den[1:]
        A[1:, :-1] = np.eye(n - 1)
        B[0, 0] = 1.0
    C = (num[1:] - d * den[1:]).reshape(1, n)
    return A, B, C, d


def balance_diagonal(A: np.ndarray, B: np.ndarray, C: np.ndarray, *, include_io: bool = True):
    """Diagonal similarity ``T^{-1} A T, T^{-1} B, C T`` equalizing row and column norms.

    Parameters
    ----------
    A : numpy.ndarray
        ``n x n`` state matrix.
    B : numpy.ndarray
        Input matrix, ``n x 1`` (or a length-``n`` vector; the shape is kept).
    C : numpy.ndarray
        Output matrix, ``1 x n`` (or a length-``n`` vector; the shape is kept).
    include_io : bool
        Balance the whole system matrix ``[[A, B], [C, 0]]`` (default), or
        ``A`` alone.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        The scaled ``A, B, C``; ``T`` is a diagonal of powers of 2, so the
        scaling itself adds no rounding error.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if n == 0:
        return A, B, C
    Bm = np.asarray(B, dtype=float)
    Cm = np.asarray(C, dtype=float)
    if include_io:
        M = np.block([[A, Bm.reshape(n, 1)], [Cm.reshape(1, n), np.zeros((1, 1))]])
        _, (sca, _) = sla.matrix_balance(M, permute=False, separate=True)
        sx = sca[:-1] / sca[-1]
        A = A * sx[None, :] / sx[:, None]
    else:
        A, (sx, _) = sla.matrix_balance(A, permute=False, separate=True)
    if Bm.ndim == 2:
        Bm = Bm / sx[:, None]
    else:
        Bm = Bm / sx
    Cm = Cm * (sx[None, :] if Cm.ndim == 2 else sx)
    return A, Bm, Cm
