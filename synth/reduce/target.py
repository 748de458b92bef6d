"""The target of every reduction: the exact optimal controller with a roll-off, on a frequency band."""

from __future__ import annotations

import math

import numpy as np

from ..errors import SynthError
from ..optimal import OptimalQ
from ..strong import DEFAULT_EPS

__all__ = ["DEFAULT_BAND", "target_response", "band_grid"]

DEFAULT_BAND = (1e-2, 20.0)
"""Band (rad/s) of the fit and of the reported fit error."""


def target_response(opt: OptimalQ, w, tau: float | None = DEFAULT_EPS) -> np.ndarray:
    """``C_target(jw) = C_opt(jw) / (tau jw + 1)^2`` (exact, delay terms included).

    Parameters
    ----------
    opt : OptimalQ
        The exact optimal Q / controller.
    w : array_like of float
        Frequencies (rad/s).
    tau : float or None
        Roll-off time constant (``None``: no roll-off, improper).

    Returns
    -------
    numpy.ndarray of complex
    """
    w = np.asarray(w, dtype=float)
    return opt.C(1j * w, tau=tau)


def band_grid(band: tuple[float, float], points: int = 400) -> np.ndarray:
    """Log-spaced frequencies over ``band``.

    Parameters
    ----------
    band : (float, float)
        ``(w_lo, w_hi)`` with ``0 < w_lo < w_hi`` (rad/s).
    points : int
        Number of frequencies.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    SynthError
        For a band that is not ``0 < w_lo < w_hi < inf``.
    """
    lo, hi = band
    if not (0 < lo < hi and math.isfinite(hi)):
        raise SynthError(f"the fit band needs 0 < w_lo < w_hi, got {band}")
    return np.logspace(math.log10(lo), math.log10(hi), points)
