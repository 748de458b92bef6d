"""Reduced optimal controllers as multistart seeds for the design engine."""

from __future__ import annotations

from typing import Iterable

import control

from ..plants import DEFAULT_P1, DEFAULT_P2
from .methods import DEFAULT_METHOD
from .table import reduce_optimal

__all__ = ["seeds_for_design"]


def seeds_for_design(z: float = 1.281, orders: Iterable[int] = (1, 2, 3, 4, 5), *, p1: float = DEFAULT_P1,
                     p2: float = DEFAULT_P2, ko: float = 1.0, method: str = DEFAULT_METHOD,
                     stable_only: bool = True, **options) -> list[control.TransferFunction]:
    """Reduced optimal controllers as multistart seeds for the design engine.

    Parameters
    ----------
    z : float
        The plant's right-half-plane zero.
    orders : iterable of int
        Controller orders wanted; each seed has exactly its order or lower
        (a fit may return fewer states only if the method cannot give more).
    p1, p2 : float
        The plant's unstable poles.
    ko : float
        Plant gain (the controllers are for it).
    method : str
        Reduction method (default ``"fit"``).
    stable_only : bool
        Keep only controllers that are stable and stabilize the loop at zero
        delay (a seed with delay margin > 0).  For each order the gain-tuned
        controller (:func:`tune_gain`, ``||S|| <= s_max``) is returned when its
        delay margin beats the raw reduction's.
    **options
        Passed to :func:`reduce_optimal` (``h``, ``tau``, ``band``, ...).

    Returns
    -------
    list of control.TransferFunction
        In the order of ``orders`` (skipped ones left out).

    Examples
    --------
    >>> seeds = seeds_for_design(1.281, orders=[3])      # doctest: +SKIP
    >>> seeds[0].den[0][0].size - 1
    3
    """
    res = reduce_optimal(z, list(orders), method, p1=p1, p2=p2, ko=ko, **options)
    out = []
    for e in res.entries:
        if e.controller is None:
            continue
        # the gain-tuned controller when it has the larger delay margin (the raw reductions of the
        # optimal controller are typically unstable at small delays)
        pick = e.tuned if (e.tuned is not None and e.tuned.delay_margin > e.delay_margin) else e
        if stable_only and not (pick.stable and pick.stable_at_zero and pick.delay_margin > 0):
            continue
        out.append(pick.controller)
    return out
