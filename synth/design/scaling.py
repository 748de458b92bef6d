"""Normalized frequency for the design engine, with degrees kept structurally.

The engine designs for ``P~(sigma) = P(w0 sigma)`` (``sigma = s / w0``, ``w0``
the plant's characteristic frequency), so its grids, bounds and tolerances do
not depend on the plant's time unit, and maps the controller back by
``C(s) = C~(s / w0)``; delays scale by ``1 / w0``.

Every polynomial here keeps the degree it was built with: a coefficient is
never dropped for being small relative to the others (a controller with a pole
at ``1e5 w0`` has a leading denominator coefficient ``1e-15`` of its constant
term when written with unit DC gain, and it is still of full degree).  Only
exactly zero leading numerator coefficients are removed.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..lti import Rational, product_factors

__all__ = ["structural_rational", "time_scaled", "loop_of", "coefficient_lists"]


def structural_rational(num, den) -> Rational:
    """A :class:`~synth.lti.Rational` with the degrees given by the arrays (monic denominator).

    Parameters
    ----------
    num, den : array_like
        Coefficients, highest power first; ``den[0]`` must be nonzero.  Exact
        leading zeros of ``num`` are dropped, nothing else.

    Returns
    -------
    Rational
    """
    num = np.atleast_1d(np.asarray(num, float)).ravel()
    den = np.atleast_1d(np.asarray(den, float)).ravel()
    den = np.trim_zeros(den, "f")
    num = np.trim_zeros(num, "f")
    if num.size == 0:
        num = np.zeros(1)
    lead = den[0]
    return Rational(num / lead, den / lead)


def time_scaled(G: Rational, w: float) -> Rational:
    """``G(w sigma)`` as a rational function of ``sigma`` (coefficient ``k`` times ``w^k``).

    Parameters
    ----------
    G : Rational
        A validated system.
    w : float
        Positive frequency factor (``w0`` to normalize, ``1 / w0`` to map back).

    Returns
    -------
    Rational
    """
    def scale(c):
        n = len(c) - 1
        return np.asarray(c, float) * float(w) ** np.arange(n, -1, -1)

    return structural_rational(scale(G.num), scale(G.den))


def loop_of(P: Rational, C: Rational) -> Rational:
    """``P C`` by polynomial products, of degree ``deg P + deg C`` (no trimming).

    Parameters
    ----------
    P, C : Rational
        Plant and controller.

    Returns
    -------
    Rational
    """
    L = structural_rational(np.polymul(P.num, C.num), np.polymul(P.den, C.den))
    # the exact decisions of the analyses read the factors, not the rounded products
    return replace(L, factors=product_factors((P, C)))


def coefficient_lists(G) -> dict:
    """``{"num": [...], "den": [...]}`` of a SISO transfer function or Rational, as stored (no trimming).

    Parameters
    ----------
    G : control.TransferFunction or Rational
        The system.

    Returns
    -------
    dict
    """
    if isinstance(G, Rational):
        num, den = G.num, G.den
    else:
        num, den = G.num[0][0], G.den[0][0]
    return {"num": [float(c) for c in np.ravel(num)], "den": [float(c) for c in np.ravel(den)]}
