"""Proof of a pointwise failure (Lemma 5 of :mod:`synth.limits.ceiling`) by certified Pick tests.

At a real point ``sigma > 0`` every interpolation problem of the ceiling (the
positive-real problems of ``G W``, the bounded-real problems of ``S / M`` and of
``V / K``) confines the real value ``t = T(sigma)`` to an interval: the values for
which the Pick matrix augmented with ``(sigma, value(t))`` stays semidefinite, a
convex set (the Schur complement is a concave function of the value, and each
value is a monotone function of ``t``).  The pointwise test declares ``h`` out of
reach when the intervals do not meet, from intervals computed by Cholesky solves
in floating point.  That computation has no proven error bound; this module turns
its answer into a proof or drops it.

**Certificate.**  In one dimension, intervals without a common point contain two
disjoint ones (the largest lower end lies above the smallest upper end), say
``I_a`` above ``I_b``.  Take ``t0`` in the gap, ``t_a`` inside ``I_a`` and ``t_b``
inside ``I_b``.  If the augmented Pick test of ``a`` is *proven to fail* at ``t0``
and *proven to pass* (positive definite beyond its rounding bound) at ``t_a``,
then the exact ``I_a`` contains ``t_a > t0`` but not ``t0``, so, being an
interval, lies above ``t0``; the same for ``b`` below ``t0``; so no value of
``T(sigma)`` meets both, for the data as given.  Four certified eigenvalue tests
of :mod:`synth.limits.pick` (each with Weyl's bound on the rounding of its
entries, the value's own error included), no tolerance on a gap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .pick import PickTest, bounded_real_pick, positive_real_pick

__all__ = ["IntervalSource", "ProvenGap", "control_sensitivity_source", "positive_real_source", "proven_gap",
           "sensitivity_source"]

_EPS = np.finfo(float).eps
_UNDECIDED = PickTest(min_eigenvalue=0.0, tolerance=math.inf, fails=False)
_IMPOSSIBLE = PickTest(min_eigenvalue=-math.inf, tolerance=0.0, fails=True)


@dataclass(frozen=True)
class IntervalSource:
    """One interpolation problem's interval of ``T(sigma)`` and its augmented test.

    Attributes
    ----------
    name : str
        Which problem (for messages).
    lo, hi : float
        The interval of ``T(sigma)`` as computed (floating point, unproven).
    test : callable
        ``test(t)``: the certified Pick test of the problem augmented with the
        value that ``T(sigma) = t`` implies.
    """

    name: str
    lo: float
    hi: float
    test: Callable[[float], PickTest]


@dataclass(frozen=True)
class ProvenGap:
    """A proven gap between two intervals of ``T(sigma)``.

    Attributes
    ----------
    above, below : str
        The sources whose exact intervals lie above and below ``t0``.
    t0 : float
        A value neither admits (both tests proven to fail).
    t_above, t_below : float
        Values each admits (tests proven positive definite).
    """

    above: str
    below: str
    t0: float
    t_above: float
    t_below: float


def _passes(t: PickTest) -> bool:
    """Positive definite beyond the rounding bound: the exact matrix is definite."""
    return (not t.fails) and t.min_eigenvalue > t.tolerance


def positive_real_source(name: str, points: np.ndarray, values: np.ndarray, errors: np.ndarray,
                         sigma: float, sigma_weight: float, two_over_h: float, lo: float, hi: float
                         ) -> IntervalSource:
    """The positive-real problem of ``G W`` (values ``G(s_k) W(s_k)`` with their error bounds).

    ``T(sigma) = t`` means ``G(sigma) = sqrt(2/h - sigma (2 t - 1))`` (``G >= 0`` on
    the positive axis), so the augmented value is that root times ``W(sigma)``
    (``sigma_weight``); a negative radicand beyond its rounding admits no ``G``.

    Parameters
    ----------
    name : str
        The problem's name.
    points : numpy.ndarray
        The interpolation points (poles and zeros).
    values, errors : numpy.ndarray
        ``G(s_k) W(s_k)`` and their absolute error bounds.
    sigma : float
        The real point.
    sigma_weight : float
        ``W(sigma)``.
    two_over_h : float
        ``2 / h``.
    lo, hi : float
        The computed interval of ``T(sigma)``.

    Returns
    -------
    IntervalSource
    """
    s = np.append(np.asarray(points, complex), sigma)

    def test(t: float) -> PickTest:
        a, b = two_over_h, sigma * (2.0 * t - 1.0)
        arg = a - b
        arg_err = 2.0 * _EPS * (abs(a) + 2.0 * abs(b))
        if arg < -arg_err:
            return _IMPOSSIBLE
        if arg <= arg_err:
            return _UNDECIDED
        g0 = math.sqrt(arg)
        # |sqrt(x + e) - sqrt(x)| <= min(|e| / (2 sqrt x), sqrt|e|), then the root's and the weight's rounding
        g_err = min(arg_err / (2.0 * g0), math.sqrt(arg_err)) + _EPS * g0
        x0 = g0 * sigma_weight
        x_err = g_err * abs(sigma_weight) + 8.0 * _EPS * abs(x0)
        return positive_real_pick(s, np.append(values, x0), np.append(errors, x_err))

    return IntervalSource(name, lo, hi, test)


def sensitivity_source(points: np.ndarray, n_poles: int, M: float, sigma: float, lo: float, hi: float
                       ) -> IntervalSource:
    """The bounded-real problem of ``S / M`` (``0`` at the poles, ``1 / M`` at the zeros).

    ``T(sigma) = t`` means ``(S / M)(sigma) = (1 - t) / M``.

    Parameters
    ----------
    points : numpy.ndarray
        The poles, then the zeros.
    n_poles : int
        How many of ``points`` are poles.
    M : float
        The bound on ``||S||``.
    sigma : float
        The real point.
    lo, hi : float
        The computed interval of ``T(sigma)``.

    Returns
    -------
    IntervalSource
    """
    s = np.append(np.asarray(points, complex), sigma)
    n_zeros = len(points) - n_poles
    vals = np.concatenate([np.zeros(n_poles), np.full(n_zeros, 1.0 / M)])
    errs = np.concatenate([np.zeros(n_poles), np.full(n_zeros, _EPS / M)])

    def test(t: float) -> PickTest:
        y = (1.0 - t) / M
        y_err = 4.0 * _EPS * (1.0 + abs(t)) / M
        return bounded_real_pick(s, np.append(vals, y), np.append(errs, y_err))

    return IntervalSource("sensitivity bound", lo, hi, test)


def control_sensitivity_source(poles: np.ndarray, pole_values: np.ndarray, pole_errors: np.ndarray,
                               pb: float, pb_error: float, K: float, sigma: float, lo: float, hi: float
                               ) -> IntervalSource:
    """The bounded-real problem of ``V / K`` (``V(p_i) = 1 / (P B)(p_i)``, with their error bounds).

    ``T(sigma) = t`` means ``(V / K)(sigma) = t / ((P B)(sigma) K)``; the proven
    error of ``(P B)(sigma)`` (``pb_error``) enters the augmented value's bound.

    Parameters
    ----------
    poles : numpy.ndarray
        The unstable poles.
    pole_values, pole_errors : numpy.ndarray
        ``V(p_i)`` and their absolute error bounds.
    pb, pb_error : float
        ``(P B)(sigma)`` and its absolute error bound.
    K : float
        The bound on ``||KS||``.
    sigma : float
        The real point.
    lo, hi : float
        The computed interval of ``T(sigma)``.

    Returns
    -------
    IntervalSource
    """
    s = np.append(np.asarray(poles, complex), sigma)
    vals = np.asarray(pole_values, complex) / K
    errs = np.asarray(pole_errors, float) / K + _EPS * np.abs(vals)
    rel = pb_error / abs(pb) if pb != 0.0 else math.inf

    def test(t: float) -> PickTest:
        if not rel < 0.5:
            return _UNDECIDED
        v0 = t / (pb * K)
        # 1 / (x (1 + d)) = (1 / x)(1 - d / (1 + d)): relative rel / (1 - rel), plus two roundings
        v_err = abs(v0) * (rel / (1.0 - rel) + 4.0 * _EPS)
        return bounded_real_pick(s, np.append(vals, v0), np.append(errs, v_err))

    return IntervalSource("control-sensitivity bound", lo, hi, test)


def proven_gap(sources: list[IntervalSource]) -> ProvenGap | None:
    """The two sources whose intervals are proven disjoint, or ``None``.

    The pair with the largest lower end (``a``) and the smallest upper end
    (``b``) is tested: ``t0`` halfway between them, ``t_a``, ``t_b`` the midpoints
    of their intervals.  Proven only if ``a`` fails at ``t0`` and passes at
    ``t_a``, and ``b`` likewise at ``t0`` and ``t_b``, each certified (module
    docstring); ``None`` whenever any of the four is undecided.

    Parameters
    ----------
    sources : list of IntervalSource
        The problems at one ``sigma`` (intervals with a NaN end are ignored).

    Returns
    -------
    ProvenGap or None
    """
    usable = [x for x in sources if math.isfinite(x.lo) and math.isfinite(x.hi) and x.lo <= x.hi]
    if len(usable) < 2:
        return None
    a = max(usable, key=lambda x: x.lo)
    b = min(usable, key=lambda x: x.hi)
    if a is b or not a.lo > b.hi:
        return None
    t0 = 0.5 * (a.lo + b.hi)
    t_a, t_b = 0.5 * (a.lo + a.hi), 0.5 * (b.lo + b.hi)
    if not (b.hi < t0 < a.lo and t_a > t0 and t_b < t0):
        return None
    proven = a.test(t0).fails and b.test(t0).fails and _passes(a.test(t_a)) and _passes(b.test(t_b))
    return ProvenGap(a.name, b.name, t0, t_a, t_b) if proven else None
