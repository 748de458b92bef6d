"""The H-infinity norm of a stable SISO system (Boyd-Balakrishnan-Bruinsma-Steinbuch).

For ``G = d + C (sI - A)^{-1} B`` and a level ``gamma > |d|``, ``|G(jw)| = gamma``
exactly when ``jw`` is an eigenvalue of the bounded-real Hamiltonian ::

    H(gamma) = [[A + B d C / r,        gamma B B^T / r],
                [-gamma C^T C / r,  -(A + B d C / r)^T]],     r = gamma^2 - d^2.

The iteration of Boyd and Balakrishnan (1990) and Bruinsma and Steinbuch
(1990) raises a lower bound ``lb`` (a value ``|G(jw)|`` actually attained) to
the largest ``|G|`` at the midpoints of the frequency intervals on which
``|G| > lb (1 + 2 rtol)``, until that level has no imaginary-axis eigenvalue
or a step gains less than ``rtol``; it converges quadratically.  The peak frequency is then polished by a bounded
scalar search (the value moves by ``O(rtol^2)``).

Imaginary-axis test
-------------------
An eigenvalue ``lam`` of a Hamiltonian counts as imaginary when
``|Re lam| <= IMAG_AXIS_RTOL * max_i |lam_i|``.  The tolerance is relative to
the spectral radius, so the test is the same for a system and for its
time-rescaled copy; ``1e-8`` is about ``sqrt(eps)``, the accuracy of a
(nearly) double eigenvalue, which is what the eigenvalues at a level close to
the peak are.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

__all__ = ["IMAG_AXIS_RTOL", "NORM_RTOL", "imaginary_axis_frequencies", "has_imaginary_axis_eigenvalues",
           "bounded_real_hamiltonian", "hinf_norm", "golden_section_max", "refine_max"]


def golden_section_max(f: Callable[[float], float], lo: float, hi: float, xtol: float) -> tuple[float, float]:
    """``(x, f(x))`` maximizing ``f`` on ``[lo, hi]`` by golden-section search.

    Parameters
    ----------
    f : callable
        ``f(x) -> float``, unimodal on the bracket for the answer to be its maximum
        (otherwise a local one; the callers only keep a value that beats what they have).
    lo, hi : float
        The bracket, ``lo < hi``.
    xtol : float
        Absolute width at which the search stops (it also stops when the bracket no
        longer shrinks in floating point, and after 300 steps).

    Returns
    -------
    (float, float)
        The best point evaluated and its value.

    Notes
    -----
    synth polishes peaks already located to a few percent or better, so the
    guaranteed shrink factor ``0.618`` per evaluation is enough (about 50
    evaluations from ``+-2 %`` to ``1e-12``), and :mod:`scipy.optimize`, which
    costs more to import than an analysis takes, stays off the analysis path.
    """
    invphi = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = float(lo), float(hi)
    c, d = b - invphi * (b - a), a + invphi * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(300):
        if not b - a > xtol:
            break
        if fc >= fd:
            a_new, b_new = a, d
            d, fd = c, fc
            c = b_new - invphi * (b_new - a_new)
            if (a_new, b_new) == (a, b) or not a_new <= c <= b_new:
                break
            a, b = a_new, b_new
            fc = f(c)
        else:
            a_new, b_new = c, b
            c, fc = d, fd
            d = a_new + invphi * (b_new - a_new)
            if (a_new, b_new) == (a, b) or not a_new <= d <= b_new:
                break
            a, b = a_new, b_new
            fd = f(d)
    return (c, fc) if fc >= fd else (d, fd)


def refine_max(f: Callable[[np.ndarray], np.ndarray], lo: float, hi: float, xtol: float,
               points: int = 17) -> tuple[float, float]:
    """``(x, f(x))`` maximizing ``f`` on ``[lo, hi]`` by nested grids, ``f`` evaluated on arrays.

    Each pass evaluates ``f`` at ``points`` equispaced points of the bracket
    (one vectorized call) and keeps the two cells around the best sample, so
    the bracket shrinks by ``(points - 1) / 2`` per pass: about 14 passes (14
    calls) from a relative width of ``1e-3`` to rounding, where
    :func:`golden_section_max` needs about 57 scalar calls.  For ``f``
    unimodal on the bracket the answer is its maximum (a cell around the best
    sample always holds it); otherwise a local one, never worse than the best
    sample of the first grid.

    Parameters
    ----------
    f : callable
        ``f(x) -> values`` on an array of points.
    lo, hi : float
        The bracket, ``lo < hi``.
    xtol : float
        Absolute width at which the search stops (also when the grid no longer
        resolves the bracket in floating point, and after 200 passes).
    points : int
        Points per pass (at least 5).

    Returns
    -------
    (float, float)
        The best point evaluated and its value.
    """
    n = max(int(points), 5)
    a, b = float(lo), float(hi)
    best_x, best_f = a, -math.inf
    for _ in range(200):
        x = np.linspace(a, b, n)
        v = np.asarray(f(x), dtype=float)
        v = np.where(np.isnan(v), -math.inf, v)
        k = int(np.argmax(v))
        if v[k] > best_f:
            best_x, best_f = float(x[k]), float(v[k])
        a_new, b_new = float(x[max(k - 1, 0)]), float(x[min(k + 1, n - 1)])
        if not b_new - a_new > xtol or (a_new, b_new) == (a, b) or not np.all(x[1:] > x[:-1]):
            break
        a, b = a_new, b_new
    return best_x, best_f


IMAG_AXIS_RTOL = 1e-8
"""Relative tolerance of the imaginary-axis test (times the spectral radius)."""

NORM_RTOL = 1e-12
"""Default relative accuracy of :func:`hinf_norm`."""


def _axis_mask(eigenvalues: np.ndarray, rtol: float) -> np.ndarray:
    e = np.asarray(eigenvalues, dtype=complex).ravel()
    if e.size == 0:
        return np.zeros(0, dtype=bool)
    scale = float(np.max(np.abs(e)))
    return np.abs(e.real) <= rtol * scale


def has_imaginary_axis_eigenvalues(eigenvalues, *, rtol: float = IMAG_AXIS_RTOL) -> bool:
    """Whether a spectrum has eigenvalues on the imaginary axis (scale-relative test).

    Parameters
    ----------
    eigenvalues : array_like of complex
        A Hamiltonian's spectrum.
    rtol : float
        ``|Re lam| <= rtol * max |lam|`` counts as on the axis.

    Returns
    -------
    bool
    """
    return bool(np.any(_axis_mask(eigenvalues, rtol)))


def imaginary_axis_frequencies(eigenvalues, *, rtol: float = IMAG_AXIS_RTOL) -> np.ndarray:
    """Sorted distinct frequencies ``w >= 0`` of the imaginary-axis eigenvalues ``jw``.

    Parameters
    ----------
    eigenvalues : array_like of complex
        A Hamiltonian's spectrum (symmetric about both axes).
    rtol : float
        As in :func:`has_imaginary_axis_eigenvalues`.

    Returns
    -------
    numpy.ndarray
    """
    e = np.asarray(eigenvalues, dtype=complex).ravel()
    on = e[_axis_mask(e, rtol)]
    w = on.imag[on.imag >= 0]
    return np.unique(np.round(w, 14)) if w.size else np.zeros(0)


def bounded_real_hamiltonian(A: np.ndarray, B: np.ndarray, C: np.ndarray, d: float, gamma: float) -> np.ndarray:
    """``H(gamma)`` above: its imaginary eigenvalues ``jw`` are where ``|G(jw)| = gamma``.

    Parameters
    ----------
    A, B, C : numpy.ndarray
        Realization (``n x n``, ``n x 1``, ``1 x n``).
    d : float
        Feedthrough.
    gamma : float
        Level, ``> |d|``.

    Returns
    -------
    numpy.ndarray
        ``2n x 2n``.
    """
    r = gamma * gamma - d * d
    Ad = A + B @ C * (d / r)
    return np.block([[Ad, (gamma / r) * (B @ B.T)], [-(gamma / r) * (C.T @ C), -Ad.T]])


def hinf_norm(A: np.ndarray, B: np.ndarray, C: np.ndarray, d: float, *, rtol: float = NORM_RTOL,
              magnitude: Callable[[np.ndarray], np.ndarray] | None = None) -> tuple[float, float]:
    """``(||G||_inf, peak frequency)`` of a stable SISO ``G = d + C (sI - A)^{-1} B``.

    Parameters
    ----------
    A : numpy.ndarray
        ``n x n``, Hurwitz (not checked; the caller has established stability).
    B : numpy.ndarray
        ``n x 1`` (or a length-``n`` vector).
    C : numpy.ndarray
        ``1 x n`` (or a length-``n`` vector).
    d : float
        Feedthrough ``G(inf)``.
    rtol : float
        Relative accuracy of the returned norm (a lower bound within
        ``2 rtol`` of the supremum).
    magnitude : callable, optional
        ``magnitude(w) -> |G(jw)|`` on an array of frequencies, if the caller
        has a more accurate evaluation than the realization (e.g. a factored
        form); default: solves with the realization.

    Returns
    -------
    (float, float)
        The norm, a value ``|G(jw)|`` actually attained (or ``|d|``), and its
        frequency (``inf`` when the supremum is the high-frequency limit).
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    d = float(d)
    if n == 0:
        return abs(d), math.inf
    B = np.asarray(B, dtype=float).reshape(n, 1)
    C = np.asarray(C, dtype=float).reshape(1, n)

    if magnitude is None:
        eye = np.eye(n)

        def magnitude(w):
            w = np.atleast_1d(np.asarray(w, dtype=float))
            return np.array([abs(d + (C @ np.linalg.solve(1j * x * eye - A, B))[0, 0]) for x in w])

    def mag(w) -> np.ndarray:
        return np.atleast_1d(np.asarray(magnitude(np.atleast_1d(np.asarray(w, dtype=float))), dtype=float))

    poles = np.linalg.eigvals(A)
    cand = np.unique(np.concatenate([[0.0], np.abs(poles), np.abs(poles.imag[poles.imag != 0])]))
    vals = mag(cand)
    i = int(np.argmax(vals))
    lb, w_best = float(vals[i]), float(cand[i])
    if abs(d) >= lb:
        lb, w_best = abs(d), math.inf
    if lb == 0.0:
        return 0.0, math.inf  # G vanishes at every candidate and at infinity: the zero function
    for _ in range(60):
        gamma = (1.0 + 2.0 * rtol) * lb
        ws = imaginary_axis_frequencies(np.linalg.eigvals(bounded_real_hamiltonian(A, B, C, d, gamma)))
        if ws.size == 0:
            break
        mids = np.concatenate([[0.5 * ws[0]] if ws.size == 1 else [], 0.5 * (ws[:-1] + ws[1:]), ws])
        v = mag(mids)
        j = int(np.argmax(v))
        if v[j] <= lb * (1.0 + rtol):
            break  # the next step would gain less than rtol
        lb, w_best = float(v[j]), float(mids[j])
    if math.isfinite(w_best) and w_best > 0:
        x, fx = refine_max(mag, w_best * 0.98, w_best * 1.02, 1e-12 * w_best)
        if fx > lb:
            lb, w_best = float(fx), float(x)
    return lb, w_best
