"""Square-root balanced truncation of stable SISO realizations (one implementation).

The Gramians ``P`` and ``Q`` of a stable ``(A, B, C)`` are factored through
their symmetric eigen-decompositions (``P = Lp Lp^T``), which, unlike
Cholesky, also works for semidefinite Gramians (uncontrollable or unobservable
states).  With the SVD ``Lq^T Lp = U S V^T`` the balancing transformation is
``T = Lp V S^{-1/2}``, ``T^{-1} = S^{-1/2} U^T Lq^T``; the Hankel singular
values are ``S``.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["balanced_truncation"]


def balanced_truncation(A: np.ndarray, B: np.ndarray, C: np.ndarray, *, order: int | None = None,
                        rtol: float = 1e-12, floor: float = 1e-15):
    """Balanced (and truncated) realization of a stable SISO ``C (sI - A)^{-1} B``.

    Parameters
    ----------
    A : numpy.ndarray
        ``n x n``, Hurwitz.
    B : numpy.ndarray
        ``n x 1``.
    C : numpy.ndarray
        ``1 x n``.
    order : int, optional
        States to keep.  Without it, every state whose Hankel singular value
        exceeds ``rtol`` times the largest is kept (a minimal realization).
    rtol : float
        Relative Hankel-singular-value threshold when ``order`` is not given.
    floor : float
        With ``order`` given, states with a Hankel singular value at or below
        ``floor`` times the largest are dropped even if fewer than ``order`` remain.

    Returns
    -------
    Ar, Br, Cr : numpy.ndarray
        The balanced truncated realization (``k x k``, ``k x 1``, ``1 x k``).
    hsv : numpy.ndarray
        Every Hankel singular value of the input realization, decreasing.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    C = np.asarray(C, dtype=float)
    n = A.shape[0]
    if n == 0:
        return A, B.reshape(0, 1), C.reshape(1, 0), np.zeros(0)
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    Q = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    wp, Vp = np.linalg.eigh(0.5 * (P + P.T))
    wq, Vq = np.linalg.eigh(0.5 * (Q + Q.T))
    Lp = Vp * np.sqrt(np.clip(wp, 0.0, None))
    Lq = Vq * np.sqrt(np.clip(wq, 0.0, None))
    U, s, Vt = np.linalg.svd(Lq.T @ Lp)
    if s[0] == 0.0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), s
    if order is None:
        keep = int(np.sum(s > rtol * s[0]))
    else:
        keep = min(int(order), int(np.sum(s > floor * s[0])))
    U, sk, Vt = U[:, :keep], s[:keep], Vt[:keep, :]
    si = 1.0 / np.sqrt(sk)
    T = Lp @ Vt.T * si
    Ti = (si[:, None] * U.T) @ Lq.T
    return Ti @ A @ T, Ti @ B, C @ T, s
