"""Small polynomial helpers shared by several layers (coefficients highest power first)."""

from __future__ import annotations

import numpy as np

__all__ = ["cancel_common_roots"]


def cancel_common_roots(num: np.ndarray, den: np.ndarray, rtol: float = 1e-6):
    """Cancel numerator and denominator roots that agree to ``rtol`` (relative).

    Parameters
    ----------
    num, den : array_like
        Coefficients, highest power first (exact leading zeros are dropped).
    rtol : float
        Two roots ``r, q`` cancel when ``|r - q| <= rtol max(1, |r|)``.

    Returns
    -------
    tuple of numpy.ndarray
        ``(num, den)`` with the common factors removed; the gain (ratio of
        leading coefficients) is kept.
    """
    num = np.trim_zeros(np.asarray(num, float), "f")
    den = np.trim_zeros(np.asarray(den, float), "f")
    zn, zd = list(np.roots(num)), list(np.roots(den))
    keep_n = []
    for r in zn:
        j = next((i for i, q in enumerate(zd) if abs(q - r) <= rtol * max(1.0, abs(r))), None)
        if j is None:
            keep_n.append(r)
        else:
            zd.pop(j)
    gn = num[0] * np.real(np.poly(keep_n)) if keep_n else np.array([num[0]])
    gd = den[0] * np.real(np.poly(zd)) if zd else np.array([den[0]])
    return np.atleast_1d(gn), np.atleast_1d(gd)
