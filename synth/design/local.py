"""One local problem of the multistart: exact evaluation and the trust-region loop.

:class:`LocalProblem` holds a validated plant (in normalized frequency), a
parameterization and the settings; it never changes after construction.  The
bound of a run is an argument of :meth:`LocalProblem.run`, so the homotopy in
``M`` calls it with each level in turn instead of mutating shared state, and
the solver counts (NLP solves, IPOPT iterations) come back in the
:class:`LocalRun` of each call.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.optimize as sopt

from ..analysis import delay_margin, peak_sensitivity
from ..errors import InvalidSystemError
from ..lti import Rational
from .nlp import LoopModel, Rows, roots_to_y, solve_gridded
from .parameterize import Parameterization
from .refine import dense_grid, level_frequencies, sensitivity_peaks
from .scaling import loop_of
from .settings import DesignSettings

__all__ = ["Evaluation", "LocalRun", "LocalProblem", "TAU_CAP", "MARGIN_FLOOR"]

# In normalized time (units of 1 / w0).  The values are 10 s and 1 ms for the paper's plant
# (w0 = 2.596 rad/s), where they were tuned.
TAU_CAP = 26.0        # upper bound of the delay variable of the NLP
MARGIN_FLOOR = 2.6e-3  # margins below this are taken as this in relative tests


@dataclass(frozen=True, kw_only=True)
class Evaluation:
    """Exact figures of one parameter vector (normalized time units).

    Attributes
    ----------
    x : numpy.ndarray
        The parameters.
    margin : float
        Exact delay margin (0 when unstable).
    peak : float
        Exact ``||S||_inf`` (inf when unstable).
    stable : bool
        Closed loop stable at zero delay.
    crossings : tuple
        The crossings of :func:`synth.analysis.delay_margin`.
    peak_w : float
        Frequency of the peak of ``|S|``.
    """

    x: np.ndarray
    margin: float
    peak: float
    stable: bool
    crossings: tuple
    peak_w: float

    def merit(self, bound: float | None, penalty: float) -> tuple[float, float]:
        """``(meets the bound, margin or penalized margin)``, compared lexicographically.

        Over the bound the exact penalty ``margin - penalty ln(||S|| / M)``
        decides; its weight exceeds the trade-off slope ``d margin / d ln M``
        of these designs (about 0.3 s), so a step that buys feasibility with
        margin is accepted.
        """
        if not self.stable:
            return (-math.inf, -math.inf)
        viol = 0.0 if bound is None else max(0.0, math.log(self.peak / bound))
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
    """

    best: Evaluation
    rounds: int
    nlp_solves: int
    iterations: int
    kkt: bool


class LocalProblem:
    """Exact evaluation and trust-region runs for one plant and parameterization.

    Parameters
    ----------
    plant : Rational
        The validated plant, in normalized frequency.
    par : Parameterization
        The controller parameterization for it.
    settings : DesignSettings
        The engine's knobs.
    """

    def __init__(self, plant: Rational, par: Parameterization, settings: DesignSettings):
        self._dm, self._ps = delay_margin, peak_sensitivity
        self.P = plant
        self.par = par
        self.settings = settings
        self.model = LoopModel(par, plant.num, plant.den)
        self.kinds = np.array([k == "log" for k in par._kinds])
        self.ipopt = settings.ipopt()

    def G(self, w):
        """``P(jw) F(jw)``: the plant times the fixed factor of the parameterization."""
        return self.P.freqresp(w) * self.par.fixed_response(w)

    def loop_coefficients(self, x):
        cn, cd = self.par.coefficients(x)
        return np.polymul(self.P.num, cn), np.polymul(self.P.den, cd)

    def peaks(self, x, wg, level, w_peak=math.nan):
        """Local maxima of the exact ``|S(jw)|`` at ``x`` above ``level`` (frequencies, rad/s)."""
        num, den = self.loop_coefficients(x)
        extra = list(level_frequencies(num, den, level)) + [w_peak]
        Sfun = lambda w: 1.0 / np.abs(1.0 + self.G(w) * self.par.core_response(x, w))
        return sensitivity_peaks(Sfun, wg, level, extra)

    def evaluate(self, x) -> Evaluation:
        """Exact delay margin and ``||S||_inf`` at ``x`` (the loop built with structural degrees)."""
        L = loop_of(self.P, self.par.controller_rational(x))
        try:
            dm = self._dm(L)
        except InvalidSystemError:
            return Evaluation(x=x, margin=0.0, peak=math.inf, stable=False, crossings=(), peak_w=math.nan)
        if not dm.stable_at_zero:
            return Evaluation(x=x, margin=0.0, peak=math.inf, stable=False, crossings=dm.crossings, peak_w=math.nan)
        ps = self._ps(L)
        return Evaluation(x=x, margin=float(dm.margin), peak=float(ps.peak), stable=True,
                          crossings=dm.crossings, peak_w=float(ps.frequency))

    def guards(self, x, wg, cross_w=(), tau_hi=0.0, box=1.15):
        """Rows keeping ``|L|`` on its side of 1 where a new crossover could appear.

        * every local maximum of ``|L|`` below 1 stays below ``max(0.98, (1 + |L|)/2)``
          and every local minimum above 1 above ``min(1.02, (1 + |L|)/2)``;
        * every grid frequency outside the crossover boxes (``box`` around each
          tracked crossover) where ``|L|`` is within a factor 1.5 of 1 and the
          phase would be destabilizing within ``tau_hi`` (``psi(w) < w tau_hi``)
          stays on its side by half its distance to 1 (at most 2 %): a new
          crossover pair there, born from an extremum that does not exist yet
          at the current point, would lower the margin.
        """
        Lg = self.G(wg) * self.par.core_response(x, wg)
        mg = np.abs(Lg)
        psi = np.mod(np.angle(Lg) + math.pi, 2 * math.pi)
        cw = np.asarray([c for c in cross_w if c > 0], float)
        out = {}
        ext = []
        for i in range(1, len(wg) - 1):
            is_max = mg[i] >= mg[i - 1] and mg[i] >= mg[i + 1] and mg[i] < 1
            is_min = mg[i] <= mg[i - 1] and mg[i] <= mg[i + 1] and mg[i] > 1
            if not (is_max or is_min):
                continue
            # polish the extremum (it becomes a tracked variable of the NLP)
            sgn = -1.0 if is_max else 1.0
            f = lambda q: sgn * float(np.abs(self.G(np.array([q])) * self.par.core_response(x, np.array([q])))[0])
            r = sopt.minimize_scalar(f, bounds=(wg[i - 1], wg[i + 1]), method="bounded",
                                     options={"xatol": 1e-10 * wg[i + 1]})
            we, me = float(r.x), abs(float(r.fun))
            if is_max and me < 1:
                b = max(0.98, 0.5 * (1 + me))
                ext.append((we, 0.0, b * b))
            elif is_min and me > 1:
                b = min(1.02, 0.5 * (1 + me))
                ext.append((we, b * b, math.inf))
            out[i] = None
        if tau_hi > 0:
            lb = math.log(box)
            for i in np.flatnonzero((mg > 1 / 1.5) & (mg < 1.5) & (psi < wg * tau_hi)):
                if i in out or (cw.size and np.min(np.abs(np.log(wg[i] / cw))) < lb):
                    continue
                if mg[i] < 1:
                    b = max(mg[i], 1 - 0.5 * min(0.04, 1 - mg[i]))
                    out[i] = (wg[i], 0.0, b * b)
                elif mg[i] > 1:
                    b = min(mg[i], 1 + 0.5 * min(0.04, mg[i] - 1))
                    out[i] = (wg[i], b * b, math.inf)
        return tuple(out[i] for i in sorted(out) if out[i] is not None), tuple(ext), Lg

    def run(self, x0, bound: float | None, *, max_rounds: int, time_limit: float,
            tau_cap: float | None = None) -> LocalRun:
        """Trust-region rounds from ``x0`` under ``||S||_inf <= bound`` (``None``: no bound).

        Each round solves the local NLP (:func:`synth.design.nlp.solve_gridded`)
        and accepts the step only if the exact figures improve the merit.

        Parameters
        ----------
        x0 : numpy.ndarray
            Starting parameters.
        bound : float or None
            Bound on ``||S||_inf`` of this run.
        max_rounds : int
            Trust-region rounds.
        time_limit : float
            Wall-time budget (s).
        tau_cap : float, optional
            Upper bound of the delay variable (default :data:`TAU_CAP`).

        Returns
        -------
        LocalRun
        """
        st = self.settings
        t0 = time.perf_counter()
        solves = iters = 0
        cur = self.evaluate(x0)
        if not cur.stable:
            return LocalRun(best=cur, rounds=0, nlp_solves=0, iterations=0, kkt=False)
        M = bound
        y = roots_to_y(self.model.closed_loop_roots(cur.x), self.par.w0)
        if y is None:
            return LocalRun(best=cur, rounds=0, nlp_solves=0, iterations=0, kkt=False)
        cp = self.par.controller_rational(cur.x).poles()
        top = max(1e4, 10 * float(np.max(np.abs(cp))) if cp.size else 1e4)
        wg = dense_grid(self.par.w0, top, 60)
        sens_keep = np.zeros(0)
        rad = 0.5
        rounds = 0
        kkt = False
        tau_ub = TAU_CAP if tau_cap is None else tau_cap
        merit = lambda e: e.merit(M, st.penalty)
        while rounds < max_rounds and rad > 1e-4 and time.perf_counter() - t0 < time_limit:
            rounds += 1
            x = cur.x
            cross = [(c.frequency, c.delay * c.frequency) for c in cur.crossings if c.frequency > 0]
            cbox = 1 + min(rad, st.cross_box)
            guards, extrema, Lg = self.guards(x, wg, [c[0] for c in cross],
                                              st.guard_tau * max(cur.margin, MARGIN_FLOOR), cbox)
            rows = Rows()
            Mr = None
            peaks = ()
            if M is not None:
                # continuation: from an infeasible point ask for a reachable bound first
                Mr = M if cur.peak <= M else max(M, cur.peak * (1 - 0.3 * min(rad, 1.0)))
                Sg = 1.0 / np.abs(1 + Lg)
                rows.sens_w = np.union1d(sens_keep, wg[Sg > Mr / 3.0])
                if st.track_peaks:
                    peaks = tuple(w for w, _ in self.peaks(x, wg, st.peak_level * Mr, cur.peak_w))
            dx = np.where(self.kinds, rad, rad * np.abs(x) + 1e-6)
            kw = dict(
                delta=0.0, max_sensitivity=None if Mr is None else Mr * (1 - st.bound_safety),
                tau_bounds=(0.0, tau_ub), crossovers=cross, x_bounds=(x - dx, x + dx),
                y_bounds=(y - 2 * rad, y + 2 * rad), crossover_box=cbox, guards=guards,
                max_iter=st.ipopt_max_iter, peaks=peaks, peak_box=1 + min(rad, 0.5),
                ipopt_options=self.ipopt,
            )
            use_ext = extrema if (st.track_extrema and (M is None or cur.peak <= M)) else ()
            sol = solve_gridded(self.model, self.G, rows, x, y, min(cur.margin, tau_ub), extrema=use_ext, **kw)
            if use_ext and not sol.success:
                # a tracked extremum of |L| can vanish (merge with its neighbour) along the
                # step, which makes its stationarity row infeasible: solve again without
                solves += 1
                iters += sol.iterations
                sol = solve_gridded(self.model, self.G, rows, x, y, min(cur.margin, tau_ub), **kw)
            solves += 1
            iters += sol.iterations
            feasible_now = M is None or cur.peak <= M
            if feasible_now and sol.success and abs(sol.tau - cur.margin) <= st.stop_gain * max(cur.margin, MARGIN_FLOOR):
                kkt = True
                break  # the local model predicts no gain: a KKT point of the NLP at the exact figures
            new = self.evaluate(sol.x)
            if new.stable and M is not None and new.peak > M * (1 - 1e-6) and math.isfinite(new.peak_w):
                sens_keep = np.union1d(sens_keep, [new.peak_w])
            if merit(new) > merit(cur):
                gain = merit(new)[1] - merit(cur)[1]
                cur = new
                y2 = roots_to_y(self.model.closed_loop_roots(cur.x), self.par.w0)
                y = y2 if y2 is not None else sol.y
                rad = min(rad * 1.5, 2.0)
                if 0 <= gain < 1e-9 and merit(new)[0] == 0:
                    rad *= 0.5
            else:
                rad *= 0.5
        kkt = kkt or rad <= 1e-4
        return LocalRun(best=cur, rounds=rounds, nlp_solves=solves, iterations=iters, kkt=kkt)

    def phase_one(self, rng: np.random.Generator) -> tuple[np.ndarray | None, int, int]:
        """A stabilizing point from random draws: solve the closed-loop pole equalities only.

        Parameters
        ----------
        rng : numpy.random.Generator
            The random stream of this start.

        Returns
        -------
        tuple
            ``(x or None, nlp_solves, ipopt_iterations)``.
        """
        par = self.par
        solves = iters = 0
        for _ in range(10):
            x = par.random(rng)
            n = self.model.degree
            roots = -par.w0 * np.exp(rng.uniform(-1.0, 2.0, n))
            y = roots_to_y(roots, par.w0)
            sol = solve_gridded(self.model, self.G, Rows(), x, y, 0.0, delta=0.0, max_sensitivity=None,
                                tau_bounds=(0.0, 1.0), feasibility_only=True, max_iter=300,
                                ipopt_options=self.ipopt)
            solves += 1
            iters += sol.iterations
            if self.evaluate(sol.x).stable:
                return sol.x, solves, iters
        return None, solves, iters
