"""Pick matrices: certified positivity tests and one-point extension intervals.

Two classical interpolation theorems on the open right half plane, for
distinct points ``s_k`` closed under conjugation and conjugate-symmetric data:

* **Positive real** (Carathéodory-Pick): an analytic ``G`` with ``Re G >= 0``
  and ``G(s_k) = g_k`` exists iff ``[(g_i + conj g_k) / (s_i + conj s_k)]`` is
  positive semidefinite.
* **Bounded real** (Nevanlinna-Pick): an analytic ``S`` with ``|S| <= 1`` and
  ``S(s_k) = w_k`` exists iff ``[(1 - w_i conj w_k) / (s_i + conj s_k)]`` is
  positive semidefinite.

A *failure* is declared only when it is certain despite rounding: the smallest
eigenvalue of the diagonally normalized matrix must lie below ``-tol``, where
``tol`` bounds (Weyl's inequality) the effect of the rounding errors of the
entries (an entrywise bound propagated from the data) plus the backward error of
the symmetric eigensolver.  Every "fails" is therefore a proof that the
interpolation problem has no solution for the data as given.

The extension intervals answer: given such data (with a *definite* Pick
matrix), which real values can the function take at a real point ``sigma > 0``?
By the Schur complement of the Pick matrix augmented with ``(sigma, x)`` the
answer is the set where a concave quadratic in ``x`` is non-negative: an
interval (the real section of the Weyl disc).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..core.display import Display

__all__ = [
    "PickTest",
    "bounded_real_floor",
    "bounded_real_interval",
    "bounded_real_pick",
    "positive_real_interval",
    "positive_real_pick",
]

_EPS = np.finfo(float).eps
# safety factor on the first-order rounding bounds
_SAFETY = 16.0


@dataclass(frozen=True, kw_only=True)
class PickTest(Display):
    """Outcome of one certified Pick test.

    Attributes
    ----------
    min_eigenvalue : float
        Smallest eigenvalue of the Pick matrix normalized to unit diagonal.
    tolerance : float
        Certified bound on the rounding error of ``min_eigenvalue``.
    fails : bool
        ``min_eigenvalue < -tolerance``: no interpolant exists (certain).
    """

    _headline = ("min_eigenvalue", "tolerance", "fails")

    min_eigenvalue: float
    tolerance: float
    fails: bool


def _certified(P: np.ndarray, E: np.ndarray) -> PickTest:
    d = np.real(np.diag(P)).copy()
    dE = np.real(np.diag(E))
    if np.any(d < -dE):  # a negative diagonal entry beyond rounding: fails
        k = int(np.argmin(d + dE))
        return PickTest(min_eigenvalue=float(d[k] / max(dE[k], 1e-300)), tolerance=1.0, fails=True)
    d = np.maximum(d, np.maximum(dE, 1e-300))
    r = 1.0 / np.sqrt(d)
    Pn = P * r[:, None] * r[None, :]
    En = E * r[:, None] * r[None, :]
    Pn = 0.5 * (Pn + Pn.conj().T)
    lam = np.linalg.eigvalsh(Pn)
    n = P.shape[0]
    tol = float(np.linalg.norm(En)) + _SAFETY * n * _EPS * float(np.max(np.abs(lam)))
    return PickTest(min_eigenvalue=float(lam[0]), tolerance=tol, fails=bool(lam[0] < -tol))


def positive_real_pick(points: np.ndarray, values: np.ndarray, value_errors: np.ndarray) -> PickTest:
    """Certified Carathéodory-Pick test for a positive-real interpolant.

    Parameters
    ----------
    points : numpy.ndarray
        Distinct points in the open right half plane.
    values : numpy.ndarray
        Prescribed values ``g_k``.
    value_errors : numpy.ndarray
        Absolute error bounds of the computed ``g_k``.

    Returns
    -------
    PickTest
    """
    s = np.asarray(points, complex)
    g = np.asarray(values, complex)
    dg = np.asarray(value_errors, float)
    den = s[:, None] + s.conj()[None, :]
    num = g[:, None] + g.conj()[None, :]
    P = num / den
    ad = np.abs(den)
    E = _SAFETY * ((dg[:, None] + dg[None, :] + _EPS * (np.abs(g)[:, None] + np.abs(g)[None, :])) / ad
                   + np.abs(P) * _EPS * (np.abs(s)[:, None] + np.abs(s)[None, :]) / ad)
    return _certified(P, E)


def bounded_real_pick(points: np.ndarray, values: np.ndarray, value_errors: np.ndarray) -> PickTest:
    """Certified Nevanlinna-Pick test for an interpolant with ``|S| <= 1``.

    Parameters
    ----------
    points : numpy.ndarray
        Distinct points in the open right half plane.
    values : numpy.ndarray
        Prescribed values ``w_k``.
    value_errors : numpy.ndarray
        Absolute error bounds of the computed ``w_k``.

    Returns
    -------
    PickTest
        ``fails`` proves that no analytic ``|S| <= 1`` takes these values.
    """
    s = np.asarray(points, complex)
    w = np.asarray(values, complex)
    dw = np.asarray(value_errors, float)
    den = s[:, None] + s.conj()[None, :]
    P = (1.0 - w[:, None] * w.conj()[None, :]) / den
    ad = np.abs(den)
    aw = np.abs(w)
    E = _SAFETY * ((dw[:, None] * (aw[None, :] + dw[None, :]) + aw[:, None] * dw[None, :]
                    + _EPS * (1.0 + aw[:, None] * aw[None, :])) / ad
                   + np.abs(P) * _EPS * (np.abs(s)[:, None] + np.abs(s)[None, :]) / ad)
    return _certified(P, E)


def _cauchy(s: np.ndarray) -> np.ndarray:
    return 1.0 / (s[:, None] + s.conj()[None, :])


def bounded_real_floor(points: np.ndarray, values: np.ndarray) -> float:
    """Smallest ``gamma`` with an analytic ``|S| <= gamma`` interpolating ``values`` at ``points``.

    ``[(gamma^2 - v_i conj v_k) / (s_i + conj s_k)] >= 0`` iff
    ``gamma^2 >= lambda_max(B, A)`` with ``A`` the Cauchy matrix (positive
    definite for distinct points) and ``B = (v v^H) o A``.

    Parameters
    ----------
    points : numpy.ndarray
        Distinct points in the open right half plane.
    values : numpy.ndarray
        Prescribed values.

    Returns
    -------
    float
        The Nevanlinna-Pick floor (0 for no points).
    """
    s = np.asarray(points, complex)
    v = np.asarray(values, complex)
    if s.size == 0:
        return 0.0
    A = _cauchy(s)
    B = A * (v[:, None] * v.conj()[None, :])
    lam = sla.eigh(0.5 * (B + B.conj().T), 0.5 * (A + A.conj().T), eigvals_only=True)
    return float(np.sqrt(max(float(lam[-1]), 0.0)))


def _roots_of_concave(a2: np.ndarray, b1: np.ndarray, c0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval where ``-a2 x^2 + 2 b1 x + c0 >= 0`` (``a2 > 0``); NaN where empty."""
    disc = b1 * b1 + a2 * c0
    size = b1 * b1 + np.abs(a2 * c0)
    empty = disc < -1e-9 * size
    root = np.sqrt(np.maximum(disc, 0.0))
    # numerically stable pair: q = b1 + sign(b1) root
    q = b1 + np.where(b1 >= 0, root, -root)
    with np.errstate(divide="ignore", invalid="ignore"):
        x1 = q / a2
        x2 = np.where(q != 0, -c0 / q, 0.0)
    lo, hi = np.minimum(x1, x2), np.maximum(x1, x2)
    lo = np.where(empty, np.nan, lo)
    hi = np.where(empty, np.nan, hi)
    return lo, hi


def _chol(M: np.ndarray) -> np.ndarray | None:
    try:
        return np.linalg.cholesky(0.5 * (M + M.conj().T))
    except np.linalg.LinAlgError:
        return None


def positive_real_interval(points: np.ndarray, values: np.ndarray, sigma: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray] | None:
    """Real values a positive-real interpolant can take at real points ``sigma > 0``.

    Augmenting the Pick matrix ``P`` with ``(sigma, x)`` adds the column
    ``v = a + x b`` (``a_k = g_k / (s_k + sigma)``, ``b_k = 1 / (s_k + sigma)``)
    and the corner ``x / sigma``; it stays semidefinite iff
    ``x / sigma - v^H P^{-1} v >= 0``, a concave quadratic in ``x``.

    Parameters
    ----------
    points, values : numpy.ndarray
        The interpolation data (conjugate-symmetric).
    sigma : numpy.ndarray
        Real evaluation points, none equal to a data point.

    Returns
    -------
    (lo, hi) or None
        Interval ends per ``sigma`` (NaN where no real value is possible);
        ``None`` when the Pick matrix is not definite.
    """
    s = np.asarray(points, complex)
    g = np.asarray(values, complex)
    L = _chol((g[:, None] + g.conj()[None, :]) / (s[:, None] + s.conj()[None, :]))
    if L is None:
        return None
    sig = np.asarray(sigma, float)
    b = 1.0 / (s[:, None] + sig[None, :])
    a = g[:, None] * b
    Ya = sla.solve_triangular(L, a, lower=True)
    Yb = sla.solve_triangular(L, b, lower=True)
    alpha = np.sum(np.abs(Yb) ** 2, axis=0)
    beta = np.real(np.sum(Ya.conj() * Yb, axis=0))
    gamma = np.sum(np.abs(Ya) ** 2, axis=0)
    # -alpha x^2 + (1/sigma - 2 beta) x - gamma >= 0
    return _roots_of_concave(alpha, 0.5 * (1.0 / sig - 2.0 * beta), -gamma)


def bounded_real_interval(points: np.ndarray, values: np.ndarray, sigma: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray] | None:
    """Real values an interpolant with ``|S| <= 1`` can take at real points ``sigma > 0``.

    Augmenting ``Lambda = [(1 - w_i conj w_k) / (s_i + conj s_k)]`` with
    ``(sigma, y)`` adds the column ``e - y f`` (``e_k = 1 / (s_k + sigma)``,
    ``f_k = w_k / (s_k + sigma)``) and the corner ``(1 - y^2) / (2 sigma)``.

    Parameters
    ----------
    points, values : numpy.ndarray
        The interpolation data (conjugate-symmetric, values of modulus < 1).
    sigma : numpy.ndarray
        Real evaluation points, none equal to a data point.

    Returns
    -------
    (lo, hi) or None
        Interval ends per ``sigma`` (NaN where empty); ``None`` when
        ``Lambda`` is not definite.
    """
    s = np.asarray(points, complex)
    w = np.asarray(values, complex)
    L = _chol((1.0 - w[:, None] * w.conj()[None, :]) / (s[:, None] + s.conj()[None, :]))
    if L is None:
        return None
    sig = np.asarray(sigma, float)
    e = 1.0 / (s[:, None] + sig[None, :])
    f = w[:, None] * e
    Ye = sla.solve_triangular(L, e, lower=True)
    Yf = sla.solve_triangular(L, f, lower=True)
    ee = np.sum(np.abs(Ye) ** 2, axis=0)
    ff = np.sum(np.abs(Yf) ** 2, axis=0)
    ef = np.real(np.sum(Ye.conj() * Yf, axis=0))
    c = 0.5 / sig
    return _roots_of_concave(c + ff, ef, c - ee)
