"""Exact delay analysis of a feedback loop ``1 + L(s) e^{-hs}``.

For a rational loop ``L = num/den`` with ``|L(inf)| < 1`` the characteristic
function is ``den(s) + num(s) e^{-hs}``.  Roots cross the imaginary axis only
at the gain-crossover frequencies ``w_i`` (``|L(j w_i)| = 1``), at the delays

    h_ik = (mod(angle L(j w_i) + pi, 2 pi) + 2 pi k) / w_i,   k = 0, 1, ...

and a conjugate pair crosses to the right when ``|L|`` decreases through 1 at
``w_i`` (``F'(w_i) > 0`` with ``F = |den|^2 - |num|^2``), to the left when it
increases (Cooke and van den Driessche 1986; Walton and Marshall 1987).
Counting from the unstable closed-loop poles at ``h = 0`` gives every interval
of delays on which the loop is stable; the delay margin is the end of the
first interval when the loop is stable at zero delay, and ``0`` otherwise.

Crossover frequencies come from the imaginary-axis eigenvalues of a
Hamiltonian matrix and are refined to machine precision, so nothing here is
read off a frequency grid.  The peak sensitivity ``||S||_inf`` at zero delay is
computed by the quadratically convergent Hamiltonian method of Boyd,
Balakrishnan, Bruinsma and Steinbuch (:func:`synth.core.norms.hinf_norm`); with a delay, ``S_h`` is irrational and
its peak is found by a frequency search with local refinement, after the exact
stability test has established that ``S_h`` is stable at all.

Every solver works in normalized frequency (the loop's characteristic frequency
``sqrt(w_low w_high)``), so no test or tolerance depends on the time unit.
:func:`margins` gives the classical figures (allmargin's vocabulary) beside the
exact delay margin, :func:`loop_norms` the closed-loop and controller norms.

References
----------
K. L. Cooke and P. van den Driessche, "On zeroes of some transcendental
equations", Funkcialaj Ekvacioj 29 (1986).
N. A. Bruinsma and M. Steinbuch, "A fast algorithm to compute the H-infinity
norm of a transfer function matrix", Systems & Control Letters 14 (1990).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Collection

import numpy as np

from .checks import nonnegative
from .core.display import Display
from .core.norms import hinf_norm, refine_max
from .core.realization import companion
from .errors import InvalidSystemError, SolverError
from .loop import Loop, as_loop, series_loop
from .lti import SystemLike, as_rational, zpk_realization

__all__ = [
    "Crossing",
    "DelayMarginResult",
    "DelayInterval",
    "StabilityIntervals",
    "PeakSensitivity",
    "delay_margin",
    "stability_intervals",
    "is_stable_with_delay",
    "peak_sensitivity",
    "closed_loop_poles",
    "encirclements",
    "LoopMargins",
    "LoopNorms",
    "margins",
    "loop_norms",
    "hinf_norm_stable",
    "MAX_CROSSING_EVENTS",
    "GAIN_MARGIN_FLOOR",
]

def _optimize():
    """:mod:`scipy.optimize`, imported on first use (it costs more to import than most analyses)."""
    import scipy.optimize

    return scipy.optimize


TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Crossing(Display):
    """A gain crossover of the loop, where a root pair can cross the imaginary axis.

    Attributes
    ----------
    frequency : float
        Crossover frequency ``w`` (rad/s), ``|L(jw)| = 1``.
    phase : float
        ``angle L(jw)`` in ``(-pi, pi]`` (rad).
    delay : float
        First delay ``h_0 = mod(phase + pi, 2 pi) / w`` at which ``1 + L e^{-hs}``
        has the roots ``+-jw``; they recur every ``2 pi / w``.
    direction : int
        ``+1`` when the roots cross into the right half plane as the delay
        grows (``|L|`` decreasing through 1), ``-1`` when they cross back.
    """

    _headline = (("frequency", "rad/s"), ("delay", "s"), ("period", "s"), "direction")

    frequency: float
    phase: float
    delay: float
    direction: int

    @property
    def period(self) -> float:
        """Delay between successive crossings at this frequency, ``2 pi / w``."""
        return TWO_PI / self.frequency

    def to_dict(self) -> dict:
        return {"frequency": self.frequency, "phase": self.phase, "delay": self.delay,
                "direction": self.direction, "period": self.period}


@dataclass(frozen=True)
class DelayMarginResult(Display):
    """Delay margin of a loop.

    Attributes
    ----------
    margin : float
        Largest ``tau`` such that ``1 + L e^{-hs}`` is stable for every
        ``h in [0, tau)`` (seconds); ``0.0`` when the closed loop is unstable at
        zero delay, ``inf`` when no crossing destabilizes it.
    stable_at_zero : bool
        Whether the closed loop is stable without delay.
    unstable_poles_at_zero : int
        Closed-loop poles in the closed right half plane at zero delay.
    crossings : tuple of Crossing
        Every gain crossover, by increasing frequency.
    critical_frequency : float or None
        Frequency of the crossing that ends the margin (``None`` if none).
    """

    _headline = (("margin", "s"), ("critical_frequency", "rad/s"), "stable_at_zero", "crossings")

    margin: float
    stable_at_zero: bool
    unstable_poles_at_zero: int
    crossings: tuple[Crossing, ...]
    critical_frequency: float | None

    def to_dict(self) -> dict:
        return {
            "margin": self.margin,
            "stable_at_zero": self.stable_at_zero,
            "unstable_poles_at_zero": self.unstable_poles_at_zero,
            "critical_frequency": self.critical_frequency,
            "crossings": [c.to_dict() for c in self.crossings],
        }


@dataclass(frozen=True)
class DelayInterval(Display):
    """An interval of delays ``(lower, upper)`` on which the loop is stable.

    ``lower = 0`` means the interval includes zero delay; ``upper`` equal to the
    analysed horizon means stability continues at least up to it.

    Attributes
    ----------
    lower : float
        First delay of the interval (s).
    upper : float
        Its end (s): the first destabilizing crossing delay, or the horizon.
    """

    _headline = (("lower", "s"), ("upper", "s"))

    lower: float
    upper: float

    def __contains__(self, h: float) -> bool:
        return (self.lower < h < self.upper) or (self.lower == 0.0 and h == 0.0)

    def to_dict(self) -> dict:
        return {"lower": self.lower, "upper": self.upper}


@dataclass(frozen=True)
class StabilityIntervals(Display):
    """Every delay interval in ``[0, horizon]`` on which ``1 + L e^{-hs}`` is stable.

    Attributes
    ----------
    intervals : tuple of DelayInterval
        Stable intervals, increasing; empty when the loop is stable for no
        delay in the horizon.
    horizon : float
        The largest delay analysed (s).
    unstable_poles_at_zero : int
        Unstable closed-loop poles at ``h = 0``.
    switches : tuple of (float, float, int)
        The crossing events ``(delay, frequency, change)`` walked through,
        ``change = +2`` (a pair enters the right half plane) or ``-2``: every
        event in the horizon when ``switches_complete``, otherwise those up to
        the delay after which the loop can no longer become stable before
        ``horizon`` (the intervals are complete either way).
    crossings : tuple of Crossing
        The gain crossovers the events come from.
    switches_complete : bool
        Whether ``switches`` lists every event up to ``horizon``.
    """

    _headline = ("spans", ("horizon", "s"), "unstable_poles_at_zero")

    intervals: tuple[DelayInterval, ...]
    horizon: float
    unstable_poles_at_zero: int
    switches: tuple[tuple[float, float, int], ...]
    crossings: tuple[Crossing, ...] = ()
    switches_complete: bool = True

    @property
    def spans(self) -> tuple[tuple[float, float], ...]:
        """The intervals as ``(lower, upper)`` pairs (s)."""
        return tuple((iv.lower, iv.upper) for iv in self.intervals)

    def is_stable(self, h: float) -> bool:
        """Whether the loop is stable at delay ``h`` (``0 <= h <= horizon``).

        Parameters
        ----------
        h : float
            The delay (s).
        """
        return any(h in iv for iv in self.intervals) or any(
            iv.upper == self.horizon and h == self.horizon and iv.lower < h for iv in self.intervals
        )

    def unstable_count(self, h: float) -> int:
        """Closed-loop poles in the right half plane at delay ``h`` (not at a switch), in closed form.

        Parameters
        ----------
        h : float
            The delay (s), not at a switch.
        """
        return _unstable_count(self.unstable_poles_at_zero, self.crossings, h)

    def to_dict(self) -> dict:
        return {
            "horizon": self.horizon,
            "unstable_poles_at_zero": self.unstable_poles_at_zero,
            "intervals": [[iv.lower, iv.upper] for iv in self.intervals],
            "switches": [{"delay": d, "frequency": w, "change": c} for d, w, c in self.switches],
            "switches_complete": self.switches_complete,
        }


@dataclass(frozen=True)
class PeakSensitivity(Display):
    """Peak of ``|S(jw)| = 1 / |1 + L(jw) e^{-jwh}|``.

    Attributes
    ----------
    peak : float
        ``||S_h||_inf``; ``inf`` when the closed loop is unstable at this delay.
    frequency : float
        Frequency of the peak (rad/s); ``inf`` for a supremum approached at
        high frequency, ``nan`` when unstable.
    delay : float
        The delay ``h``.
    stable : bool
        Whether the closed loop is stable at this delay.
    method : str
        ``"hamiltonian"`` (exact, zero delay) or ``"refined-search"``.
    """

    _headline = ("peak", ("frequency", "rad/s"), ("delay", "s"), "stable")

    peak: float
    frequency: float
    delay: float
    stable: bool
    method: str

    def to_dict(self) -> dict:
        # the JSON schema's names (docs/json.md): the norm is null when infinite (unstable)
        return {"peak_sensitivity": self.peak if self.stable else None,
                "peak_frequency": self.frequency if self.stable else None, "delay": self.delay,
                "stable": self.stable, "method": self.method}


# ----------------------------------------------------------------------------
# crossings, delay margin, intervals
# ----------------------------------------------------------------------------

#: A reading of ``log|L(jw)|`` this close to 0 between two crossovers may be within reach of the
#: evaluation's round-off (a touch of ``|L| = 1``): it is decided in exact arithmetic.  Generous:
#: the float evaluation of an expanded order-22 product was seen 1e-7 off, and the exact path is
#: cheap (17 calls, 0.13 s, in a 46 s design)
NEAR_LEVEL = 1e-6
#: Loops up to this order get the exact decision near the level (its root isolation by Descartes'
#: rule: 0.17 s at order 47 on the reference machine); above it the float readings stand
EXACT_MAX_ORDER = 100
#: ... and up to this order also the exact count of crossovers on the whole axis, which catches one
#: lost away from the near readings (a Sturm sequence: 0.3 s at order 20, 3 s at 30)
COUNT_MAX_ORDER = 24


def _crossing_directions(loop: Loop, ws: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The crossovers ``ws`` (positive, sorted, every one) with their directions.

    Returns ``(ws, directions)``: ``+1`` where ``|L|`` falls through 1, ``-1``
    where it rises, ``0`` for a touch.  Between consecutive crossovers
    ``log|L(jw)|`` has one sign, so it is read at one interior point of each
    root-free interval (the geometric midpoints, and ``ws[0]/2``, ``2 ws[-1]``
    outside): no step width to choose, and the reading is far from the roots,
    where the evaluation's round-off cannot flip it.  A crossover with the same
    sign on both sides (``|L|`` touching 1) is no crossing.

    Where a reading is within :data:`NEAR_LEVEL` of the level, ``|L|`` stays so
    close to 1 there that round-off could have split a touch into a crossing
    pair, or hidden a pair inside a touch: the crossovers between the readings
    beside it are replaced by the exact ones (:func:`_exact_crossovers`), for
    loops up to order :data:`EXACT_MAX_ORDER`.
    """
    pts = np.concatenate([[ws[0] / 2], np.sqrt(ws[:-1] * ws[1:]), [2 * ws[-1]]])
    with np.errstate(divide="ignore"):
        g = np.log(np.abs(loop.freqresp(pts)))
    sg = np.sign(g)
    directions = np.where((sg[:-1] > 0) & (sg[1:] < 0), 1, np.where((sg[:-1] < 0) & (sg[1:] > 0), -1, 0))
    near = np.flatnonzero(np.abs(g) < NEAR_LEVEL)
    if near.size == 0 or loop.order > EXACT_MAX_ORDER:
        return ws, directions
    return _exact_crossovers(loop, ws, directions, pts, near)


def _exact_crossovers(loop: Loop, ws: np.ndarray, directions: np.ndarray, pts: np.ndarray,
                      near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The crossovers around the readings ``pts[near]`` decided in exact arithmetic.

    For each run of near readings ``pts[i..j]`` the crossovers between
    ``pts[i - 1]`` and ``pts[j + 1]`` (0 and an upper bound of every crossover at
    the ends) are replaced by the exact level crossings of the loop's own data
    there (:meth:`synth.loop.Loop.level_excess`, isolated by Descartes' rule), each
    with the exact sign change across it; the other crossovers keep their float
    readings, unless (up to order :data:`COUNT_MAX_ORDER`) they and the exact ones
    do not add up to the exact number of crossovers on the whole axis: then every
    crossover is taken exactly.
    """
    excess = loop.level_excess(1.0)
    top = max(excess.root_bound(), 4.0 * float(pts[-1]))  # above every crossover
    keep = np.ones(len(ws), bool)
    new_w: list[float] = []
    new_d: list[int] = []
    runs = np.split(near, np.flatnonzero(np.diff(near) > 1) + 1)
    for run in runs:
        i, j = int(run[0]), int(run[-1])
        lo = float(pts[i - 1]) if i > 0 else 0.0
        hi = float(pts[j + 1]) if j + 1 < len(pts) else top
        keep[max(i - 1, 0): j + 1] = False  # the crossovers ws[i-1 .. j] lie between lo and hi
        roots, signs = excess.level_points(lo, hi)
        new_w += roots
        new_d += _exact_directions(signs)
    w_all = np.concatenate([ws[keep], np.array(new_w, float)])
    d_all = np.concatenate([directions[keep], np.array(new_d, int)])
    if loop.order <= COUNT_MAX_ORDER and excess.roots_between(0.0, math.inf) != len(w_all):
        # the float crossovers elsewhere do not add up to the exact count (one lost in round-off
        # away from these readings): every crossover exactly, the sequence is built already
        roots, signs = excess.level_points(0.0, top)
        w_all, d_all = np.array(roots, float), np.array(_exact_directions(signs), int)
    order = np.argsort(w_all, kind="stable")
    return w_all[order], d_all[order].astype(int)


def _exact_directions(signs: list[int]) -> list[int]:
    """Directions of the roots between consecutive exact signs of ``|L| - 1``: ``+1`` falling, ``-1`` rising, ``0`` a touch."""
    return [1 if before > 0 > after else -1 if before < 0 < after else 0 for before, after in zip(signs[:-1], signs[1:])]


def _crossings(loop: Loop) -> tuple[Crossing, ...]:
    out = []
    ws = loop.level_crossings(1.0)
    floor = 1e-12 * loop.frequency_scale[0]  # a crossing at w = 0 cannot move with the delay
    ws = ws[ws > floor]
    # roots move right when |L| decreases through 1: the direction is the sign change of
    # log|L| across w, read between the crossovers
    ws, directions = _crossing_directions(loop, ws) if len(ws) else (ws, [])
    for w, direction in zip(ws, directions):
        if w <= floor:
            continue
        Lw = loop.freqresp(w)[()]
        phase = float(np.angle(Lw))
        direction = int(direction)
        if direction == 0:
            continue  # tangency: the roots touch the axis without crossing
        h0 = math.fmod(phase + math.pi, TWO_PI)
        if h0 < 0:
            h0 += TWO_PI
        if h0 >= TWO_PI * (1 - 1e-15):
            h0 = 0.0
        out.append(Crossing(float(w), phase, float(h0 / w), direction))
    return tuple(out)


def delay_margin(L: SystemLike, delay: float = 0.0) -> DelayMarginResult:
    """Exact delay margin of the loop ``1 + L(s) e^{-hs}``.

    Parameters
    ----------
    L : control.TransferFunction, control.StateSpace or (num, den)
        Open loop ``P C`` (negative unity feedback), proper with
        ``|L(inf)| < 1``.
    delay : float, optional
        A delay ``theta >= 0`` the loop already carries.  The margin is then
        the additional delay tolerated: the largest ``tau`` with the loop
        stable for every delay in ``[theta, theta + tau)``.

    Returns
    -------
    DelayMarginResult
        ``stable_at_zero`` and ``unstable_poles_at_zero`` refer to the loop
        with the nominal delay ``theta`` (zero by default).

    Raises
    ------
    InvalidSystemError
        For an improper loop, NaN coefficients, ``|L(inf)| >= 1`` or a
        negative or non-finite delay.

    Notes
    -----
    Unlike the phase-margin shortcut ``min(pm / w_gc)``, this accounts for
    every crossover and for crossings that restabilize, and it is ``0`` for a
    loop that is unstable at the nominal delay.

    Examples
    --------
    >>> import control
    >>> round(delay_margin(control.tf([2.0], [1.0, 1.0])).margin, 6)  # (pi - atan(sqrt 3)) / sqrt 3
    1.2092
    """
    theta = nonnegative(delay, "delay")
    loop = as_loop(L)
    crossings = _crossings(loop)
    n0 = loop.unstable_count()
    destab = [c for c in crossings if c.direction > 0]
    if theta == 0.0:
        if n0 > 0:
            return DelayMarginResult(0.0, False, n0, crossings, None)
        if not destab:
            return DelayMarginResult(math.inf, True, 0, crossings, None)
        first = min(destab, key=lambda c: c.delay)
        return DelayMarginResult(first.delay, True, 0, crossings, first.frequency)
    # with a nominal delay: count roots at theta in closed form, then the next crossing event
    count = _unstable_count(n0, crossings, theta)
    if count > 0:
        return DelayMarginResult(0.0, False, count, crossings, None)
    nxt = [(c.delay + _events_up_to(c, theta) * c.period, c.frequency) for c in crossings]
    if not nxt:
        return DelayMarginResult(math.inf, True, 0, crossings, None)
    h_next, w_next = min(nxt)
    return DelayMarginResult(float(h_next - theta), True, 0, crossings, w_next)


def _events_up_to(c: Crossing, h: float) -> int:
    """How many times the roots ``+-j w_c`` have crossed at delays ``<= h``."""
    if h < c.delay:
        return 0
    return int(math.floor((h - c.delay) / c.period + 1e-12)) + 1


def _unstable_count(n0: int, crossings: tuple[Crossing, ...], h: float) -> int:
    """Right-half-plane roots at delay ``h`` (not at a switch): ``n0 + 2 sum direction * crossings``."""
    return n0 + sum(2 * c.direction * _events_up_to(c, h) for c in crossings)


MAX_CROSSING_EVENTS = 200_000
"""Most crossing events :func:`stability_intervals` walks before refusing the horizon."""


def stability_intervals(L: SystemLike, horizon: float) -> StabilityIntervals:
    """Every interval of delays in ``[0, horizon]`` on which ``1 + L e^{-hs}`` is stable.

    Parameters
    ----------
    L : SystemLike
        Open loop, proper with ``|L(inf)| < 1``.
    horizon : float
        Largest delay to analyse (seconds, finite, ``>= 0``).

    Returns
    -------
    StabilityIntervals
        Intervals found by counting right-half-plane roots from ``h = 0``
        through every exact switching delay.

    Raises
    ------
    InvalidSystemError
        For an invalid loop or horizon, or when the horizon would need more
        than :data:`MAX_CROSSING_EVENTS` crossing events (the message gives the
        largest horizon within that budget).
    """
    horizon = nonnegative(horizon, "horizon")
    loop = as_loop(L)
    crossings = _crossings(loop)
    n0 = loop.unstable_count()
    stabilizing = [c for c in crossings if c.direction < 0]
    # walk the crossing events in order of delay (one heap entry per crossover); stop once
    # the stabilizing crossings left before the horizon cannot bring the count back to zero, so a
    # fast crossover (short period) never makes this enumerate millions of events
    heap = [(c.delay, i) for i, c in enumerate(crossings) if c.delay <= horizon]
    heapq.heapify(heap)
    k_next = [1] * len(crossings)
    events: list[tuple[float, float, int]] = []
    intervals: list[DelayInterval] = []
    count = n0
    start = 0.0 if n0 == 0 else None
    complete = True
    while heap:
        h = heap[0][0]
        if len(events) >= MAX_CROSSING_EVENTS:
            raise InvalidSystemError(
                f"horizon {horizon:g} s needs more than {MAX_CROSSING_EVENTS} crossing events "
                f"(the loop switches stability up to every {min(c.period for c in crossings):.3g} s); "
                f"use a horizon of at most {h:.6g} s"
            )
        change = 0
        while heap and heap[0][0] - h <= 1e-12 * max(h, 1e-300):
            hh, i = heapq.heappop(heap)
            c = crossings[i]
            change += 2 * c.direction
            events.append((float(hh), c.frequency, 2 * c.direction))
            t_next = c.delay + k_next[i] * c.period
            k_next[i] += 1
            if t_next <= horizon * (1 + 1e-15):
                heapq.heappush(heap, (t_next, i))
        new = count + change
        if new < 0:
            raise SolverError(
                f"inconsistent root count at delay {h:.6g} (from {count} to {new}): "
                "the loop is too close to a degenerate crossing"
            )
        if count == 0 and new > 0 and start is not None:
            if h > start or start == 0.0:
                intervals.append(DelayInterval(start, h))
            start = None
        elif count > 0 and new == 0:
            start = h
        count = new
        if count > 0:
            left = sum(2 * (_events_up_to(c, horizon) - _events_up_to(c, h)) for c in stabilizing)
            if count > left:
                complete = not heap
                break
    if count == 0 and start is not None and (start < horizon or (start == 0.0 and horizon == 0.0)):
        intervals.append(DelayInterval(start, horizon))
    return StabilityIntervals(tuple(intervals), horizon, n0, tuple(events), crossings, complete)


def is_stable_with_delay(L: SystemLike, h: float) -> bool:
    """Whether ``1 + L(s) e^{-hs}`` is stable at the single delay ``h``.

    Parameters
    ----------
    L : control.TransferFunction, control.StateSpace or (num, den)
        The open loop (negative unity feedback).
    h : float
        The delay (s), ``>= 0``.
    """
    return stability_intervals(L, h).is_stable(h)


def closed_loop_poles(L: SystemLike) -> np.ndarray:
    """Closed-loop poles at zero delay: the roots of ``den(s) + num(s)``.

    Parameters
    ----------
    L : control.TransferFunction, control.StateSpace or (num, den)
        The open loop (negative unity feedback).
    """
    return as_loop(L).closed_loop_poles()


# ----------------------------------------------------------------------------
# peak sensitivity
# ----------------------------------------------------------------------------

def _sensitivity_realization(loop: Loop):
    """``S = 1/(1 + L)``: ``(A - B C/(1+d), B/(1+d), -C/(1+d), 1/(1+d))``."""
    k = 1.0 / (1.0 + loop.d)
    return loop.A - np.outer(loop.B, loop.C) * k, loop.B * k, -loop.C * k, k


def _delayed_peak(loop: Loop, h: float) -> tuple[float, float]:
    """``sup_w 1/|1 + L(jw) e^{-jwh}|`` by a dense search and local refinement."""

    def mag(w):
        return loop.sensitivity(w, h)

    wc = loop.level_crossings(1.0)
    wl, wh = loop.frequency_scale
    grid = loop.frequency_grid(200, extra=wc)
    # linear refinement where the delay turns the phase quickly: at most
    # pi/16 of phase per step wherever |L| is not negligible
    w_top = max(wh, wc.max() if wc.size else wh) * 10
    if h > 0:
        step = (math.pi / 16) / h
        n_lin = int(min(w_top / step, 200000))
        if n_lin > 10:
            grid = np.union1d(grid, np.linspace(0, w_top, n_lin))
    grid = np.union1d(grid, [0.0])
    vals = mag(grid)
    peak_idx = [i for i in range(len(grid))
                if (i == 0 or vals[i] >= vals[i - 1]) and (i == len(grid) - 1 or vals[i] >= vals[i + 1])]
    peak_idx = sorted(peak_idx, key=lambda i: -vals[i])[:12]
    best, w_best = float(vals.max()), float(grid[int(np.argmax(vals))])
    for i in peak_idx:
        lo = grid[max(i - 1, 0)]
        hi = grid[min(i + 1, len(grid) - 1)]
        if hi <= lo:
            continue
        res = _optimize().minimize_scalar(lambda w: -mag(w)[0], bounds=(lo, hi), method="bounded",
                                   options={"xatol": 1e-13 * hi})
        if -res.fun > best:
            best, w_best = float(-res.fun), float(res.x)
    if w_best > 0 and vals[0] >= best * (1 - 1e-10):
        w_best = 0.0
    if loop.d != 0.0 and 1.0 / (1.0 - abs(loop.d)) > best:
        best, w_best = 1.0 / (1.0 - abs(loop.d)), math.inf
    return best, w_best


def peak_sensitivity(L: SystemLike, delay: float = 0.0) -> PeakSensitivity:
    """Peak sensitivity ``||S_h||_inf`` with ``S_h = 1 / (1 + L(s) e^{-hs})``.

    Parameters
    ----------
    L : SystemLike
        Open loop, proper with ``|L(inf)| < 1``.
    delay : float
        Loop delay ``h >= 0`` (seconds).

    Returns
    -------
    PeakSensitivity
        At zero delay the peak is exact (Hamiltonian method, relative
        accuracy about 1e-12).  With a delay the closed loop's stability is
        first decided exactly; the peak of a stable ``S_h`` is then found by a
        frequency search (log grid plus a linear grid fine enough for the
        delay's phase) refined by bounded scalar optimization at every local
        maximum.  ``peak = inf`` when the closed loop is unstable.
    """
    h = nonnegative(delay, "delay")
    loop = as_loop(L)
    if h == 0.0:
        if loop.unstable_count() > 0:
            return PeakSensitivity(math.inf, math.nan, 0.0, False, "hamiltonian")
        A, B, C, D = _sensitivity_realization(loop)
        peak, w = hinf_norm_stable(A, B, C, D, loop.sensitivity, loop.characteristic_frequency,
                                   grid=loop.frequency_grid(100, extra=loop.level_crossings(1.0)))
        return PeakSensitivity(peak, w, 0.0, True, "hamiltonian")
    if not stability_intervals(loop, h).is_stable(h):
        return PeakSensitivity(math.inf, math.nan, h, False, "refined-search")
    peak, w = _delayed_peak(loop, h)
    return PeakSensitivity(peak, w, h, True, "refined-search")


# ----------------------------------------------------------------------------
# loop figures: allmargin's vocabulary beside synth's exact delay margin
# ----------------------------------------------------------------------------

GAIN_MARGIN_FLOOR = 1e-3
"""With a delay, phase crossovers are listed only where ``|L| >= max(this, 2 |L(inf)|)``."""


@dataclass(frozen=True, kw_only=True)
class LoopMargins(Display):
    """Classical margins of ``L(s) e^{-s theta}`` beside synth's exact delay margin.

    The vocabulary of MATLAB's ``allmargin`` and python-control's
    ``stability_margins(..., returnall=True)``.

    Attributes
    ----------
    delay : float
        The delay ``theta`` the loop carries (s).
    stable : bool
        Whether the closed loop is stable with that delay.
    delay_margin : float
        Additional delay tolerated (s), exact (:func:`delay_margin`).
    delay_margin_frequency : float or None
        Frequency (rad/s) of the crossing that ends the delay margin.
    gain_crossover_frequencies : tuple of float
        Every ``w > 0`` with ``|L(jw)| = 1`` (rad/s), increasing.
    phase_margins_deg : tuple of float
        ``mod(angle(L(jw) e^{-jw theta}), 360) - 180`` at each gain crossover (degrees).
    phase_crossover_frequencies : tuple of float
        Frequencies ``w >= 0`` where ``L(jw) e^{-jw theta}`` is real and negative (rad/s).
    gain_margins : tuple of float
        ``1 / |L(jw)|`` at each phase crossover (absolute gain factors).
    gain_margins_db : tuple of float
        The same in decibels, ``20 log10``.
    stability_margin : float
        ``min_w |1 + L(jw) e^{-jw theta}| = 1 / ||S||_inf`` (``0`` when unstable).
    """

    _headline = (("delay_margin", "s"), ("phase_margins_deg", "deg"), "gain_margins_db", "stable")

    delay: float
    stable: bool
    delay_margin: float
    delay_margin_frequency: float | None
    gain_crossover_frequencies: tuple[float, ...]
    phase_margins_deg: tuple[float, ...]
    phase_crossover_frequencies: tuple[float, ...]
    gain_margins: tuple[float, ...]
    gain_margins_db: tuple[float, ...]
    stability_margin: float

    def to_dict(self) -> dict:
        return {
            "delay": self.delay,
            "stable": self.stable,
            "delay_margin": self.delay_margin,
            "delay_margin_frequency": self.delay_margin_frequency,
            "gain_crossover_frequencies": list(self.gain_crossover_frequencies),
            "phase_margins_deg": list(self.phase_margins_deg),
            "phase_crossover_frequencies": list(self.phase_crossover_frequencies),
            "gain_margins": list(self.gain_margins),
            "gain_margins_db": list(self.gain_margins_db),
            "stability_margin": self.stability_margin,
        }


def _phase_crossovers_no_delay(loop: Loop) -> np.ndarray:
    """``w >= 0`` with ``L(jw)`` real and negative (from :meth:`Loop.real_axis_crossings`)."""
    w = loop.real_axis_crossings()
    return w[loop.freqresp(w).real < 0] if w.size else w


def _unwrapped_phase(loop: Loop, w: np.ndarray, theta: float) -> np.ndarray:
    """Continuous phase of ``L(jw) e^{-jw theta}``, factor by factor (no wrapping)."""
    s = 1j * np.asarray(w, dtype=float)
    ph = np.full(s.shape, float(np.angle(loop.gain)))
    for z in loop.zeros:
        ph += np.angle(s - z)
    for p in loop.poles:
        ph -= np.angle(s - p)
    return ph - np.asarray(w, dtype=float) * theta


def _phase_crossovers_delay(loop: Loop, theta: float) -> np.ndarray:
    """Phase crossovers of ``L e^{-s theta}`` up to where ``|L|`` falls below the floor.

    The phase is continuous in ``w``; it is sampled until no step turns it by
    more than ``pi/16`` and every odd multiple of ``pi`` it passes is solved for
    by bracketing root finding.
    """
    floor = max(GAIN_MARGIN_FLOOR, 2.0 * abs(loop.d))
    wf = loop.level_crossings(floor)
    if wf.size == 0:
        return np.zeros(0)
    w_end = float(wf.max())
    wl, wh = loop.frequency_scale
    step = (math.pi / 16) / theta
    grid = np.union1d(loop.frequency_grid(200), np.linspace(0.0, w_end, int(min(w_end / step, 2e6)) + 2))
    grid = grid[grid <= w_end]
    for _ in range(30):
        ph = _unwrapped_phase(loop, grid, theta)
        bad = np.flatnonzero(np.abs(np.diff(ph)) > math.pi / 16)
        if bad.size == 0:
            break
        grid = np.union1d(grid, 0.5 * (grid[bad] + grid[bad + 1]))
    ph = _unwrapped_phase(loop, grid, theta)
    out: list[float] = []
    for i in range(len(grid) - 1):
        a, b = ph[i], ph[i + 1]
        lo_k = math.ceil((min(a, b) - math.pi) / TWO_PI)
        hi_k = math.floor((max(a, b) - math.pi) / TWO_PI)
        for k in range(lo_k, hi_k + 1):
            target = math.pi + TWO_PI * k
            if a == target:
                w = float(grid[i])
            elif (a - target) * (b - target) < 0:
                w = _optimize().brentq(lambda x: float(_unwrapped_phase(loop, np.array([x]), theta)[0]) - target,
                                grid[i], grid[i + 1], xtol=1e-15 * grid[i + 1], rtol=4 * np.finfo(float).eps)
            else:
                continue
            if not out or abs(w - out[-1]) > 1e-12 * max(w, wl):
                out.append(w)
    return np.array(out)


def margins(L: SystemLike, delay: float = 0.0) -> LoopMargins:
    """Every classical margin of ``L(s) e^{-s theta}`` and the exact delay margin.

    Parameters
    ----------
    L : SystemLike
        Open loop ``P C``, proper with ``|L(inf)| < 1``.
    delay : float
        Delay ``theta >= 0`` the loop carries (s).

    Returns
    -------
    LoopMargins
        Gain crossovers (exact, Hamiltonian), the phase margin at each, phase
        crossovers with the gain margin at each, the stability margin
        ``1 / ||S||_inf`` and the delay margin.  Without delay the phase
        crossovers are exact (imaginary zeros of ``L(s) - L(-s)``); with a
        delay there are infinitely many, and those where ``|L(jw)|`` is
        below ``max(GAIN_MARGIN_FLOOR, 2 |L(inf)|)`` (gain margins above
        ``1 / GAIN_MARGIN_FLOOR`` = 1000, 60 dB) are not listed.

    Raises
    ------
    InvalidSystemError
        For an invalid loop or delay.
    """
    theta = nonnegative(delay, "delay")
    loop = as_loop(L)
    dm = delay_margin(loop, theta)
    wc = loop.level_crossings(1.0)
    wc = wc[wc > 0]
    Lc = loop.freqresp(wc) * np.exp(-1j * wc * theta)
    pm = np.remainder(np.angle(Lc, deg=True), 360.0) - 180.0
    wpc = _phase_crossovers_no_delay(loop) if theta == 0.0 else _phase_crossovers_delay(loop, theta)
    with np.errstate(divide="ignore"):
        gm = 1.0 / np.abs(loop.freqresp(wpc)) if wpc.size else np.zeros(0)
        gm_db = 20.0 * np.log10(gm) if wpc.size else np.zeros(0)
    ps = peak_sensitivity(loop, theta)
    return LoopMargins(
        delay=theta,
        stable=bool(ps.stable),
        delay_margin=float(dm.margin),
        delay_margin_frequency=dm.critical_frequency,
        gain_crossover_frequencies=tuple(float(w) for w in wc),
        phase_margins_deg=tuple(float(p) for p in pm),
        phase_crossover_frequencies=tuple(float(w) for w in wpc),
        gain_margins=tuple(float(g) for g in gm),
        gain_margins_db=tuple(float(g) for g in gm_db),
        stability_margin=float(1.0 / ps.peak) if ps.stable else 0.0,
    )


# ----------------------------------------------------------------------------
# closed-loop norms of P and C
# ----------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class LoopNorms(Display):
    """H-infinity norms of the closed loop ``e = S r``, ``y = T r``, ``u = K S r`` (zero delay).

    Attributes
    ----------
    sensitivity : float
        ``||S||_inf`` with ``S = 1 / (1 + P C)`` (``inf`` when the loop is unstable).
    complementary_sensitivity : float
        ``||T||_inf`` with ``T = P C / (1 + P C)``.
    control_sensitivity : float
        ``||K S||_inf = ||C / (1 + P C)||_inf``.
    controller : float
        ``||C||_inf`` (``inf`` for a controller with poles in the closed right half plane).
    controller_high_frequency_gain : float
        ``|C(inf)|``.
    controller_pole_magnitude : float
        Largest ``|p|`` over the poles of ``C`` (``0`` for a static gain).
    stable : bool
        Whether the closed loop is stable.
    frequencies : dict
        Frequency (rad/s) of each peak, keyed like the attributes.
    """

    _headline = ("sensitivity", "complementary_sensitivity", "control_sensitivity", "controller", "stable")

    sensitivity: float
    complementary_sensitivity: float
    control_sensitivity: float
    controller: float
    controller_high_frequency_gain: float
    controller_pole_magnitude: float
    stable: bool
    frequencies: dict

    def to_dict(self) -> dict:
        return {
            "sensitivity": self.sensitivity,
            "complementary_sensitivity": self.complementary_sensitivity,
            "control_sensitivity": self.control_sensitivity,
            "controller": self.controller,
            "controller_high_frequency_gain": self.controller_high_frequency_gain,
            "controller_pole_magnitude": self.controller_pole_magnitude,
            "stable": self.stable,
            "frequencies": dict(self.frequencies),
        }


def _realization(sys) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """``(A, B, C, d)`` of a validated proper system (state space, zpk cascade or companion)."""
    if sys.zpk is not None:
        A, B, C, d = zpk_realization(*sys.zpk)
    elif sys.ss is not None:
        A, B, C, d = sys.ss.A, sys.ss.B, sys.ss.C, float(np.asarray(sys.ss.D, float)[0, 0])
    else:
        A, B, C, d = companion(sys.num, sys.den)
    n = np.shape(A)[0]
    return (np.asarray(A, float).reshape(n, n), np.asarray(B, float).reshape(n),
            np.asarray(C, float).reshape(n), float(d))


GRID_PEAK_WINDOW = 0.05
"""Grid maxima within this fraction of the Hamiltonian peak are refined too."""


def hinf_norm_stable(A: np.ndarray, B: np.ndarray, C: np.ndarray, d: float, magnitude, w0: float,
                     grid: np.ndarray | None = None) -> tuple[float, float]:
    """``(||G||_inf, peak frequency)`` of a stable SISO ``G = C (sI - A)^{-1} B + d``.

    Parameters
    ----------
    A, B, C, d : numpy.ndarray, numpy.ndarray, numpy.ndarray, float
        A realization of ``G`` (``B`` and ``C`` as vectors); the caller has
        established that ``G`` is stable.
    magnitude : callable
        ``|G(jw)|`` at an array of frequencies in rad/s, in its accurate form
        (factored or Hessenberg evaluation).
    w0 : float
        Characteristic frequency: the Hamiltonian (BBBS) iteration runs on
        ``G(w0 s)``, so its eigenvalue tests are in units of ``w0``.
    grid : numpy.ndarray, optional
        Frequencies (rad/s) of a safety net: the local maxima of ``|G|`` on it
        are refined too, for realizations whose Hamiltonian eigenvalues are
        ill-conditioned (repeated poles at high order).

    Returns
    -------
    tuple of float
        The peak value and its frequency (``inf`` for a supremum at infinity).
    """
    if A.shape[0] == 0:
        return abs(d), math.inf
    # the Hamiltonian iteration on G(w0 s): its eigenvalue tests are relative to the loop's own scale
    peak, w = hinf_norm(A / w0, B / w0, C, d,
                        magnitude=lambda x: magnitude(w0 * np.atleast_1d(np.asarray(x, dtype=float))))
    peak, w = _polish_peak(magnitude, float(peak), float(w * w0))
    if grid is not None and len(grid) > 2:
        vals = magnitude(np.asarray(grid, dtype=float))
        inner = np.flatnonzero((vals[1:-1] >= vals[:-2]) & (vals[1:-1] >= vals[2:])) + 1
        # a grid maximum several percent below the Hamiltonian's value can still hide the true
        # peak when the Hamiltonian's eigenvalues are ill-conditioned (clustered poles): the grid
        # spacing alone puts a smooth peak's sample up to a few percent low
        for i in sorted(inner, key=lambda i: -vals[i])[:8]:
            if vals[i] <= peak * (1 - GRID_PEAK_WINDOW):
                break
            x, fx = refine_max(magnitude, float(grid[i - 1]), float(grid[i + 1]), 1e-15 * grid[i + 1])
            p2, w2 = _polish_peak(magnitude, float(fx), float(x))
            if p2 > peak:
                peak, w = p2, w2
    return peak, w


def _polish_peak(magnitude, peak: float, w: float) -> tuple[float, float]:
    """Maximize ``magnitude`` in nested brackets around ``w`` (sharp resonances need tight ones).

    The peak frequency of a lightly damped closed loop is known from the
    Hamiltonian iteration to a few digits only; the value then lies below the
    true peak by ``(error / width)^2``.  Bounded searches on brackets of
    relative size 1e-3, 1e-5 and 1e-7 (nested grids evaluated at once,
    :func:`synth.core.norms.refine_max`) recover it to rounding.
    """
    if not (math.isfinite(w) and w > 0):
        return peak, w
    for rel in (1e-3, 1e-5, 1e-7):
        lo, hi = w * (1 - rel), w * (1 + rel)
        x, fx = refine_max(magnitude, lo, hi, 1e-15 * w)
        if fx > peak:
            peak, w = float(fx), float(x)
    return peak, w


def _closed_loop_magnitudes(loop: Loop, Pr, Cr):
    """``|S(jw)|``, ``|T(jw)|``, ``|K S(jw)|`` as functions of ``w``, with their limits at poles of ``L`` on the grid.

    At a pole of ``L`` on the axis (an integrator evaluated at a grid point, a pole
    that underflows) ``S = 0``, ``T = 1`` and ``K S = 1 / P``: the limits, not the
    NaN of ``inf / inf``.
    """
    quiet = dict(divide="ignore", invalid="ignore", over="ignore")

    def parts(w):
        with np.errstate(**quiet):
            L = loop.freqresp(w)
        return L, np.isfinite(L)

    def S(w):
        L, ok = parts(w)
        with np.errstate(**quiet):
            return np.where(ok, np.abs(1.0 / (1.0 + L)), 0.0)

    def T(w):
        L, ok = parts(w)
        with np.errstate(**quiet):
            return np.where(ok, np.abs(L / (1.0 + L)), 1.0)

    def KS(w):
        L, ok = parts(w)
        with np.errstate(**quiet):
            Cw = Cr.freqresp(w)
            ok = ok & np.isfinite(Cw)
            v = np.abs(Cw / (1.0 + L))
            if not np.all(ok):
                v = np.where(ok, v, 1.0 / np.abs(Pr.freqresp(w)))
        return v

    return S, T, KS


def loop_norms(P: SystemLike, C: SystemLike, only: Collection[str] | None = None) -> LoopNorms:
    """Exact closed-loop and controller norms of the feedback loop of ``P`` and ``C`` at zero delay.

    Parameters
    ----------
    P : SystemLike
        Plant, proper.
    C : SystemLike
        Controller, proper.
    only : collection of str, optional
        Compute only these of ``"sensitivity"``, ``"complementary_sensitivity"``,
        ``"control_sensitivity"``, ``"controller"`` (the others are NaN); all by default.

    Returns
    -------
    LoopNorms
        ``||S||``, ``||T||``, ``||K S||`` and ``||C||`` by the Hamiltonian
        method on realizations of the interconnection (no frequency grid),
        ``|C(inf)|`` and the largest controller pole magnitude.  Closed-loop
        norms are ``inf`` when the closed loop is unstable, ``||C||`` when
        ``C`` has poles in the closed right half plane.

    Raises
    ------
    InvalidSystemError
        For invalid systems, or a loop with ``|P(inf) C(inf)| >= 1``.
    """
    Pr = as_rational(P, "plant")
    Cr = as_rational(C, "controller")
    loop = series_loop(Pr, Cr)
    w0 = loop.characteristic_frequency
    c_poles = Cr.poles()
    c_pole_mag = float(np.max(np.abs(c_poles))) if c_poles.size else 0.0
    c_inf = abs(Cr.high_frequency_gain)
    freqs: dict = {}
    # ||C||: its own characteristic frequency (a controller without poles is a gain)
    want = (lambda name: True) if only is None else (lambda name: name in only)  # noqa: E731
    if not want("controller"):
        c_norm, freqs["controller"] = math.nan, math.nan
    elif c_poles.size == 0:
        c_norm, freqs["controller"] = abs(Cr.high_frequency_gain), math.inf
    else:
        mags = np.abs(np.concatenate([c_poles, Cr.zeros()]))
        mags = mags[mags > 1e-12 * mags.max()] if mags.size and mags.max() > 0 else mags
        wc0 = math.sqrt(mags.min() * mags.max()) if mags.size else w0
        floor = mags.min() if mags.size else wc0
        if np.any(c_poles.real >= -1e-10 * np.maximum(np.abs(c_poles), floor)):
            c_norm, freqs["controller"] = math.inf, math.nan
        else:
            c_norm, freqs["controller"] = hinf_norm_stable(*_realization(Cr), lambda w: np.abs(Cr.freqresp(w)), wc0)
    stable = loop.unstable_count() == 0
    if not stable:
        return LoopNorms(sensitivity=math.inf, complementary_sensitivity=math.inf, control_sensitivity=math.inf,
                         controller=c_norm, controller_high_frequency_gain=c_inf,
                         controller_pole_magnitude=c_pole_mag, stable=False,
                         frequencies={**freqs, "sensitivity": math.nan,
                                      "complementary_sensitivity": math.nan, "control_sensitivity": math.nan})
    As, Bs, Cs, ds = _sensitivity_realization(loop)
    Sm, Tm, KSm = _closed_loop_magnitudes(loop, Pr, Cr)
    grid = loop.frequency_grid(100, extra=loop.level_crossings(1.0))
    s_norm, freqs["sensitivity"] = (hinf_norm_stable(As, Bs, Cs, ds, Sm, w0, grid) if want("sensitivity")
                                    else (math.nan, math.nan))
    t_norm, freqs["complementary_sensitivity"] = (
        hinf_norm_stable(As, Bs, -Cs, 1.0 - ds, Tm, w0, grid) if want("complementary_sensitivity")
        else (math.nan, math.nan))
    if not want("control_sensitivity"):
        return LoopNorms(sensitivity=s_norm, complementary_sensitivity=t_norm, control_sensitivity=math.nan,
                         controller=c_norm, controller_high_frequency_gain=c_inf,
                         controller_pole_magnitude=c_pole_mag, stable=True,
                         frequencies={**freqs, "control_sensitivity": math.nan})
    # K S: u = C e with e the output of S; realized as the cascade S -> C
    Ak, Bk, Ck, dk = _realization(Cr)
    nk, ns = Ak.shape[0], As.shape[0]
    A_ks = np.block([[As, np.zeros((ns, nk))], [np.outer(Bk, Cs), Ak]])
    B_ks = np.concatenate([Bs, Bk * ds])
    C_ks = np.concatenate([dk * Cs, Ck])
    ks_norm, freqs["control_sensitivity"] = hinf_norm_stable(A_ks, B_ks, C_ks, dk * ds, KSm, w0, grid)
    return LoopNorms(sensitivity=s_norm, complementary_sensitivity=t_norm, control_sensitivity=ks_norm,
                     controller=c_norm, controller_high_frequency_gain=c_inf,
                     controller_pole_magnitude=c_pole_mag, stable=True, frequencies=freqs)


# ----------------------------------------------------------------------------
# Nyquist encirclements
# ----------------------------------------------------------------------------

def encirclements(L: SystemLike, delay: float = 0.0) -> int:
    """Counter-clockwise encirclements of ``-1`` by ``L(jw) e^{-jwh}``, ``w`` in ``(-inf, inf)``.

    By the Nyquist criterion the closed loop has ``P - N`` unstable poles,
    with ``P`` the open-loop right-half-plane poles and ``N`` this count.

    The winding number of ``1 + L e^{-jwh}`` about the origin is accumulated
    on a frequency set that is refined until no step turns the phase by more
    than ``pi/8``, up to the frequency beyond which ``|L| <= gamma < 1`` (found
    exactly from a Hamiltonian), past which the curve cannot wind.

    Parameters
    ----------
    L : control.TransferFunction, control.StateSpace or (num, den)
        The open loop (negative unity feedback).
    delay : float
        The loop delay ``h`` (s).

    Raises
    ------
    InvalidSystemError
        When ``L`` has poles on the imaginary axis (the contour would need
        indentations) or the curve passes through ``-1``.
    """
    h = nonnegative(delay, "delay")
    loop = as_loop(L)
    wl, wh = loop.frequency_scale
    if np.any(np.abs(loop.poles.real) <= 1e-12 * wh):
        raise InvalidSystemError("the loop has poles on the imaginary axis: the Nyquist count needs an indented contour")
    gamma = max(0.5, (1.0 + abs(loop.d)) / 2)
    wg = loop.level_crossings(gamma)
    w_end = 1.05 * max(wg.max() if wg.size else 0.0, wh) + 0.05 * wh

    def v(w):
        w = np.asarray(w, dtype=float)
        return 1.0 + loop.freqresp(w) * np.exp(-1j * w * h)

    base = np.union1d(loop.frequency_grid(40), np.linspace(0.0, w_end, 400))
    base = base[base <= w_end]
    base = np.union1d(base, [0.0, w_end])
    w = base
    vals = v(w)
    for _ in range(40):
        dphi = np.abs(np.angle(vals[1:] / vals[:-1]))
        bad = np.flatnonzero(dphi > math.pi / 8)
        if bad.size == 0:
            break
        mids = 0.5 * (w[bad] + w[bad + 1])
        w = np.union1d(w, mids)
        vals = v(w)
    else:
        raise SolverError("Nyquist curve refinement did not converge (the curve passes through -1?)")
    if np.min(np.abs(vals)) < 1e-12:
        raise InvalidSystemError("the Nyquist curve passes through -1: the closed loop has imaginary-axis poles")
    phi = np.unwrap(np.angle(vals))
    # conjugate symmetry: the negative-frequency half winds as much as the positive one,
    # and the closing arc through |L| < gamma adds the principal angle between the ends.
    total = 2.0 * (phi[-1] - phi[0])
    closing = np.angle(np.conj(vals[-1]) / vals[-1])  # from v(w_end) to v(-w_end) inside the disc
    n = (total + closing) / TWO_PI
    return int(round(n))
