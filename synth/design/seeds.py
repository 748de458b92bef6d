"""Seed controllers of the multistart: the paper's controllers and reduced optimal ones.

Both are defined for the paper's plant family ``ko (s^2 - z^2) / ((s^2 -
p1^2)(s^2 - p2^2))`` and are *time-scale covariant*: for the plant ``P(s /
alpha)`` (poles and zeros times ``alpha``) they are the seeds of ``P`` with
``s`` replaced by ``s / alpha``, so a time-scaled plant starts from the
time-scaled seeds.  The scale is read off the plant as ``t = sqrt(p1 p2 /
(2.24 x 6.101))`` (the paper's poles).

:func:`continuation_seeds` works for any plant: a lower-order controller times
cancelling pole/zero pairs placed relative to the loop's critical crossover
(order continuation, :mod:`synth.design.continuation`); it is covariant too.
"""

from __future__ import annotations

import functools
import math

import control
import numpy as np

from ..errors import InvalidSystemError, SynthError
from ..analysis import delay_margin
from ..lti import Rational, SystemLike, as_rational
from ..strong import DEFAULT_P1, DEFAULT_P2
from .scaling import loop_of, structural_rational, time_scaled

__all__ = ["CONTINUATION_PLACEMENTS", "continuation_seeds", "higher_order_reduction_seeds", "paper_family",
           "paper_seeds", "reduction_seeds"]

CONTINUATION_PLACEMENTS = (0.1, 0.3, 1.0, 3.0, 10.0)
"""Where :func:`continuation_seeds` puts the cancelling pole/zero pair: factors of the frequency of
the loop's critical crossover (the one whose delay is the margin), from inside the bandwidth to
above it."""


def paper_family(plant: SystemLike) -> tuple[float, float, float, float] | None:
    """``(z, p1, p2, ko)`` if the plant is ``ko (s^2 - z^2) / ((s^2 - p1^2)(s^2 - p2^2))``, else ``None``.

    The odd coefficients must vanish relative to the scale of the polynomial
    (``|n1| <= 1e-9 z``, ``|d1| <= 1e-9 w``, ``|d3| <= 1e-9 w^3`` with ``w =
    d4^(1/4)``), so the test does not depend on the time unit.

    Parameters
    ----------
    plant : SystemLike
        The plant.

    Returns
    -------
    tuple of float or None
    """
    r = as_rational(plant, "plant")
    if len(r.num) != 3 or len(r.den) != 5:
        return None
    ko = float(r.num[0])
    if ko == 0:
        return None
    n, d = r.num / ko, r.den
    if n[2] >= 0 or d[4] <= 0:
        return None
    z = math.sqrt(-n[2])
    w = d[4] ** 0.25
    if abs(n[1]) > 1e-9 * z or abs(d[1]) > 1e-9 * w or abs(d[3]) > 1e-9 * w ** 3:
        return None
    roots = np.roots([1.0, d[2], d[4]])
    if np.any(np.abs(roots.imag) > 1e-9 * np.abs(roots)) or np.any(roots.real <= 0):
        return None
    p1, p2 = sorted(np.sqrt(roots.real))
    return z, float(p1), float(p2), ko


def _time_scale(p1: float, p2: float) -> float:
    return math.sqrt(p1 * p2 / (DEFAULT_P1 * DEFAULT_P2))


def paper_seeds(plant: SystemLike) -> list[tuple[str, control.TransferFunction]]:
    """The paper's controllers for an acrobot-type plant: ``C3``, ``1.09 C3`` and ``Co1`` (empty otherwise).

    Parameters
    ----------
    plant : SystemLike
        The plant.

    Returns
    -------
    list of (str, control.TransferFunction)
        Named seeds; for a time-scaled plant the time-scaled controllers.
    """
    fam = paper_family(plant)
    if fam is None:
        return []
    z, p1, p2, ko = fam
    t = _time_scale(p1, p2)
    s = control.tf("s")
    eps = 1e-3 / t
    C3 = 0.6258 * (s + 14.6 * t) * (s + p1) * (s + p2) / (ko * (s + z) * (eps * s + 1) ** 2)
    Co1 = (-0.81728 * (s - 10.73 * t) * (s + p1) * (s + p2)
           / (ko * (s + z) * (1e-6 * (s / (2.378 * t)) ** 2 + 1e-3 * (s / (2.805 * t)) + 1)))
    return [("paper C3", C3), ("paper 1.09 C3", 1.09 * C3), ("paper Co1", Co1)]


@functools.lru_cache(maxsize=32)
def _paper_scale_reductions(z: float, p1: float, p2: float, ko: float, orders: tuple) -> tuple:
    """:func:`synth.reduce.seeds_for_design`, memoized per process (a Pareto sweep asks for the
    same seeds at every bound; the reductions take seconds)."""
    from ..reduce import seeds_for_design

    return tuple(seeds_for_design(z, orders=list(orders), p1=p1, p2=p2, ko=ko))


def reduction_seeds(plant: SystemLike, order: int) -> tuple[list[tuple[str, Rational]], list[str]]:
    """Reduced optimal controllers (:func:`synth.reduce.seeds_for_design`) of orders ``order`` and ``order - 1``.

    Computed for the plant brought to the paper's time scale and mapped back,
    so they are time-scale covariant.  A plant outside the family gives no
    seeds; a failing reduction gives no seeds and a note.

    Parameters
    ----------
    plant : SystemLike
        The plant.
    order : int
        The controller order of the design.

    Returns
    -------
    (seeds, notes)
        Named seeds, and one line per reduction that failed (why).
    """
    fam = paper_family(plant)
    if fam is None:
        return [], []
    z, p1, p2, ko = fam
    t = _time_scale(p1, p2)
    orders = tuple(k for k in (order, order - 1) if k >= 1)
    try:
        seeds = _paper_scale_reductions(z / t, p1 / t, p2 / t, ko / t ** 2, orders)
    except (SynthError, np.linalg.LinAlgError, RuntimeError, FloatingPointError) as exc:
        return [], [f"reduction seeds of orders {list(orders)}: {type(exc).__name__}: {exc}"]
    out = []
    for C in seeds:
        # C_t(s) = C(s / t): the seed of the paper-scaled plant, time-scaled back (degrees as built)
        Ct = time_scaled(structural_rational(C.num[0][0], C.den[0][0]), 1.0 / t)
        out.append((f"reduction order {len(Ct.den) - 1}", Ct))
    return out, []


@functools.lru_cache(maxsize=16)
def _paper_scale_high_reductions(z: float, p1: float, p2: float, ko: float, orders: tuple,
                                 h: float | None) -> tuple:
    """Fitted reductions of the optimal controller of ``orders`` (raw fits, no gain tuning), memoized."""
    from ..reduce import reduce_optimal

    res = reduce_optimal(z, list(orders), "fit", p1=p1, p2=p2, ko=ko, tune=False, h=h)
    return tuple(e.controller for e in res.entries if e.controller is not None)


def higher_order_reduction_seeds(plant: SystemLike, order: int, from_orders=(7, 9, 11, 13),
                                 gains=(1.0, 1.2, 1.5), h: float | None = None
                                 ) -> tuple[list[tuple[str, Rational]], list[str]]:
    """Seeds of order ``order`` from higher-order reductions of the optimal controller.

    Each fitted reduction of an order in ``from_orders`` above ``order``
    (:func:`synth.reduce.reduce_optimal`, method ``"fit"``: stable by
    construction) is balanced-truncated down to ``order`` states
    (:func:`synth.reduce.balred.balanced_truncation`) and scaled by each of
    ``gains`` (the raw reductions are often unstable at small delays; a
    larger gain often stabilizes them).  The design engine keeps only the
    seeds that stabilize the loop at zero delay.  Computed at the paper's
    time scale and mapped back (time-scale covariant); a plant outside the
    paper's family gives no seeds.  Slow (seconds per reduction order),
    hence not among the default seeds: pass them as ``extra_seeds``.

    Parameters
    ----------
    plant : SystemLike
        The plant.
    order : int
        The controller order of the design.
    from_orders : sequence of int
        Orders of the reductions that are truncated (those ``<= order`` are skipped).
    gains : sequence of float
        Gain factors applied to each truncated controller.
    h : float, optional
        Design delay of the optimal controller (s, for the plant as given;
        default that of :func:`synth.reduce.reduce_optimal`, just below
        ``h_max``).  The optimal controller for a delay near ``h_max`` is
        usually unstable in closed loop at zero delay; a smaller ``h``
        (e.g. a third of ``h_max``) gives seeds that stabilize at zero delay.

    Returns
    -------
    (seeds, notes)
        Named seeds (``"reduction order k -> n x g"``) and one line per failure.
    """
    from ..reduce.balred import balanced_truncation

    fam = paper_family(plant)
    if fam is None:
        return [], []
    z, p1, p2, ko = fam
    t = _time_scale(p1, p2)
    orders = tuple(k for k in from_orders if k > order)
    if not orders:
        return [], []
    try:
        highs = _paper_scale_high_reductions(z / t, p1 / t, p2 / t, ko / t ** 2, orders,
                                             None if h is None else float(h) * t)
    except (SynthError, np.linalg.LinAlgError, RuntimeError, FloatingPointError) as exc:
        return [], [f"higher-order reductions {list(orders)}: {type(exc).__name__}: {exc}"]
    out, notes = [], []
    for C in highs:
        k = len(C.den[0][0]) - 1
        try:
            red = control.ss2tf(balanced_truncation(control.tf2ss(C), order))
        except (SynthError, np.linalg.LinAlgError, ValueError, RuntimeError) as exc:
            notes.append(f"truncation of the order-{k} reduction to {order}: {type(exc).__name__}: {exc}")
            continue
        base = time_scaled(structural_rational(np.real(red.num[0][0]), np.real(red.den[0][0])), 1.0 / t)
        for g in gains:
            tag = "" if h is None else f", h = {h:g}"
            out.append((f"reduction order {k} -> {order} x {g:g}{tag}", Rational(base.num * g, base.den)))
    return out, notes


def continuation_seeds(plant: SystemLike, controller: SystemLike, order: int,
                       placements=CONTINUATION_PLACEMENTS) -> list[tuple[str, Rational]]:
    """Seeds of order ``order`` that *are* ``controller``: it times cancelling pole/zero pairs.

    Order continuation: a design of order ``n`` seeded by the verified optimum
    of order ``n - 1`` augmented by a real pole and a real zero at the same
    frequency ``w``, ``C (s / w + 1) / (s / w + 1)``, starts exactly where the
    lower order ended (same exact margin), so the design of order ``n`` is never
    worse, and the new pair gives the optimizer a lead or a lag to open
    wherever ``w`` is.  One seed per placement: ``w = f w_c`` for each ``f``
    in ``placements``, ``w_c`` the frequency of the loop's critical crossover
    (the one whose delay is the margin; the largest gain crossover when the
    margin is infinite).  When ``order`` exceeds the controller's order by
    more than one, the extra pairs sit at ``10 f w_c``, ``100 f w_c`` and so on.
    ``w_c`` is a property of the loop, so the seeds are time-scale covariant.

    Parameters
    ----------
    plant : SystemLike
        The plant.
    controller : SystemLike
        A stable controller of order below ``order`` that stabilizes the loop at zero delay.
    order : int
        The order of the seeds.
    placements : sequence of float
        Positive factors of ``w_c``.

    Returns
    -------
    list of (str, Rational)
        ``("continuation x f", C)`` per placement; empty when ``controller``
        has order ``order`` or more, or no gain crossover.

    Raises
    ------
    InvalidSystemError
        For a placement that is not a positive finite number.
    """
    P = as_rational(plant, "plant")
    C = as_rational(controller, "controller")
    C = structural_rational(C.num, C.den)
    extra = int(order) - (len(C.den) - 1)
    if extra < 1:
        return []
    dm = delay_margin(loop_of(P, C))
    if dm.critical_frequency is not None:
        wc = float(dm.critical_frequency)
    elif dm.crossings:
        wc = max(c.frequency for c in dm.crossings)
    else:
        return []
    out = []
    for f in placements:
        if not (f > 0 and math.isfinite(f)):
            raise InvalidSystemError(f"continuation placements must be positive, got {f!r}")
        num, den = C.num, C.den
        for j in range(extra):
            w = f * wc * 10.0 ** j
            num = np.polymul(num, [1.0 / w, 1.0])
            den = np.polymul(den, [1.0 / w, 1.0])
        out.append((f"continuation x {f:g}", structural_rational(num, den)))
    return out
