"""Tuning goals of a design: small frozen objects, each with an exact verifier and an NLP form.

A design maximizes the delay margin of a stable controller subject to a set of
goals.  Each goal states one requirement on the loop ``P C`` at zero delay (or
at a nominal delay), is checked exactly by :meth:`Goal.value` (Hamiltonian
norms and level crossings, roots, classical margins of
:func:`synth.analysis.margins`; never a frequency grid alone) and has a smooth
form inside the NLP of :mod:`synth.design.nlp` (documented on each class).

==========================================  ==================================================
goal                                        requirement (exact verifier)
==========================================  ==================================================
``MaxSensitivity(M)``                       ``||S||_inf <= M`` (``loop_norms``)
``MaxControlSensitivity(K)``                ``||C S||_inf <= K``
``MaxComplementarySensitivity(T)``          ``||P C S||_inf <= T``
``RollOff(frequency, gain)``                ``|L(jw)| <= gain`` for every ``w >= frequency``
``MaxControllerGain(G)``                    ``||C||_inf <= G``
``MaxControllerBandwidth(w)``               every controller pole in ``|s| <= w``
``MinGainMargin(g, delay)``                 ``L e^{-s delay}`` stable for every gain in ``[1/g, g]``
``MinPhaseMargin(deg, delay)``              ``|phase margin|`` of ``L e^{-s delay}`` at every gain crossover
``WeightedBound(signal, num, den)``         ``||W X||_inf <= 1``, ``X`` in ``S, T, KS, L``
``MinDecayRate(rate)``                      every closed-loop root at zero delay has ``Re s <= -rate``
``MinDamping(zeta)``                        every complex closed-loop root has damping ``>= zeta``
==========================================  ==================================================

The closed-loop bounds share one smooth form (see :mod:`synth.design.nlp`):
``|W(jw) N_X(jw)|^2 <= |1 + L(jw)|^2`` with ``N_S = 1``, ``N_T = L``,
``N_KS = C`` (``N_L = L (1 + L)``: the open loop itself), a plain bound ``b``
being the weight ``W = 1/b``.  Every goal is validated on construction
(:class:`~synth.errors.InvalidSystemError` naming the goal and the field);
:func:`goals_from_table` reads the typed ``[design.goals]`` table of a problem
file and :func:`goals_to_table` writes it back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from typing import TYPE_CHECKING

from ..core.exact import hurwitz_polynomial
from ..errors import InvalidSystemError

if TYPE_CHECKING:  # the goals are built by DesignSettings without loading python-control
    from ..lti import Rational

__all__ = [
    "Goal", "GoalCheck", "MaxSensitivity", "MaxControlSensitivity", "MaxComplementarySensitivity",
    "RollOff", "MaxControllerGain", "MaxControllerBandwidth", "MinGainMargin", "MinPhaseMargin",
    "WeightedBound", "MinDecayRate", "MinDamping", "LoopFigures", "GOAL_KEYS", "SIGNALS", "goals_from_table",
    "goals_to_table",
    "sup_magnitude", "closed_loop_rational", "quadratic_in_disk", "closed_loop_roots", "decay_rate", "damping",
    "ACTIVE_RTOL",
]

#: Signals a :class:`WeightedBound` can weigh.
SIGNALS = ("S", "T", "KS", "L")
#: A goal is reported active when its value is within this relative distance of its bound.
ACTIVE_RTOL = 1e-3
#: Relative tolerance of the exact checks (rounding of the Hamiltonian norms).
CHECK_RTOL = 1e-9


def _bad(goal: str, name: str, expected: str, value: Any) -> InvalidSystemError:
    return InvalidSystemError(f"goal {goal}: {name!r} must be {expected}, got {value!r}")


def _positive(goal: str, name: str, v: Any, *, lo: float = 0.0, hi: float = math.inf, open_lo: bool = True) -> float:
    ok_type = (isinstance(v, (int, float)) and not isinstance(v, bool)) or (
        type(v).__module__ == "numpy" and getattr(getattr(v, "dtype", None), "kind", "") in "iuf")
    if not ok_type:
        raise _bad(goal, name, "a finite number", v)
    f = float(v)
    if not math.isfinite(f) or (f <= lo if open_lo else f < lo) or f > hi:
        rng = f"{'>' if open_lo else '>='} {lo:g}" + (f" and <= {hi:g}" if math.isfinite(hi) else "")
        raise _bad(goal, name, f"a finite number {rng}", v)
    return f


def _coefficients(goal: str, name: str, v: Any) -> tuple[float, ...]:
    if isinstance(v, (str, bytes)) or not isinstance(v, Sequence) or len(v) == 0:
        raise _bad(goal, name, "a non-empty list of numbers", v)
    out = tuple(_positive(goal, f"{name}[{i}]", c, lo=-math.inf) for i, c in enumerate(v))
    if not any(out):
        raise _bad(goal, name, "a list with a nonzero coefficient", v)
    return out


@dataclass(frozen=True, kw_only=True)
class GoalCheck:
    """The exact check of one goal on one loop.

    Attributes
    ----------
    goal : str
        The goal, as its table key and arguments (``"max_control_sensitivity <= 1000"``).
    value : float
        The exact figure the goal bounds.
    bound : float
        The bound.
    met : bool
        The goal holds (to the relative rounding tolerance of the exact checks).
    active : bool
        The value is within ``ACTIVE_RTOL`` of the bound (the goal binds at the optimum).
    """

    goal: str
    value: float
    bound: float
    met: bool
    active: bool

    def to_dict(self) -> dict:
        return {"goal": self.goal, "value": self.value, "bound": self.bound, "met": self.met,
                "active": self.active}


# ----------------------------------------------------------------------------
# exact figures
# ----------------------------------------------------------------------------

def _grid_for(G: Rational, w_from: float) -> np.ndarray:
    mags = np.abs(np.concatenate([G.poles(), G.zeros()]))
    mags = mags[mags > 0]
    lo = math.log10(mags.min()) - 3 if mags.size else -3.0
    hi = math.log10(mags.max()) + 3 if mags.size else 3.0
    if w_from > 0:
        lo = max(lo, math.log10(w_from))
        hi = max(hi, lo + 2)
    w = np.logspace(lo, hi, int(80 * (hi - lo)) + 2)
    return np.union1d(w, [w_from]) if w_from > 0 else np.union1d(w, [0.0])


def _polish_max(G: Rational, a: float, b: float) -> tuple[float, float]:
    import scipy.optimize as sopt

    f = lambda q: -float(np.abs(G.freqresp(np.array([q])))[0])  # noqa: E731
    r = sopt.minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": 1e-13 * max(b, 1e-300)})
    return float(-r.fun), float(r.x)


def sup_magnitude(G: Rational, w_from: float = 0.0) -> tuple[float, float]:
    """``(sup_{w >= w_from} |G(jw)|, where)`` of a proper rational ``G``, certified exactly.

    Candidates are ``|G(j w_from)|``, ``|G(inf)|`` and the local maxima of a
    dense grid (polished by a bounded scalar search); the value is then
    certified by the level crossings of ``|G| = value (1 + 1e-9)`` (imaginary
    eigenvalues of a Hamiltonian, :meth:`synth.loop.Loop.level_crossings`): a
    crossing above ``w_from`` means a peak the grid missed, which is searched
    between the crossings and the check repeated.  Works for unstable ``G``
    (an ``L``-infinity norm); poles on the imaginary axis at or above
    ``w_from`` give ``inf``.

    Parameters
    ----------
    G : SystemLike
        A proper system.
    w_from : float
        Lower end of the frequency range (rad/s, ``>= 0``).

    Returns
    -------
    tuple of float
        The supremum and a frequency where it is attained (``inf`` for the
        high-frequency limit).
    """
    from ..loop import as_loop
    from ..lti import as_rational

    G = as_rational(G, "system")  # series() returns python-control objects
    poles = G.poles()
    axis = poles[np.abs(poles.real) <= 1e-12 * np.abs(poles)]
    if axis.size and np.any(np.abs(axis.imag) >= w_from * (1 - 1e-12)):
        return math.inf, float(np.min(np.abs(axis.imag)))
    g_inf = abs(G.high_frequency_gain)
    best, where = g_inf, math.inf
    v0 = float(np.abs(G.freqresp(np.array([w_from])))[0])
    if v0 > best:
        best, where = v0, w_from
    w = _grid_for(G, w_from)
    w = w[w >= w_from]
    v = np.abs(G.freqresp(w))
    inner = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])) + 1
    for i in inner:
        if v[i] < 0.5 * best:
            continue
        p, q = _polish_max(G, w[i - 1], w[i + 1])
        if p > best:
            best, where = p, q
    if best == 0.0:
        return 0.0, math.inf
    for _ in range(8):
        level = best * (1 + CHECK_RTOL)
        loop = as_loop(G.scaled(1.0 / level))
        wc = loop.level_crossings(1.0)
        wc = wc[wc > w_from]
        if wc.size == 0:
            break
        edges = np.concatenate([[w_from], wc, [wc[-1] * 10 + 1]])
        improved = False
        for a, b in zip(edges[:-1], edges[1:]):
            if b <= a:
                continue
            p, q = _polish_max(G, a, b)
            if p > best:
                best, where, improved = p, q, True
        if not improved:
            break
    return best, where


def closed_loop_rational(P: Rational, C: Rational, signal: str) -> Rational:
    """``S``, ``T``, ``KS`` or ``L`` of the loop ``P C`` as a rational (polynomial products, full degree).

    Parameters
    ----------
    P, C : Rational
        Plant and controller.
    signal : {"S", "T", "KS", "L"}
        The closed-loop map.

    Returns
    -------
    Rational
    """
    from .scaling import structural_rational

    nl = np.polymul(P.num, C.num)
    dl = np.polymul(P.den, C.den)
    phi = np.polyadd(dl, nl)
    if signal == "S":
        return structural_rational(dl, phi)
    if signal == "T":
        return structural_rational(nl, phi)
    if signal == "KS":
        return structural_rational(np.polymul(C.num, P.den), phi)
    if signal == "L":
        return structural_rational(nl, dl)
    raise InvalidSystemError(f"unknown signal {signal!r}; choose one of {', '.join(SIGNALS)}")


def quadratic_in_disk(a: float, b: float, radius: float) -> bool:
    """Both roots of ``s^2 + a s + b`` (``a, b > 0``) lie in the closed disk ``|s| <= radius``.

    Complex roots have ``|s|^2 = b``; real ones (both negative) are ``-t``
    with ``t`` the roots of ``q(t) = t^2 - a t + b``, which lie in
    ``[0, radius]`` iff the vertex ``a / 2 <= radius`` and ``q(radius) >= 0``.
    So the test is ``b <= radius^2``, ``a <= 2 radius`` and
    ``radius^2 - a radius + b >= 0``.  For the factor
    ``(s / wq)^2 + 2 zeta (s / wq) + 1`` (``a = 2 zeta wq``, ``b = wq^2``) this
    is ``wq <= radius`` and ``zeta <= cosh(ln(radius / wq))``: the smooth form
    the NLP imposes on the log parameters.

    Parameters
    ----------
    a, b : float
        The coefficients.
    radius : float
        The disk's radius.

    Returns
    -------
    bool
    """
    return b <= radius * radius and a <= 2 * radius and radius * radius - a * radius + b >= 0


def closed_loop_roots(P: Rational, C: Rational) -> np.ndarray:
    """Roots of the closed-loop characteristic polynomial ``D_P D_C + N_P N_C`` at zero delay (rad/s).

    The polynomial is rewritten in the loop's own frequency unit ``sigma = s /
    w0`` (``w0`` the characteristic frequency of ``L = P C``: the geometric mean
    of its smallest and largest nonzero pole/zero magnitude), its
    coefficients scaled to a largest magnitude of 1, and its roots computed
    by :func:`numpy.roots` (companion eigenvalues) and scaled back by ``w0``:
    rescaling time or gain leaves the roots' pattern unchanged.

    Parameters
    ----------
    P, C : Rational
        Plant and controller.

    Returns
    -------
    numpy.ndarray
        The roots (complex, rad/s).
    """
    from ..loop import as_loop

    L = closed_loop_rational(P, C, "L")
    phi = np.polyadd(np.asarray(L.den, float), np.asarray(L.num, float))
    n = len(phi) - 1
    if n <= 0:
        return np.zeros(0, complex)
    w0 = float(as_loop(L).characteristic_frequency)
    if not (math.isfinite(w0) and w0 > 0):
        w0 = 1.0
    logs = np.arange(n, -1, -1) * math.log(w0)  # phi(w0 sigma): c_k w0^(n-k)
    mags = np.abs(phi)
    with np.errstate(divide="ignore"):
        lg = np.where(mags > 0, np.log(np.where(mags > 0, mags, 1.0)) + logs, -np.inf)
    top = np.max(lg)
    scaled = np.where(mags > 0, np.sign(phi) * np.exp(lg - top), 0.0)
    return np.roots(scaled) * w0


def decay_rate(roots: np.ndarray) -> float:
    """``-max Re(root)``: the decay rate of the slowest closed-loop mode (rad/s; ``inf`` without roots).

    Parameters
    ----------
    roots : numpy.ndarray
        The closed-loop roots.
    """
    roots = np.asarray(roots, complex)
    return float(-np.max(roots.real)) if roots.size else math.inf


def damping(roots: np.ndarray) -> float:
    """The smallest damping ``-Re r / |r|`` over the complex roots (1 without complex roots).

    A root counts as complex when ``|Im r| > 1e-9 |r|`` (a real double root
    split by rounding has damping 1 to that precision anyway).  Unstable
    complex roots give a negative damping.

    Parameters
    ----------
    roots : numpy.ndarray
        The closed-loop roots.
    """
    roots = np.asarray(roots, complex)
    cplx = roots[np.abs(roots.imag) > 1e-9 * np.abs(roots)]
    if cplx.size == 0:
        return 1.0
    return float(np.min(-cplx.real / np.abs(cplx)))


class LoopFigures:
    """Lazily computed exact figures of the loop of ``P`` and ``C`` (shared by the goals checked on it).

    Parameters
    ----------
    plant, controller : Rational
        The plant and the controller (physical or normalized units, consistently).
    """

    def __init__(self, plant: Rational, controller: Rational):
        self.P, self.C = plant, controller
        self._cache: dict = {}

    def _get(self, key, fun):
        if key not in self._cache:
            self._cache[key] = fun()
        return self._cache[key]

    def norms(self):
        """:func:`synth.analysis.loop_norms` of the loop."""
        from ..analysis import loop_norms

        return self._get("norms", lambda: loop_norms(self.P, self.C))

    def norm(self, name: str) -> float:
        """One figure of :func:`synth.analysis.loop_norms` (computed alone unless every norm is known).

        Parameters
        ----------
        name : {"sensitivity", "complementary_sensitivity", "control_sensitivity", "controller"}
            The norm.
        """
        from ..analysis import loop_norms

        if "norms" in self._cache:
            return getattr(self._cache["norms"], name)
        return self._get(("norm", name), lambda: getattr(loop_norms(self.P, self.C, only=(name,)), name))

    def margins(self, delay: float = 0.0):
        """:func:`synth.analysis.margins` of ``L e^{-s delay}``.

        Parameters
        ----------
        delay : float
            The delay (s).
        """
        from ..analysis import margins

        return self._get(("margins", delay), lambda: margins(self.loop(), delay))

    def loop(self) -> Rational:
        """``L = P C`` (full degree)."""
        return self._get("loop", lambda: closed_loop_rational(self.P, self.C, "L"))

    def stable(self) -> bool:
        """Closed loop stable at zero delay."""
        from ..loop import as_loop

        return self._get("stable", lambda: as_loop(self.loop()).unstable_count() == 0)

    def weighted(self, signal: str, num: tuple, den: tuple) -> float:
        """``||W X||_inf`` (``inf`` when ``X`` is a closed-loop map of an unstable loop).

        Parameters
        ----------
        signal : {"S", "T", "KS", "L"}
            The map.
        num, den : tuple of float
            The weight.
        """
        def compute():
            if signal != "L" and not self.stable():
                return math.inf
            from ..lti import Rational, series

            X = closed_loop_rational(self.P, self.C, signal)
            return sup_magnitude(series(Rational(np.array(num, float) / den[0], np.array(den, float) / den[0]), X))[0]

        return self._get(("weighted", signal, num, den), compute)

    def closed_loop_roots(self) -> np.ndarray:
        """The closed-loop roots at zero delay (:func:`closed_loop_roots`, rad/s)."""
        return self._get("closed_loop_roots", lambda: closed_loop_roots(self.P, self.C))

    def rolloff(self, frequency: float) -> float:
        """``sup_{w >= frequency} |L(jw)|``.

        Parameters
        ----------
        frequency : float
            Lower end of the band (rad/s).
        """
        return self._get(("rolloff", frequency), lambda: sup_magnitude(self.loop(), frequency)[0])


# ----------------------------------------------------------------------------
# the goals
# ----------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class Goal:
    """Base of the goals: an exact figure of the loop and a bound on it.

    Subclasses define :meth:`value`, :attr:`bound`, :attr:`upper` (the value
    must stay at or below the bound) and :attr:`key` (the ``[design.goals]``
    key).
    """

    key = ""
    upper = True

    @property
    def bound(self) -> float:
        """The bound the figure is compared with."""
        raise NotImplementedError

    def value(self, figures: LoopFigures) -> float:
        """The exact figure on a loop.

        Parameters
        ----------
        figures : LoopFigures
            The loop's figures.

        Returns
        -------
        float
        """
        raise NotImplementedError

    def normalized(self, w0: float) -> "Goal":
        """The same goal for the loop in normalized frequency ``sigma = s / w0`` (delays times ``w0``).

        Parameters
        ----------
        w0 : float
            The frequency scale (rad/s).

        Returns
        -------
        Goal
        """
        return self

    def loosened(self, factor: float) -> "Goal":
        """The goal with its upper bound multiplied by ``factor`` (lower bounds unchanged; the homotopy).

        Parameters
        ----------
        factor : float
            The factor (>= 1 loosens).

        Returns
        -------
        Goal
        """
        if isinstance(self, _NormBound) and not isinstance(self, MaxControllerBandwidth):
            return type(self)(self.limit * factor)
        if isinstance(self, RollOff):
            return RollOff(self.frequency, self.gain * factor)
        if isinstance(self, WeightedBound):
            return WeightedBound(self.signal, tuple(c / factor for c in self.num), self.den)
        return self

    def describe(self) -> str:
        """One line: the key, the relation and the bound."""
        return f"{self.key} {'<=' if self.upper else '>='} {self.bound:g}"

    def violation(self, value: float) -> float:
        """``ln`` of how far ``value`` is past the bound (0 when met).

        Parameters
        ----------
        value : float
            The goal's figure.

        Returns
        -------
        float
        """
        b = self.bound
        if self.upper:
            return 0.0 if value <= b * (1 + CHECK_RTOL) else (math.inf if not math.isfinite(value) else math.log(value / b))
        if value >= b * (1 - CHECK_RTOL):
            return 0.0
        return math.inf if value <= 0 else math.log(b / value)

    def check(self, figures: LoopFigures) -> GoalCheck:
        """The exact check of this goal.

        Parameters
        ----------
        figures : LoopFigures
            The loop's figures.

        Returns
        -------
        GoalCheck
        """
        v = float(self.value(figures))
        b = self.bound
        met = self.violation(v) == 0.0
        active = math.isfinite(v) and abs(v - b) <= ACTIVE_RTOL * abs(b)
        return GoalCheck(goal=self.describe(), value=v, bound=b, met=met, active=active)

    def to_table(self) -> dict:
        """The goal as ``{key: value}`` of a ``[design.goals]`` table."""
        raise NotImplementedError


@dataclass(frozen=True)
class _NormBound(Goal):
    limit: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "limit", _positive(type(self).__name__, "limit", self.limit))

    @property
    def bound(self) -> float:
        return self.limit

    def to_table(self) -> dict:
        return {self.key: self.limit}


@dataclass(frozen=True)
class MaxSensitivity(_NormBound):
    """``||S||_inf <= limit``, ``S = 1 / (1 + P C)``.

    NLP form: grid rows and tracked local maxima of ``|S|`` with
    ``|1 + L(jw)|^2 >= 1 / limit^2`` (the engine's original bound).

    Parameters
    ----------
    limit : float
        The bound ``M > 0`` (a bound at or below the Nevanlinna-Pick floor is infeasible).
    """

    key = "max_sensitivity"
    signal = "S"

    def value(self, figures: LoopFigures) -> float:
        return figures.norms().sensitivity


@dataclass(frozen=True)
class MaxControlSensitivity(_NormBound):
    """``||C S||_inf <= limit`` (control effort per unit reference or noise).

    NLP form: ``|C(jw)|^2 <= limit^2 |1 + L(jw)|^2`` on grid rows where
    ``|C S|`` exceeds a third of the bound, plus tracked local maxima of
    ``|C S|^2`` (frequency variables with zero log-slope).

    Parameters
    ----------
    limit : float
        The bound (Glover's floor ``1 / sigma_min`` of the mirrored antistable part is the infimum).
    """

    key = "max_control_sensitivity"
    signal = "KS"

    def value(self, figures: LoopFigures) -> float:
        return figures.norm("control_sensitivity")


@dataclass(frozen=True)
class MaxComplementarySensitivity(_NormBound):
    """``||P C S||_inf <= limit``.

    NLP form: ``|L(jw)|^2 <= limit^2 |1 + L(jw)|^2`` on grid rows and tracked maxima.

    Parameters
    ----------
    limit : float
        The bound (the Nevanlinna-Pick floor with ``T(p) = 1``, ``T(z) = 0`` is the infimum).
    """

    key = "max_complementary_sensitivity"
    signal = "T"

    def value(self, figures: LoopFigures) -> float:
        return figures.norm("complementary_sensitivity")


@dataclass(frozen=True)
class MaxControllerGain(_NormBound):
    """``||C||_inf <= limit`` (the controller's peak gain, ``|C(inf)|`` included).

    NLP form: ``|C(jw)|^2 <= limit^2`` on grid rows where ``|C|`` exceeds a
    third of the bound, at the top of the grid, plus tracked local maxima of ``|C|``.

    Parameters
    ----------
    limit : float
        The bound.
    """

    key = "max_controller_gain"

    def value(self, figures: LoopFigures) -> float:
        return figures.norm("controller")


@dataclass(frozen=True)
class MaxControllerBandwidth(_NormBound):
    """Every controller pole in ``|s| <= limit`` (rad/s), so it can be discretized.

    Exact check: the largest pole magnitude of ``C``.  NLP form: smooth
    constraints on the parameterization's pole parameters (see
    :func:`quadratic_in_disk`): ``ln wq <= ln limit`` and
    ``ln zeta <= ln cosh(ln(limit / wq))`` per quadratic factor, bounds on the
    log pole parameters of first-order factors (``leadlag``, ``pid``).

    Parameters
    ----------
    limit : float
        The radius (rad/s); for a sample rate ``fs`` a tenth of ``2 pi fs`` is a common choice.
    """

    key = "max_controller_bandwidth"

    def value(self, figures: LoopFigures) -> float:
        return figures.norms().controller_pole_magnitude

    def normalized(self, w0: float) -> "Goal":
        return MaxControllerBandwidth(self.limit / w0)


@dataclass(frozen=True)
class RollOff(Goal):
    """``|L(jw)| <= gain`` for every ``w >= frequency``.

    Exact check: :func:`sup_magnitude` of ``L`` above ``frequency`` (the value
    at ``frequency``, at infinity and between the level crossings of
    ``|L| = gain``).  NLP form: grid rows ``|L|^2 <= gain^2`` on ``w >= frequency``
    plus tracked local maxima of ``|L|`` there.

    Parameters
    ----------
    frequency : float
        Lower end of the band (rad/s, > 0).
    gain : float
        The bound on ``|L|`` there (> 0).
    """

    key = "rolloff"
    frequency: float
    gain: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "frequency", _positive("RollOff", "frequency", self.frequency))
        object.__setattr__(self, "gain", _positive("RollOff", "gain", self.gain))

    @property
    def bound(self) -> float:
        return self.gain

    def value(self, figures: LoopFigures) -> float:
        return figures.rolloff(self.frequency)

    def normalized(self, w0: float) -> "Goal":
        return RollOff(self.frequency / w0, self.gain)

    def describe(self) -> str:
        return f"rolloff |L| <= {self.gain:g} for w >= {self.frequency:g} rad/s"

    def to_table(self) -> dict:
        return {"rolloff": {"frequency": self.frequency, "gain": self.gain}}


@dataclass(frozen=True)
class MinGainMargin(Goal):
    """``L e^{-s delay}`` stays stable for every loop gain in ``[1/margin, margin]``.

    Exact check: the phase crossovers of :func:`synth.analysis.margins` at
    ``delay``; the figure is ``min_i max(g_i, 1/g_i)`` over the gain margins
    ``g_i`` there (``0`` when the loop is unstable at that delay, ``inf``
    without phase crossover).  NLP form: every exact phase crossover ``w_k``
    becomes a tracked frequency ``v_k`` with ``arg(-L(jv_k) e^{-j v_k delay}) = 0``
    and ``ln |L(jv_k)|`` kept on its side of 0 by ``ln margin`` (the crossing
    at ``w = 0``, where ``L(0)`` is real, a row without variable); see
    :meth:`synth.design.local.LocalProblem.phase_crossover_rows`.

    Parameters
    ----------
    margin : float
        The gain factor (> 1).
    delay : float
        The nominal delay (s, >= 0).
    """

    key = "min_gain_margin"
    upper = False
    margin: float
    delay: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "margin", _positive("MinGainMargin", "margin", self.margin, lo=1.0))
        object.__setattr__(self, "delay", _positive("MinGainMargin", "delay", self.delay, open_lo=False))

    @property
    def bound(self) -> float:
        return self.margin

    def value(self, figures: LoopFigures) -> float:
        m = figures.margins(self.delay)
        if not m.stable:
            return 0.0
        gms = [max(g, 1.0 / g) for g in m.gain_margins if g > 0]
        return min(gms) if gms else math.inf

    def normalized(self, w0: float) -> "Goal":
        return MinGainMargin(self.margin, self.delay * w0)

    def describe(self) -> str:
        return f"min_gain_margin >= {self.margin:g} at delay {self.delay:g} s"

    def to_table(self) -> dict:
        return {"min_gain_margin": self.margin, "nominal_delay": self.delay}


@dataclass(frozen=True)
class MinPhaseMargin(Goal):
    """Phase margin of ``L e^{-s delay}`` at least ``degrees`` at every gain crossover.

    Exact check: the gain crossovers of :func:`synth.analysis.margins` at
    ``delay`` (Hamiltonian level crossings); the figure is the smallest
    ``|phase margin|`` (``0`` when unstable at that delay, ``180`` without
    crossover).  NLP form: at each tracked crossover ``w_k`` the row
    ``degrees <= psi(w_k) - w_k delay <= 360 - degrees`` (radians in the NLP).

    Parameters
    ----------
    degrees : float
        The margin (degrees, in (0, 180)).
    delay : float
        The nominal delay (s, >= 0).
    """

    key = "min_phase_margin"
    upper = False
    degrees: float
    delay: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "degrees", _positive("MinPhaseMargin", "degrees", self.degrees, hi=179.999))
        object.__setattr__(self, "delay", _positive("MinPhaseMargin", "delay", self.delay, open_lo=False))

    @property
    def bound(self) -> float:
        return self.degrees

    def value(self, figures: LoopFigures) -> float:
        m = figures.margins(self.delay)
        if not m.stable:
            return 0.0
        return min((abs(p) for p in m.phase_margins_deg), default=180.0)

    def normalized(self, w0: float) -> "Goal":
        return MinPhaseMargin(self.degrees, self.delay * w0)

    def describe(self) -> str:
        return f"min_phase_margin >= {self.degrees:g} deg at delay {self.delay:g} s"

    def to_table(self) -> dict:
        return {"min_phase_margin": self.degrees, "nominal_delay": self.delay}


@dataclass(frozen=True)
class WeightedBound(Goal):
    """``||W X||_inf <= 1`` for ``X`` in ``S``, ``T``, ``KS`` or ``L`` and a stable proper weight ``W = num / den``.

    Exact check: :func:`sup_magnitude` of ``W X``.  NLP form: grid rows
    ``|W N_X|^2 <= |1 + L|^2`` (``N_S = 1``, ``N_T = L``, ``N_KS = C``,
    ``N_L = L (1 + L)``) plus tracked local maxima of ``|W X|^2``.

    Parameters
    ----------
    signal : {"S", "T", "KS", "L"}
        The weighted map.
    num, den : sequence of float
        The weight's coefficients (highest power first); ``den`` must be
        Hurwitz and ``deg num <= deg den``.
    """

    key = "weighted"
    signal: str
    num: tuple = field(default=(1.0,))
    den: tuple = field(default=(1.0,))

    def __post_init__(self) -> None:
        if not isinstance(self.signal, str) or self.signal not in SIGNALS:
            raise _bad("WeightedBound", "signal", "one of " + ", ".join(SIGNALS), self.signal)
        num = _coefficients("WeightedBound", "num", self.num)
        den = _coefficients("WeightedBound", "den", self.den)
        num = tuple(np.trim_zeros(np.array(num), "f").tolist())
        den = tuple(np.trim_zeros(np.array(den), "f").tolist())
        if len(num) > len(den):
            raise _bad("WeightedBound", "num", "of degree at most that of den (a proper weight)", list(self.num))
        if not den or not hurwitz_polynomial(den):  # exact (Routh in integers), not from computed roots
            raise _bad("WeightedBound", "den", "a Hurwitz polynomial (a stable weight)", list(self.den))
        object.__setattr__(self, "num", num)
        object.__setattr__(self, "den", den)

    @property
    def bound(self) -> float:
        return 1.0

    def value(self, figures: LoopFigures) -> float:
        return figures.weighted(self.signal, self.num, self.den)

    def weight(self) -> Rational:
        """``W`` as a :class:`~synth.lti.Rational`."""
        from ..lti import Rational

        d0 = self.den[0]
        return Rational(np.array(self.num) / d0, np.array(self.den) / d0)

    def normalized(self, w0: float) -> "Goal":
        def scale(c):
            n = len(c) - 1
            return tuple(float(v) * w0 ** (n - i) for i, v in enumerate(c))

        num, den = scale(self.num), scale(self.den)
        # the same relative degree: W~(sigma) = W(w0 sigma) = num~/den~ after padding
        k = len(self.den) - len(self.num)
        num = scale((0.0,) * k + tuple(self.num))[k:] if k else num
        lead = max(abs(v) for v in den)
        return WeightedBound(self.signal, tuple(v / lead for v in num), tuple(v / lead for v in den))

    def describe(self) -> str:
        return f"weighted ||W {self.signal}|| <= 1 (W = {list(self.num)}/{list(self.den)})"

    def to_table(self) -> dict:
        return {"weighted": [{"signal": self.signal, "num": list(self.num), "den": list(self.den)}]}


@dataclass(frozen=True)
class MinDecayRate(Goal):
    """Every closed-loop root of the delay-free loop has ``Re s <= -rate`` (rad/s).

    Exact check: :func:`decay_rate` of :func:`closed_loop_roots` (the slowest
    mode's decay rate; negative when the loop is unstable).  NLP form, per
    plant block, on the closed-loop pole variables ``y`` (``sigma = s / w0``,
    ``a = rate / w0``): a real factor ``sigma + e^{y_c}`` needs
    ``y_c >= ln a`` (a bound); a quadratic ``sigma^2 + A sigma + B`` has both
    roots (complex or real) in ``Re sigma <= -a`` iff the shifted polynomial
    ``t^2 + (A - 2a) t + (a^2 - a A + B)`` (``t = sigma + a``) has
    nonnegative coefficients, i.e. ``e^{y_a} >= 2a`` and
    ``a^2 - a e^{y_a} + e^{y_b} >= 0`` (rows).

    Parameters
    ----------
    rate : float
        The minimum decay rate (rad/s, > 0); the slowest time constant is at most ``1 / rate``.
    """

    key = "min_decay_rate"
    upper = False
    rate: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", _positive("MinDecayRate", "rate", self.rate))

    @property
    def bound(self) -> float:
        return self.rate

    def value(self, figures: LoopFigures) -> float:
        return decay_rate(figures.closed_loop_roots())

    def normalized(self, w0: float) -> "Goal":
        return MinDecayRate(self.rate / w0)

    def describe(self) -> str:
        return f"min_decay_rate >= {self.rate:g} rad/s"

    def to_table(self) -> dict:
        return {"min_decay_rate": self.rate}


@dataclass(frozen=True)
class MinDamping(Goal):
    """Every complex closed-loop root of the delay-free loop has damping ``-Re s / |s| >= zeta``.

    Exact check: :func:`damping` of :func:`closed_loop_roots` (1 without
    complex roots, negative when a complex pair is unstable).  NLP form: per
    quadratic factor ``sigma^2 + e^{y_a} sigma + e^{y_b}`` the row
    ``y_a >= ln(2 zeta) + y_b / 2`` (``A >= 2 zeta sqrt(B)``; a quadratic
    with real roots has ``A >= 2 sqrt(B)`` and meets it for any ``zeta <= 1``).
    Real factors are unconstrained.  Scale-free: no normalization.

    Parameters
    ----------
    zeta : float
        The minimum damping ratio, in ``(0, 1]``.
    """

    key = "min_damping"
    upper = False
    zeta: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "zeta", _positive("MinDamping", "zeta", self.zeta, hi=1.0))

    @property
    def bound(self) -> float:
        return self.zeta

    def value(self, figures: LoopFigures) -> float:
        r = figures.closed_loop_roots()
        if r.size and np.max(r.real) >= 0 and not np.any(np.abs(r.imag) > 1e-9 * np.abs(r)):
            return 0.0  # an unstable real root: no damping to speak of, the goal fails
        return damping(r)

    def describe(self) -> str:
        return f"min_damping >= {self.zeta:g}"

    def to_table(self) -> dict:
        return {"min_damping": self.zeta}


# ----------------------------------------------------------------------------
# the [design.goals] table
# ----------------------------------------------------------------------------

#: Keys of the ``[design.goals]`` table.
GOAL_KEYS = ("max_sensitivity", "max_control_sensitivity", "max_complementary_sensitivity", "rolloff",
             "max_controller_gain", "max_controller_bandwidth", "min_gain_margin", "min_phase_margin",
             "nominal_delay", "weighted", "min_decay_rate", "min_damping")

_SIMPLE = {"max_sensitivity": MaxSensitivity, "max_control_sensitivity": MaxControlSensitivity,
           "max_complementary_sensitivity": MaxComplementarySensitivity,
           "max_controller_gain": MaxControllerGain, "max_controller_bandwidth": MaxControllerBandwidth,
           "min_decay_rate": MinDecayRate, "min_damping": MinDamping}


def goals_from_table(table: Mapping[str, Any]) -> tuple[Goal, ...]:
    """Goals from a ``[design.goals]`` table (typed and validated; unknown keys refused).

    Parameters
    ----------
    table : mapping
        Keys of :data:`GOAL_KEYS`: the bounds as numbers, ``rolloff =
        {frequency =, gain =}`` (or a list of such tables), ``min_gain_margin``
        and ``min_phase_margin`` (degrees) at ``nominal_delay`` (s, default 0),
        ``weighted = [{signal =, num =, den =}, ...]``, ``min_decay_rate``
        (rad/s) and ``min_damping`` (in ``(0, 1]``) on the closed-loop roots.

    Returns
    -------
    tuple of Goal

    Raises
    ------
    InvalidSystemError
        On an unknown key or a bad value (the message names the goal and the field).
    """
    if not isinstance(table, Mapping):
        raise InvalidSystemError(f"design goals must be a table, got {type(table).__name__}")
    unknown = sorted(set(table) - set(GOAL_KEYS))
    if unknown:
        raise InvalidSystemError(f"unknown goal(s) {', '.join(map(repr, unknown))}; allowed: {', '.join(GOAL_KEYS)}")
    out: list[Goal] = []
    for key, cls in _SIMPLE.items():
        if key in table:
            out.append(cls(table[key]))
    if "rolloff" in table:
        ro = table["rolloff"]
        items = ro if isinstance(ro, (list, tuple)) else [ro]
        for item in items:
            if not isinstance(item, Mapping) or set(item) != {"frequency", "gain"}:
                raise _bad("RollOff", "rolloff", "a table {frequency = ..., gain = ...}", item)
            out.append(RollOff(frequency=item["frequency"], gain=item["gain"]))
    delay = table.get("nominal_delay", 0.0)
    if "nominal_delay" in table and "min_gain_margin" not in table and "min_phase_margin" not in table:
        raise InvalidSystemError("goal nominal_delay: it applies to min_gain_margin or min_phase_margin; give one")
    if "min_gain_margin" in table:
        out.append(MinGainMargin(margin=table["min_gain_margin"], delay=delay))
    if "min_phase_margin" in table:
        out.append(MinPhaseMargin(degrees=table["min_phase_margin"], delay=delay))
    if "weighted" in table:
        ws = table["weighted"]
        if not isinstance(ws, (list, tuple)):
            ws = [ws]
        for item in ws:
            if not isinstance(item, Mapping) or not set(item) <= {"signal", "num", "den"} or "signal" not in item:
                raise _bad("WeightedBound", "weighted", "a list of tables {signal =, num =, den =}", item)
            out.append(WeightedBound(signal=item["signal"], num=tuple(item.get("num", (1.0,))),
                                     den=tuple(item.get("den", (1.0,)))))
    return tuple(out)


def goals_to_table(goals: Sequence[Goal]) -> dict:
    """The ``[design.goals]`` table of ``goals`` (inverse of :func:`goals_from_table`).

    Parameters
    ----------
    goals : sequence of Goal
        The goals (at most one of each bound kind, one nominal delay).

    Returns
    -------
    dict
    """
    out: dict = {}
    for g in goals:
        t = g.to_table()
        for k, v in t.items():
            if k in ("weighted", "rolloff"):
                v = v if isinstance(v, list) else [v]
                out[k] = out.get(k, []) + v
            else:
                out[k] = v
    if len(out.get("rolloff", [])) == 1:
        out["rolloff"] = out["rolloff"][0]
    return out
