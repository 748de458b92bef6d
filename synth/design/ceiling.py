"""The certified delay-margin ceiling a design is measured against, memoized per (plant, bound).

:func:`synth.limits.delay_margin_ceiling` takes 0.05 s without a bound and 0.4 to 0.8 s of CPU
under ``||S|| <= M`` (the joint test; measured under load); a Pareto sweep and
the report ask for the same (plant, bound) many times, so the values are cached
per process, keyed by the plant's coefficients and the bound.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..errors import SynthError
from ..limits import CeilingResult, delay_margin_ceiling
from ..lti import Rational, SystemLike, as_rational

__all__ = ["design_ceiling", "ceiling_ratio"]


@functools.lru_cache(maxsize=256)
def _cached(num: tuple, den: tuple, bound: float | None) -> CeilingResult | None:
    try:
        return delay_margin_ceiling(Rational(np.array(num), np.array(den)), max_sensitivity=bound)
    except SynthError:
        # a plant outside the ceiling's hypotheses (repeated right-half-plane poles or zeros,
        # an unstable cancellation): the design goes on without a yardstick
        return None


def design_ceiling(plant: SystemLike, max_sensitivity: float | None = None) -> CeilingResult | None:
    """The delay-margin ceiling of ``plant`` under ``||S||_inf <= max_sensitivity`` (memoized).

    Parameters
    ----------
    plant : SystemLike
        The plant of the design.
    max_sensitivity : float, optional
        The design's bound on ``||S||_inf`` (``None``: unbounded).

    Returns
    -------
    CeilingResult or None
        ``None`` when the plant is outside the hypotheses of
        :func:`synth.limits.delay_margin_ceiling` (repeated right-half-plane
        poles or zeros, an unstable pole-zero cancellation).
    """
    P = as_rational(plant, "plant")
    bound = None if max_sensitivity is None else float(max_sensitivity)
    return _cached(tuple(float(c) for c in P.num), tuple(float(c) for c in P.den), bound)


def ceiling_ratio(margin: float, ceiling: CeilingResult | None) -> float:
    """``margin / ceiling`` (NaN without a ceiling or for an infeasible bound; 0 for an infinite ceiling).

    Parameters
    ----------
    margin : float
        A verified delay margin (s).
    ceiling : CeilingResult or None
        The ceiling of the same plant and bound.

    Returns
    -------
    float
    """
    if ceiling is None:
        return math.nan
    return ceiling.fraction(margin)
