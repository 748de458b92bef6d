"""One local problem of the multistart: exact evaluation and the trust-region loop.

:class:`LocalProblem` holds a validated plant (in normalized frequency), a
parameterization and the settings; it never changes after construction.  The
bound of a run is an argument of :meth:`LocalProblem.run`, so the homotopy in
``M`` calls it with each level in turn instead of mutating shared state, and
the solver counts (NLP solves, IPOPT iterations) come back in the
:class:`LocalRun` of each call.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import scipy.optimize as sopt

from ..analysis import delay_margin, margins, peak_sensitivity
from ..errors import InvalidSystemError, SynthError
from ..lti import Rational
from .goals import (Goal, LoopFigures, MaxComplementarySensitivity, MaxControllerBandwidth, MaxControllerGain,
                    MaxControlSensitivity, MinDamping, MinDecayRate, MinGainMargin, MinPhaseMargin, RollOff, WeightedBound,
                    closed_loop_rational, damping, decay_rate)
from .nlp import BoundRows, LoopModel, PlantBlock, Rows, roots_to_y, solve_gridded
from .parameterize import Parameterization
from .refine import dense_grid, level_frequencies, sensitivity_peaks
from .scaling import loop_of
from .settings import DesignSettings

__all__ = ["LazyPeak", "PlantEvaluation", "Evaluation", "LocalRun", "TrajectoryPoint", "LocalProblem", "TAU_CAP", "MARGIN_FLOOR"]

# In normalized time (units of 1 / w0).  The values are 10 s and 1 ms for the paper's plant
# (w0 = 2.596 rad/s), where they were tuned.
TAU_CAP = 26.0        # upper bound of the delay variable of the NLP
MARGIN_FLOOR = 2.6e-3  # margins below this are taken as this in relative tests
GOAL_SAFETY = 1e-4     # relative safety of the goal rows inside the NLP (well within ACTIVE_RTOL)


class LazyPeak:
    """``(||S||_inf, its frequency)``, computed on first use.

    An unbounded design without goals never compares peaks, so the exact
    ``||S||_inf`` of every candidate (a Hamiltonian search and its polish, the
    larger part of an evaluation on a plant set) is computed only where it is
    read: the value is the one an eager evaluation would give, just later or
    never.  Pickling (results sent back by worker processes) and comparison
    compute it first.

    Parameters
    ----------
    compute : callable, optional
        ``compute() -> (peak, frequency)``.
    value : (float, float), optional
        The value when already known.
    """

    __slots__ = ("_compute", "_value")

    def __init__(self, compute: Callable[[], tuple[float, float]] | None = None,
                 value: tuple[float, float] | None = None):
        if (compute is None) == (value is None):
            raise SynthError("LazyPeak needs exactly one of compute and value")
        self._compute = compute
        self._value = None if value is None else (float(value[0]), float(value[1]))

    def value(self) -> tuple[float, float]:
        """The pair, computed now if it was not yet."""
        if self._value is None:
            peak, w = self._compute()
            self._value, self._compute = (float(peak), float(w)), None
        return self._value

    def __reduce__(self):
        return (LazyPeak, (None, self.value()))

    def __eq__(self, other) -> bool:
        return isinstance(other, LazyPeak) and self.value() == other.value()

    def __hash__(self) -> int:
        return hash(self.value())

    def __repr__(self) -> str:
        return "LazyPeak(value={!r})".format(self.value())


class _PeakFigures:
    """``peak`` and ``peak_w`` read from the ``figures`` (:class:`LazyPeak`) of an evaluation."""

    @property
    def peak(self) -> float:
        """Exact ``||S||_inf`` (computed on first read)."""
        return self.figures.value()[0]

    @property
    def peak_w(self) -> float:
        """Frequency of the peak of ``|S|`` (computed on first read)."""
        return self.figures.value()[1]


@dataclass(frozen=True, kw_only=True)
class PlantEvaluation(_PeakFigures):
    """Exact figures of one parameter vector on one plant (normalized time units).

    Attributes
    ----------
    margin : float
        Exact delay margin (0 when unstable).
    stable : bool
        Closed loop stable at zero delay.
    crossings : tuple
        The crossings of :func:`synth.analysis.delay_margin`.
    figures : LazyPeak
        ``(peak, peak_w)``, computed when first read.
    peak : float
        Exact ``||S||_inf`` (inf when unstable).
    peak_w : float
        Frequency of the peak of ``|S|``.
    """

    margin: float
    stable: bool
    crossings: tuple
    figures: LazyPeak


@dataclass(frozen=True, kw_only=True)
class Evaluation(_PeakFigures):
    """Exact figures of one parameter vector on every plant (normalized time units).

    The aggregate figures are the worst case over the plants: ``margin`` the
    smallest margin, ``peak`` the largest ``||S||_inf``, ``stable`` every loop
    stable.  With one plant they are that plant's figures.

    Attributes
    ----------
    x : numpy.ndarray
        The parameters.
    margin : float
        Worst exact delay margin (0 when a loop is unstable).
    peak : float
        Worst exact ``||S||_inf`` (inf when a loop is unstable).
    stable : bool
        Every closed loop stable at zero delay.
    crossings : tuple
        The crossings of the plant with the worst margin.
    peak_w : float
        Frequency of the peak of ``|S|`` of the plant with the worst peak.
    figures : LazyPeak
        ``(peak, peak_w)``, computed when first read (an unbounded design
        without goals never reads them for most candidates).
    plants : tuple of PlantEvaluation
        The figures plant by plant (empty when built by hand for one plant).
    goal_values : tuple of float
        The exact value of every tuning goal other than the bound on ``||S||``
        (worst case over the plants), in the order of ``LocalProblem.goals``.
    violation : float
        Sum over those goals of ``ln`` of how far each is past its bound (0: all met).
    """

    x: np.ndarray
    margin: float
    stable: bool
    crossings: tuple
    figures: LazyPeak
    plants: tuple = ()
    goal_values: tuple = ()
    violation: float = 0.0

    def meets(self, bound: float | None) -> bool:
        """Stable, ``||S||_inf <= bound`` and every other goal met.

        Parameters
        ----------
        bound : float or None
            The bound on ``||S||_inf``.
        """
        return self.stable and (bound is None or self.peak <= bound) and self.violation == 0.0

    @classmethod
    def of_plants(cls, x: np.ndarray, plants: tuple) -> "Evaluation":
        """The worst case of per-plant figures.

        Parameters
        ----------
        x : numpy.ndarray
            The parameters.
        plants : tuple of PlantEvaluation
            Figures plant by plant (at least one).
        """
        im = min(range(len(plants)), key=lambda i: plants[i].margin)

        def worst_peak():
            ip = max(range(len(plants)), key=lambda i: plants[i].peak)
            return plants[ip].peak, plants[ip].peak_w

        return cls(x=x, margin=plants[im].margin, stable=all(p.stable for p in plants),
                   crossings=plants[im].crossings, figures=LazyPeak(worst_peak), plants=tuple(plants))

    def merit(self, bound: float | None, penalty: float) -> tuple[float, float]:
        """``(meets the bound, margin or penalized margin)``, compared lexicographically.

        Over the bound the exact penalty ``margin - penalty ln(||S|| / M)``
        decides; its weight exceeds the trade-off slope ``d margin / d ln M``
        of these designs (about 0.3 s), so a step that buys feasibility with
        margin is accepted.  Over a plant set the figures are the worst case.

        Parameters
        ----------
        bound : float or None
            The bound ``M`` on ``||S||_inf``.
        penalty : float
            Weight of the exact penalty.
        """
        if not self.stable:
            return (-math.inf, -math.inf)
        viol = (0.0 if bound is None else max(0.0, math.log(self.peak / bound))) + self.violation
        if not math.isfinite(viol):
            return (0.0, -math.inf)
        if viol == 0.0:
            return (1.0, self.margin)
        return (0.0, self.margin - penalty * viol)


@dataclass(frozen=True, kw_only=True)
class LocalRun:
    """What one trust-region run reached and what it cost.

    Attributes
    ----------
    best : Evaluation
        The last accepted point.
    rounds, nlp_solves, iterations : int
        Trust-region rounds, NLP solves and IPOPT iterations.
    kkt : bool
        The run ended at a KKT point of the NLP (no predicted gain), or with
        its trust region collapsed (no step improves the exact figures):
        locally converged, not stopped by a budget.
    trajectory : tuple of TrajectoryPoint
        Every accepted point in order (the start point excluded), with the
        counts at the moment it was accepted: a merge can cut the run where it
        joined an earlier start's optimum exactly as the run itself would have.
    joined : str
        Label of the earlier optimum the run joined (``""``: it did not; see
        the ``join`` argument of :meth:`LocalProblem.run`).
    """

    best: Evaluation
    rounds: int
    nlp_solves: int
    iterations: int
    kkt: bool
    trajectory: tuple = ()
    joined: str = ""


@dataclass(frozen=True)
class TrajectoryPoint:
    """One accepted point of a trust-region run and the run's counts when it was accepted.

    Attributes
    ----------
    best : Evaluation
        The accepted point.
    rounds, nlp_solves, iterations : int
        Rounds, NLP solves and IPOPT iterations of the run up to it.
    cpu : float
        CPU seconds of the run up to it.
    """

    best: Evaluation
    rounds: int
    nlp_solves: int
    iterations: int
    cpu: float


#: Relative padding of the closed-loop pole goals inside the NLP (the exact check has no slack).
POLE_GOAL_PAD = 1e-5
#: A missed pole goal is asked for at most this relative gain per unit trust-region radius per round.
POLE_GOAL_STEP = 0.2


class LocalProblem:
    """Exact evaluation and trust-region runs for one or several plants and one parameterization.

    With several plants the controller parameters and the certified delay are
    shared and every plant brings its own block of the NLP
    (:class:`synth.design.nlp.PlantBlock`: pole variables, tracked crossovers,
    peaks, extrema, guards and grid rows), so the run maximizes the worst-case
    margin with the bound imposed on every plant.

    Parameters
    ----------
    plant : Rational or sequence of Rational
        The validated plant, or the plants (the first is the nominal one), in
        normalized frequency (all by the same ``w0``).
    par : Parameterization
        The controller parameterization for them.
    settings : DesignSettings
        The engine's knobs (goals in physical units).
    frequency_scale : float, optional
        The ``w0`` (rad/s) the plants were normalized by; the goals are
        normalized by it (default: ``par.w0``, for plants given in physical units).
    """

    def __init__(self, plant: Rational | Sequence[Rational], par: Parameterization, settings: DesignSettings,
                 frequency_scale: float | None = None):
        self._dm, self._ps = delay_margin, peak_sensitivity
        self.plants = (plant,) if isinstance(plant, Rational) else tuple(plant)
        if not self.plants:
            raise InvalidSystemError("a design needs at least one plant")
        self.P = self.plants[0]
        self.par = par
        self.settings = settings
        self.models = tuple(LoopModel(par, P.num, P.den) for P in self.plants)
        self.model = self.models[0]
        self.kinds = np.array([k == "log" for k in par._kinds])
        self.ipopt = settings.ipopt()
        self.ipopt_round = settings.ipopt(warm=True)
        # the tuning goals other than ||S|| <= M, in normalized frequency
        w0 = par.w0 if frequency_scale is None else float(frequency_scale)
        self.goals: tuple[Goal, ...] = tuple(g.normalized(w0) for g in settings.other_goals)
        self.x_lower, self.x_upper, self.x_rows = self._bandwidth_bounds()

    def _bandwidth_bounds(self):
        """Bounds and smooth rows on the pole parameters for ``MaxControllerBandwidth``.

        ``general``/``paper``: a factor ``(s/wq)^2 + 2 zeta (s/wq) + 1`` with
        ``wq = w0 e^{x_w}``, ``zeta = e^{x_z}`` has both roots in ``|s| <= W``
        iff ``x_w <= ln(W / w0)`` and ``x_z <= ln cosh(ln(W / w0) - x_w)``
        (:func:`synth.design.goals.quadratic_in_disk`); a first-order factor
        ``x_p <= ln(W / w0)``.  ``leadlag``: every ``logp_i <= ln(W / w0)``;
        ``pid``: ``loga <= ln(W / w0)`` and ``logTf >= -ln(W / w0)``.  Frequencies
        here are normalized (``w0 = 1``).
        """
        import casadi as ca

        par = self.par
        lo, hi = par.lb.copy(), par.ub.copy()
        rows = []
        bw = [g.limit for g in self.goals if isinstance(g, MaxControllerBandwidth)]
        if not bw:
            return lo, hi, ()
        lw = math.log(min(bw))
        names = list(par.names)
        xs = ca.SX.sym("x", par.size)
        for i, nm in enumerate(names):
            if nm.startswith("logw"):
                hi[i] = min(hi[i], lw)
                j = names.index("logzeta" + nm[4:])
                rows.append((ca.Function("bw", [xs], [xs[j] - ca.log(ca.cosh(lw - xs[i]))]), -math.inf, 0.0))
            elif nm in ("logp", "loga") or (nm.startswith("logp") and par.structure == "leadlag"):
                hi[i] = min(hi[i], lw)
            elif nm == "logTf":
                lo[i] = max(lo[i], -lw)
        return lo, hi, tuple(rows)

    def G(self, w, i: int = 0):
        """``P_i(jw) F(jw)``: plant ``i`` times the fixed factor of the parameterization.

        Parameters
        ----------
        w : numpy.ndarray
            Frequencies (normalized).
        i : int
            The plant.
        """
        return self.plants[i].freqresp(w) * self.par.fixed_response(w)

    def _G(self, i: int):
        return lambda w: self.G(w, i)

    def loop_coefficients(self, x, i: int = 0):
        """Numerator and denominator coefficients of the loop of plant ``i`` at ``x``.

        Parameters
        ----------
        x : numpy.ndarray
            The parameters.
        i : int
            The plant.
        """
        cn, cd = self.par.coefficients(x)
        return np.polymul(self.plants[i].num, cn), np.polymul(self.plants[i].den, cd)

    def peaks(self, x, wg, level, w_peak=math.nan, i: int = 0):
        """Local maxima of the exact ``|S(jw)|`` of plant ``i`` at ``x`` above ``level`` (frequencies).

        Parameters
        ----------
        x : numpy.ndarray
            The parameters.
        wg : numpy.ndarray
            The frequency grid.
        level : float
            Peaks of ``|S|`` above this are returned.
        w_peak : float
            A known peak frequency to include.
        i : int
            The plant.
        """
        num, den = self.loop_coefficients(x, i)
        extra = list(level_frequencies(num, den, level)) + [w_peak]
        Sfun = lambda w: 1.0 / np.abs(1.0 + self.G(w, i) * self.par.core_response(x, w))
        return sensitivity_peaks(Sfun, wg, level, extra)

    def evaluate_plant(self, x, i: int = 0) -> PlantEvaluation:
        """Exact delay margin and ``||S||_inf`` of plant ``i`` at ``x`` (structural degrees).

        Parameters
        ----------
        x : numpy.ndarray
            The parameters.
        i : int
            The plant.
        """
        L = loop_of(self.plants[i], self.par.controller_rational(x))
        unstable = LazyPeak(value=(math.inf, math.nan))
        try:
            dm = self._dm(L)
        except InvalidSystemError:
            return PlantEvaluation(margin=0.0, stable=False, crossings=(), figures=unstable)
        if not dm.stable_at_zero:
            return PlantEvaluation(margin=0.0, stable=False, crossings=dm.crossings, figures=unstable)

        def peak():
            ps = self._ps(L)
            return ps.peak, ps.frequency

        return PlantEvaluation(margin=float(dm.margin), stable=True, crossings=dm.crossings, figures=LazyPeak(peak))

    def evaluate(self, x) -> Evaluation:
        """Exact worst-case delay margin and ``||S||_inf`` over the plants at ``x``.

        Parameters
        ----------
        x : numpy.ndarray
            The parameters.
        """
        ev = Evaluation.of_plants(x, tuple(self.evaluate_plant(x, i) for i in range(len(self.plants))))
        if not self.goals or not ev.stable:
            return ev
        C = self.par.controller_rational(x)
        figs = [LoopFigures(P, C) for P in self.plants]
        values, viol = [], 0.0
        for g in self.goals:
            vals = [g.value(f) for f in figs]
            v = max(vals) if g.upper else min(vals)
            values.append(float(v))
            viol += g.violation(v)
        return dataclasses.replace(ev, goal_values=tuple(values), violation=viol)

    def _trust_box(self, x, dx):
        """The trust region ``x +- dx`` within the bandwidth bounds (a start outside them is pulled in)."""
        lo = np.minimum(np.maximum(x - dx, self.x_lower), self.x_upper)
        return lo, np.maximum(np.minimum(x + dx, self.x_upper), lo)

    def goal_bounds(self, cur: Evaluation, wg: np.ndarray, rad: float, i: int = 0) -> tuple:
        """The NLP rows of the closed-loop goals of plant ``i`` for one round at ``cur``.

        Every goal bounding a closed-loop map (``KS``, ``T``, ``C``, roll-off,
        weighted) becomes a :class:`synth.design.nlp.BoundRows`: grid rows
        where ``|W X|`` exceeds a third of the round's level, the top of the
        grid and far above it (``|X(inf)|``), and the local maxima above
        ``peak_level`` times the level as tracked frequencies.  From a point
        over a bound the round asks for ``max(1, (1 - r/2) u)`` (``r`` the radius, at most 1) of it first
        (``u = value / bound``; continuation, like the bound on ``||S||``).

        Parameters
        ----------
        cur : Evaluation
            The current point.
        wg : numpy.ndarray
            The frequency grid (normalized).
        rad : float
            The trust-region radius.
        i : int
            The plant.

        Returns
        -------
        tuple of BoundRows
        """
        st = self.settings
        x = cur.x
        out = []
        Cg = lambda w: self.par.fixed_response(w) * self.par.core_response(x, w)  # noqa: E731
        Lf = lambda w: self.G(w, i) * Cg(w)  # noqa: E731
        for g, val in zip(self.goals, cur.goal_values or (math.nan,) * len(self.goals)):
            if isinstance(g, MaxControlSensitivity):
                kind, num, den, lower = "KS", (1.0 / g.limit,), (1.0,), 0.0
            elif isinstance(g, MaxComplementarySensitivity):
                kind, num, den, lower = "T", (1.0 / g.limit,), (1.0,), 0.0
            elif isinstance(g, MaxControllerGain):
                kind, num, den, lower = "C", (1.0 / g.limit,), (1.0,), 0.0
            elif isinstance(g, RollOff):
                kind, num, den, lower = "L", (1.0 / g.gain,), (1.0,), g.frequency
            elif isinstance(g, WeightedBound):
                kind, num, den, lower = g.signal, g.num, g.den, 0.0
            else:
                continue
            u = val / g.bound if math.isfinite(val) else 1.0
            ur = 1.0 if u <= 1.0 else max(1.0, u * (1 - 0.5 * min(rad, 1.0)))
            # a wider safety than the bound on S (whose exact peaks are kept as rows): the goal
            # rows only track the grid and polished maxima, so the exact value may lie a little above
            scale = (1 + max(st.bound_safety, GOAL_SAFETY)) / ur  # a larger weight: a tighter bound
            num = tuple(c * scale for c in num)
            W = lambda w, num=num, den=den: np.polyval(num, 1j * w) / np.polyval(den, 1j * w)  # noqa: E731

            def mag(w, kind=kind, W=W):
                Lw = Lf(w)
                X = {"S": 1.0 / (1 + Lw), "T": Lw / (1 + Lw), "KS": Cg(w) / (1 + Lw), "L": Lw, "C": Cg(w)}[kind]
                return np.abs(W(w) * X)

            wb = wg[wg >= lower] if lower > 0 else wg
            wb = np.union1d(wb, [wg[-1] * 1e2, wg[-1] * 1e4] + ([lower] if lower > 0 else []))
            mv = mag(wb)
            grid = wb[mv > 1.0 / 3.0]
            peaks = ()
            if st.track_peaks:
                peaks = tuple(w for w, _ in sensitivity_peaks(mag, wb[wb <= wg[-1]], st.peak_level, ())
                              if w > lower * (1 + 1e-9))
            out.append(BoundRows(kind=kind, num=num, den=den, grid=grid, peaks=peaks, lower=lower))
        return tuple(out)

    def guards(self, x, wg, cross_w=(), tau_hi=0.0, box=1.15, i: int = 0):
        """Rows keeping ``|L|`` of plant ``i`` on its side of 1 where a new crossover could appear.

        * every local maximum of ``|L|`` below 1 stays below ``max(0.98, (1 + |L|)/2)``
          and every local minimum above 1 above ``min(1.02, (1 + |L|)/2)``;
        * every grid frequency outside the crossover boxes (``box`` around each
          tracked crossover) where ``|L|`` is within a factor 1.5 of 1 and the
          phase would be destabilizing within ``tau_hi`` (``psi(w) < w tau_hi``)
          stays on its side by half its distance to 1 (at most 2 %): a new
          crossover pair there, born from an extremum that does not exist yet
          at the current point, would lower the margin.

        Parameters
        ----------
        x : numpy.ndarray
            The parameters.
        wg : numpy.ndarray
            The frequency grid.
        cross_w : sequence of float
            The tracked crossover frequencies.
        tau_hi : float
            Guard where the phase destabilizes within this delay.
        box : float
            Relative box around each tracked crossover left without guards.
        i : int
            The plant.

        Returns
        -------
        tuple
            ``(guards, extrema, L on the grid)``.
        """
        Lg = self.G(wg, i) * self.par.core_response(x, wg)
        mg = np.abs(Lg)
        psi = np.mod(np.angle(Lg) + math.pi, 2 * math.pi)
        cw = np.asarray([c for c in cross_w if c > 0], float)
        out = {}
        ext = []
        for k in range(1, len(wg) - 1):
            is_max = mg[k] >= mg[k - 1] and mg[k] >= mg[k + 1] and mg[k] < 1
            is_min = mg[k] <= mg[k - 1] and mg[k] <= mg[k + 1] and mg[k] > 1
            if not (is_max or is_min):
                continue
            # polish the extremum (it becomes a tracked variable of the NLP)
            sgn = -1.0 if is_max else 1.0
            f = lambda q: sgn * float(np.abs(self.G(np.array([q]), i) * self.par.core_response(x, np.array([q])))[0])
            r = sopt.minimize_scalar(f, bounds=(wg[k - 1], wg[k + 1]), method="bounded",
                                     options={"xatol": 1e-10 * wg[k + 1]})
            we, me = float(r.x), abs(float(r.fun))
            if is_max and me < 1:
                b = max(0.98, 0.5 * (1 + me))
                ext.append((we, 0.0, b * b))
            elif is_min and me > 1:
                b = min(1.02, 0.5 * (1 + me))
                ext.append((we, b * b, math.inf))
            out[k] = None
        if tau_hi > 0:
            lb = math.log(box)
            for k in np.flatnonzero((mg > 1 / 1.5) & (mg < 1.5) & (psi < wg * tau_hi)):
                if k in out or (cw.size and np.min(np.abs(np.log(wg[k] / cw))) < lb):
                    continue
                if mg[k] < 1:
                    b = max(mg[k], 1 - 0.5 * min(0.04, 1 - mg[k]))
                    out[k] = (wg[k], 0.0, b * b)
                elif mg[k] > 1:
                    b = min(mg[k], 1 + 0.5 * min(0.04, mg[k] - 1))
                    out[k] = (wg[k], b * b, math.inf)
        return tuple(out[k] for k in sorted(out) if out[k] is not None), tuple(ext), Lg

    def phase_crossover_rows(self, x, margin: float, delay: float, rad: float, i: int = 0) -> tuple:
        """The tracked phase crossovers of ``L e^{-s delay}`` of plant ``i`` for the gain-margin goal.

        Each exact phase crossover ``w_k`` (:func:`synth.analysis.margins`)
        becomes ``(w_k, side, level)``: ``|L(jw_k)|`` stays on its side of 1
        (``side``) by ``level = min(ln margin + safety, m_k + rad ln margin)``
        in ``ln |L|``, ``m_k = |ln |L(jw_k)||`` its current distance (a
        continuation from a point inside the margin; ``safety`` that of the
        other goal rows).

        Parameters
        ----------
        x : numpy.ndarray
            The parameters.
        margin : float
            The required gain margin (factor > 1).
        delay : float
            The nominal delay (normalized time).
        rad : float
            The trust-region radius.
        i : int
            The plant.

        Returns
        -------
        tuple of (float, int, float)
        """
        L = closed_loop_rational(self.plants[i], self.par.controller_rational(x), "L")
        m = margins(L, delay)
        # the goal's margin with the relative safety of the goal rows (the exact check decides)
        target = math.log(margin) + max(self.settings.bound_safety, GOAL_SAFETY)
        out = []
        for w, gmk in zip(m.phase_crossover_frequencies, m.gain_margins):
            if not (gmk > 0 and math.isfinite(gmk)):
                continue
            lnl = -math.log(gmk)  # ln |L(jw_k)|
            side = 1 if lnl > 0 else -1
            level = min(target, abs(lnl) + min(rad, 1.0) * target)
            out.append((float(w), side, float(level)))
        return tuple(out)

    def pole_goals(self, x, rad: float, i: int = 0) -> tuple:
        """The closed-loop pole goals of plant ``i`` as NLP rows on ``y``: ``("decay", a)``, ``("damping", zeta)``.

        Normalized units.  A goal the current point misses is asked for only
        as far as one trust-region round can move the pole variables (their box
        is ``y +- 2 rad``): the level is ``min(goal, current e^{1.5 rad})``, so
        the NLP stays feasible and successive rounds walk the slowest roots to
        the goal (the exact merit counts the rest as a violation).  The goal
        itself is asked for ``1 + POLE_GOAL_PAD`` times over, so IPOPT's
        feasibility tolerance does not leave the exact check a hair short.

        Parameters
        ----------
        x : numpy.ndarray
            The current parameters.
        rad : float
            The trust-region radius.
        i : int
            The plant.
        """
        out = []
        rates = [g.rate for g in self.goals if isinstance(g, MinDecayRate)]
        zetas = [g.zeta for g in self.goals if isinstance(g, MinDamping)]
        if not rates and not zetas:
            return ()
        roots = self.models[i].closed_loop_roots(x) / self.par.w0
        step = 1.0 + POLE_GOAL_STEP * min(rad, 1.0)
        pad = 1.0 + POLE_GOAL_PAD
        if rates:
            cur = decay_rate(roots)
            a = max(rates) / self.par.w0  # y is in units of par.w0 (of the normalized plant)
            out.append(("decay", a * pad if cur >= a else min(a * pad, max(cur, 1e-4) * step)))
        if zetas:
            cur = damping(roots)
            z = max(zetas)
            zp = min(z * pad, 1.0)
            out.append(("damping", zp if cur >= z else min(zp, max(cur, 1e-3) * step)))
        return tuple(out)

    def pole_variables(self, x) -> list:
        """The closed-loop pole variables ``y`` of every plant at ``x`` (``None`` where unstable).

        Parameters
        ----------
        x : numpy.ndarray
            The parameters.
        """
        return [roots_to_y(m.closed_loop_roots(x), self.par.w0) for m in self.models]

    def plant_block(self, i: int, cur: Evaluation, y: np.ndarray, wg: np.ndarray, bound: float | None,
                    rad: float, sens_keep: np.ndarray) -> tuple[PlantBlock, tuple]:
        """The NLP block of plant ``i`` for one trust-region round at ``cur``.

        Tracks the plant's crossovers, its local extrema of ``|L|`` (guards),
        its sensitivity grid rows and peaks above ``peak_level * bound``.

        Parameters
        ----------
        i : int
            The plant.
        cur : Evaluation
            The current point (worst-case figures and per-plant figures).
        y : numpy.ndarray
            The plant's current pole variables.
        wg : numpy.ndarray
            The frequency grid.
        bound : float or None
            The bound of this round (after continuation).
        rad : float
            The trust-region radius.
        sens_keep : numpy.ndarray
            Peak frequencies of earlier rejected steps kept as sensitivity rows.

        Returns
        -------
        tuple
            ``(block, extrema)``: the block without tracked extrema, and the
            extrema to add when they are used.
        """
        st = self.settings
        x = cur.x
        pe = cur.plants[i]
        cross = [(c.frequency, c.delay * c.frequency) for c in pe.crossings if c.frequency > 0]
        cbox = 1 + min(rad, st.cross_box)
        guards, extrema, Lg = self.guards(x, wg, [c[0] for c in cross],
                                          st.guard_tau * max(cur.margin, MARGIN_FLOOR), cbox, i)
        rows = Rows()
        peaks = ()
        if bound is not None:
            Sg = 1.0 / np.abs(1 + Lg)
            rows.sens_w = np.union1d(sens_keep, wg[Sg > bound / 3.0])
            if st.track_peaks:
                peaks = tuple(w for w, _ in self.peaks(x, wg, st.peak_level * bound, pe.peak_w, i))
        pms = [g for g in self.goals if isinstance(g, MinPhaseMargin)]
        pm = (math.radians(max(g.degrees for g in pms)), max(g.delay for g in pms)) if pms else None
        gms = [g for g in self.goals if isinstance(g, MinGainMargin)]
        pcs, h0 = (), 0.0
        if gms:
            gm = max(gms, key=lambda g: g.margin)
            h0 = gm.delay
            pcs = self.phase_crossover_rows(x, gm.margin, h0, rad, i)
        block = PlantBlock(model=self.models[i], G=self._G(i), y0=y, rows=rows, crossovers=tuple(cross),
                           guards=guards, peaks=peaks, y_bounds=(y - 2 * rad, y + 2 * rad),
                           bounds=self.goal_bounds(cur, wg, rad, i), phase_margin=pm,
                           phase_crossovers=pcs, gain_margin_delay=h0, pole_goals=self.pole_goals(x, rad, i))
        return block, extrema

    def run(self, x0, bound: float | None, *, max_rounds: int, time_limit: float,
            tau_cap: float | None = None, deadline: float | None = None,
            max_iterations: int | None = None, join: Callable[[Evaluation], str] | None = None) -> LocalRun:
        """Trust-region rounds from ``x0`` under ``||S||_inf <= bound`` (``None``: no bound).

        Each round solves the local NLP (:func:`synth.design.nlp.solve_gridded`,
        one block per plant) and accepts the step only if the exact worst-case
        figures improve the merit.

        Parameters
        ----------
        x0 : numpy.ndarray
            Starting parameters.
        bound : float or None
            Bound on ``||S||_inf`` of this run (on every plant).
        max_rounds : int
            Trust-region rounds.
        time_limit : float
            CPU-time budget (s): ``time.process_time`` of this process, checked
            between rounds (at least one round runs), so the budget does not
            depend on the machine's load.
        tau_cap : float, optional
            Upper bound of the delay variable (default :data:`TAU_CAP`).
        deadline : float, optional
            Wall-time cap: ``time.perf_counter()`` value after which no round
            starts (a last resort; ``None``: none).
        max_iterations : int, optional
            Budget in IPOPT iterations (summed over the rounds' NLP solves,
            checked between rounds; ``None``: none).  Unlike a time budget
            it is exactly reproducible: the same run on a loaded or an idle
            machine stops after the same round.
        join : callable, optional
            ``join(evaluation) -> label``, asked at every accepted point: a
            non-empty label (an earlier start's optimum this point has reached)
            ends the run there, locally converged (``kkt``), with
            ``LocalRun.joined`` set.

        Returns
        -------
        LocalRun
        """
        st = self.settings
        c0 = time.process_time()
        solves = iters = 0
        cur = self.evaluate(x0)
        if not cur.stable:
            return LocalRun(best=cur, rounds=0, nlp_solves=0, iterations=0, kkt=False)
        M = bound
        ys = self.pole_variables(cur.x)
        if any(y is None for y in ys):
            return LocalRun(best=cur, rounds=0, nlp_solves=0, iterations=0, kkt=False)
        cp = self.par.controller_rational(cur.x).poles()
        top = max(1e4, 10 * float(np.max(np.abs(cp))) if cp.size else 1e4)
        wg = dense_grid(self.par.w0, top, 60)
        nplants = len(self.plants)
        sens_keep = [np.zeros(0) for _ in range(nplants)]
        rad = 0.5
        rounds = 0
        kkt = False
        tau_ub = TAU_CAP if tau_cap is None else tau_cap
        merit = lambda e: e.merit(M, st.penalty)
        trajectory: list[TrajectoryPoint] = []
        joined = ""
        while rounds < max_rounds and rad > 1e-4 and (rounds == 0 or (
                (max_iterations is None or iters < max_iterations) and time.process_time() - c0 < time_limit
                and (deadline is None or time.perf_counter() < deadline))):
            rounds += 1
            x = cur.x
            Mr = None
            if M is not None:
                # continuation: from an infeasible point ask for a reachable bound first
                Mr = M if cur.peak <= M else max(M, cur.peak * (1 - 0.3 * min(rad, 1.0)))
            made = [self.plant_block(i, cur, ys[i], wg, Mr, rad, sens_keep[i]) for i in range(nplants)]
            blocks = [b for b, _ in made]
            dx = np.where(self.kinds, rad, rad * np.abs(x) + 1e-6)
            kw = dict(
                delta=0.0, max_sensitivity=None if Mr is None else Mr * (1 - st.bound_safety),
                tau_bounds=(0.0, tau_ub),
                x_bounds=self._trust_box(x, dx),
                x_rows=self.x_rows,
                crossover_box=1 + min(rad, st.cross_box),
                max_iter=st.ipopt_max_iter, peak_box=1 + min(rad, 0.5),
                ipopt_options=self.ipopt_round,
            )
            use_ext = st.track_extrema and cur.meets(M) and any(e for _, e in made)
            tau0 = min(cur.margin, tau_ub)
            if use_ext:
                sol = solve_gridded([dataclasses.replace(b, extrema=e) for b, e in made], x, tau0, **kw)
                if not sol.success:
                    # a tracked extremum of |L| can vanish (merge with its neighbour) along the
                    # step, which makes its stationarity row infeasible: solve again without
                    solves += 1
                    iters += sol.iterations
                    sol = solve_gridded(blocks, x, tau0, **kw)
            else:
                sol = solve_gridded(blocks, x, tau0, **kw)
            solves += 1
            iters += sol.iterations
            feasible_now = cur.meets(M)
            if feasible_now and sol.success and abs(sol.tau - cur.margin) <= st.stop_gain * max(cur.margin, MARGIN_FLOOR):
                kkt = True
                break  # the local model predicts no gain: a KKT point of the NLP at the exact figures
            new = self.evaluate(sol.x)
            if new.stable and M is not None:
                for i, pe in enumerate(new.plants):
                    if pe.peak > M * (1 - 1e-6) and math.isfinite(pe.peak_w):
                        sens_keep[i] = np.union1d(sens_keep[i], [pe.peak_w])
            if merit(new) > merit(cur):
                gain = merit(new)[1] - merit(cur)[1]
                cur = new
                ys2 = self.pole_variables(cur.x)
                ys = [y2 if y2 is not None else ysol for y2, ysol in zip(ys2, sol.ys)]
                rad = min(rad * 1.5, 2.0)
                if 0 <= gain < 1e-9 and merit(new)[0] == 0:
                    rad *= 0.5
                trajectory.append(TrajectoryPoint(best=cur, rounds=rounds, nlp_solves=solves, iterations=iters,
                                                  cpu=time.process_time() - c0))
                joined = join(cur) if join is not None else ""
                if joined:
                    kkt = True
                    break
            else:
                rad *= 0.5
        kkt = kkt or rad <= 1e-4
        return LocalRun(best=cur, rounds=rounds, nlp_solves=solves, iterations=iters, kkt=kkt,
                        trajectory=tuple(trajectory), joined=joined)

    def phase_one(self, rng: np.random.Generator, x0: np.ndarray | None = None,
                  tries: int = 10) -> tuple[np.ndarray | None, int, int]:
        """A point stabilizing every plant from random draws: solve the closed-loop pole equalities only.

        Parameters
        ----------
        rng : numpy.random.Generator
            The random stream of this start.
        x0 : numpy.ndarray, optional
            Start the first try at these parameters (a seed that does not
            stabilize every plant) instead of a random point.
        tries : int
            Attempts (each from a new random point after the first).

        Returns
        -------
        tuple
            ``(x or None, nlp_solves, ipopt_iterations)``.
        """
        par = self.par
        solves = iters = 0
        for t in range(tries):
            x = par.random(rng) if (x0 is None or t > 0) else np.asarray(x0, float)
            blocks = []
            for i, model in enumerate(self.models):
                roots = -par.w0 * np.exp(rng.uniform(-1.0, 2.0, model.degree))
                if x0 is not None and t == 0:
                    # from a seed: its closed-loop roots, unstable ones mirrored into the left half
                    # plane (a nearby Hurwitz target for the pole equalities)
                    r = model.closed_loop_roots(x)
                    r = -np.maximum(np.abs(r.real), 1e-3 * par.w0) + 1j * r.imag
                    if r.size == model.degree:
                        roots = r
                blocks.append(PlantBlock(model=model, G=self._G(i), y0=roots_to_y(roots, par.w0)))
            sol = solve_gridded(blocks, x, 0.0, delta=0.0, max_sensitivity=None,
                                tau_bounds=(0.0, 1.0), feasibility_only=True, max_iter=300,
                                ipopt_options=self.ipopt)
            solves += 1
            iters += sol.iterations
            if self.evaluate(sol.x).stable:
                return sol.x, solves, iters
        return None, solves, iters
