"""Multistart trust-region driver: seeds, local NLP solves, exact acceptance."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.optimize as sopt

from ..errors import InfeasibleError, InvalidSystemError, SynthError
from ..lti import SystemLike, as_rational, coeffs_to_lists, series
from ..reduce import seeds_for_design
from .nlp import LoopModel, Rows, roots_to_y, solve_gridded
from .parameterize import Parameterization, make_parameterization
from .refine import dense_grid, level_frequencies, sensitivity_peaks
from .verify import Verification, verify_controller

_log = logging.getLogger(__name__)

__all__ = ["DesignResult", "StartRecord", "design", "paper_seeds"]

PENALTY = 3.0
HOMOTOPY_RATIO = 1.6   # the homotopy start's first bound, relative to M
HOMOTOPY_LEVELS = 5    # bounds on its geometric path down to M (M included)
HOMOTOPY_ROUNDS = 12   # trust-region rounds at each intermediate bound


@dataclass(frozen=True)
class StartRecord:
    """One start of the multistart: where it came from and what it reached (exact figures)."""

    seed: str
    status: str
    delay_margin: float
    peak_sensitivity: float
    rounds: int
    iterations: int
    time: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class DesignResult:
    """Outcome of :func:`design`.

    Attributes
    ----------
    controller : control.TransferFunction or None
        Best verified controller (the best candidate if none verified, ``None``
        if no start produced a stabilizing controller).
    delay_margin : float
        Its exact delay margin (s).
    peak_sensitivity : float
        Its exact ``||S||_inf``.
    status : str
        ``"verified"`` (every exact check passed), ``"unverified"`` (a
        candidate that failed a check, see ``reason``) or ``"failed"``.
    reason : str
        Why not verified ("" when verified).
    structure, order : str, int
        The parameterization.
    max_sensitivity : float or None
        The bound imposed.
    sensitivity_floor : float
        Nevanlinna-Pick lower bound of ``||S||_inf`` for this plant.
    ko : float
        The plant's high-frequency gain factor (leading numerator coefficient
        over leading denominator coefficient), stored beside the controller.
    seeds : tuple of str
        Names of the seeds started from.
    best_seed : str
        The seed of the returned controller.
    starts : tuple of StartRecord
    verification : Verification or None
        The exact checks of the returned controller.
    stats : dict
        Solver statistics: NLP solves, IPOPT iterations, starts run, number
        of parameters, and ``time_to_best`` (s from the call to the end of the
        start that produced the returned controller).
    wall_time : float
        Seconds.
    """

    controller: control.TransferFunction | None
    delay_margin: float
    peak_sensitivity: float
    status: str
    reason: str
    structure: str
    order: int
    max_sensitivity: float | None
    sensitivity_floor: float
    ko: float
    seeds: tuple
    best_seed: str
    starts: tuple
    verification: Verification | None
    stats: dict
    wall_time: float

    def to_dict(self) -> dict:
        return {
            "status": self.status,
            "reason": self.reason,
            "controller": coeffs_to_lists(self.controller) if self.controller is not None else None,
            "ko": self.ko,
            "delay_margin": self.delay_margin,
            "peak_sensitivity": self.peak_sensitivity,
            "structure": self.structure,
            "order": self.order,
            "max_sensitivity": self.max_sensitivity,
            "sensitivity_floor": self.sensitivity_floor,
            "seeds": list(self.seeds),
            "best_seed": self.best_seed,
            "starts": [s.to_dict() for s in self.starts],
            "verification": self.verification.to_dict() if self.verification is not None else None,
            "stats": dict(self.stats),
            "wall_time": self.wall_time,
        }


# ----------------------------------------------------------------------------
# seeds
# ----------------------------------------------------------------------------

def _paper_family(P) -> tuple[float, float, float, float] | None:
    """``(z, p1, p2, ko)`` if the plant is ``ko (s^2 - z^2) / ((s^2 - p1^2)(s^2 - p2^2))``."""
    r = as_rational(P, "plant")
    if len(r.num) != 3 or len(r.den) != 5:
        return None
    ko = float(r.num[0])
    n, d = r.num / ko, r.den
    if abs(n[1]) > 1e-9 * max(1, abs(n[2])) or abs(d[1]) > 1e-9 * max(1, abs(d[4])) or abs(d[3]) > 1e-9 * max(1, abs(d[4])):
        return None
    if n[2] >= 0:
        return None
    z = math.sqrt(-n[2])
    roots = np.roots([1.0, d[2], d[4]])
    if np.any(np.abs(roots.imag) > 1e-9) or np.any(roots.real <= 0):
        return None
    p1, p2 = sorted(np.sqrt(roots.real))
    return z, float(p1), float(p2), ko


def paper_seeds(plant: SystemLike) -> list[tuple[str, control.TransferFunction]]:
    """The paper's controllers for an acrobot-type plant: ``C3``, ``1.09 C3`` and ``Co1`` (empty otherwise)."""
    fam = _paper_family(plant)
    if fam is None:
        return []
    z, p1, p2, ko = fam
    s = control.tf("s")
    eps = 1e-3
    C3 = 0.6258 * (s + 14.6) * (s + p1) * (s + p2) / (ko * (s + z) * (eps * s + 1) ** 2)
    Co1 = (-0.81728 * (s - 10.73) * (s + p1) * (s + p2)
           / (ko * (s + z) * (1e-6 * (s / 2.378) ** 2 + 1e-3 * (s / 2.805) + 1)))
    return [("paper C3", C3), ("paper 1.09 C3", 1.09 * C3), ("paper Co1", Co1)]


def _reduction_seeds(plant, order) -> list[tuple[str, control.TransferFunction]]:
    """Reduced optimal controllers from :func:`synth.reduce.seeds_for_design` (acrobot-type plants).

    A plant outside the paper's family gives no seeds; so does a reduction that
    fails with a :class:`~synth.errors.SynthError` (the reason is logged at
    INFO level on ``synth.design.engine``).  Any other exception propagates.
    """
    fam = _paper_family(plant)
    if fam is None:
        return []
    z, p1, p2, ko = fam
    orders = [k for k in (order, order - 1) if k >= 1]
    try:
        seeds = seeds_for_design(z, orders=orders, p1=p1, p2=p2, ko=ko)
    except SynthError as exc:  # e.g. no h_max for this zero: no seeds, and say why
        _log.info("no reduction seeds for z = %.6g, orders %s: %s", z, orders, exc)
        return []
    out = []
    for C in seeds:
        n = len(np.atleast_1d(np.squeeze(C.den[0][0]))) - 1
        out.append((f"reduction order {n}", C))
    return out


# ----------------------------------------------------------------------------
# one start: trust-region loop around the local NLP
# ----------------------------------------------------------------------------

@dataclass
class _Eval:
    x: np.ndarray
    margin: float
    peak: float
    stable: bool
    crossings: tuple
    peak_w: float

    def merit(self, M):
        if not self.stable:
            return (-math.inf, -math.inf)
        viol = 0.0 if M is None else max(0.0, math.log(self.peak / M))
        if viol == 0.0:
            return (1.0, self.margin)
        # over the bound: an exact penalty whose weight (3 s per unit of ln ||S||) exceeds
        # the trade-off slope d(margin)/d(ln M) of these designs (measured about 0.3),
        # so a step that buys feasibility with margin is accepted
        return (0.0, self.margin - PENALTY * viol)


class _Problem:
    def __init__(self, plant, par: Parameterization, M):
        from ..analysis import delay_margin, peak_sensitivity

        self._dm, self._ps = delay_margin, peak_sensitivity
        self.P = as_rational(plant, "plant")
        self.par = par
        self.M = M
        self.model = LoopModel(par, self.P.num, self.P.den)
        self.G = lambda w: self.P.freqresp(w) * par.fixed_response(w)
        self.kinds = np.array([k == "log" for k in par._kinds])
        self.nlp_solves = 0
        self.iterations = 0
        self.track_peaks = True
        self.peak_level = 0.5
        self.guard_tau = 2.0
        self.cross_box = 0.15
        self.stop_gain = 1e-6
        self.track_extrema = True
        self.bound_safety = 1e-5

    def loop_coefficients(self, x):
        cn, cd = self.par.coefficients(x)
        return np.polymul(self.P.num, cn), np.polymul(self.P.den, cd)

    def peaks(self, x, wg, level, w_peak=math.nan):
        """Local maxima of the exact ``|S(jw)|`` at ``x`` above ``level`` (frequencies, rad/s)."""
        num, den = self.loop_coefficients(x)
        extra = list(level_frequencies(num, den, level)) + [w_peak]
        Sfun = lambda w: 1.0 / np.abs(1.0 + self.G(w) * self.par.core_response(x, w))
        return sensitivity_peaks(Sfun, wg, level, extra)

    def evaluate(self, x) -> _Eval:
        C = self.par.controller(x)
        L = series(self.P, C)
        try:
            dm = self._dm(L)
        except InvalidSystemError:
            return _Eval(x, 0.0, math.inf, False, (), math.nan)
        if not dm.stable_at_zero:
            return _Eval(x, 0.0, math.inf, False, dm.crossings, math.nan)
        ps = self._ps(L)
        return _Eval(x, float(dm.margin), float(ps.peak), True, dm.crossings, float(ps.frequency))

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

    def run(self, x0, max_rounds=150, time_limit=30.0, tau_cap=None):
        t0 = time.perf_counter()
        cur = self.evaluate(x0)
        if not cur.stable:
            return cur, 0
        M = self.M
        y = roots_to_y(self.model.closed_loop_roots(cur.x), self.par.w0)
        if y is None:
            return cur, 0
        cp = np.roots(self.par.controller(cur.x).den[0][0])
        top = max(1e4, 10 * float(np.max(np.abs(cp))) if cp.size else 1e4)
        wg = dense_grid(self.par.w0, top, 60)
        sens_keep = np.zeros(0)
        rad = 0.5
        rounds = 0
        tau_ub = 10.0 if tau_cap is None else tau_cap
        while rounds < max_rounds and rad > 1e-4 and time.perf_counter() - t0 < time_limit:
            rounds += 1
            x = cur.x
            cross = [(c.frequency, c.delay * c.frequency) for c in cur.crossings if c.frequency > 0]
            cbox = 1 + min(rad, self.cross_box)
            guards, extrema, Lg = self.guards(x, wg, [c[0] for c in cross],
                                     self.guard_tau * max(cur.margin, 1e-3), cbox)
            rows = Rows()
            Mr = None
            peaks = ()
            if M is not None:
                # continuation: from an infeasible point ask for a reachable bound first
                Mr = M if cur.peak <= M else max(M, cur.peak * (1 - 0.3 * min(rad, 1.0)))
                Sg = 1.0 / np.abs(1 + Lg)
                rows.sens_w = np.union1d(sens_keep, wg[Sg > Mr / 3.0])
                if self.track_peaks:
                    peaks = tuple(w for w, _ in self.peaks(x, wg, self.peak_level * Mr, cur.peak_w))
            dx = np.where(self.kinds, rad, rad * np.abs(x) + 1e-6)
            kw = dict(
                delta=0.0, max_sensitivity=None if Mr is None else Mr * (1 - self.bound_safety),
                tau_bounds=(0.0, tau_ub), crossovers=cross, x_bounds=(x - dx, x + dx),
                y_bounds=(y - 2 * rad, y + 2 * rad), crossover_box=cbox, guards=guards,
                max_iter=200, peaks=peaks, peak_box=1 + min(rad, 0.5),
            )
            use_ext = extrema if (self.track_extrema and (M is None or cur.peak <= M)) else ()
            sol = solve_gridded(self.model, self.G, rows, x, y, min(cur.margin, tau_ub), extrema=use_ext, **kw)
            if use_ext and not sol.success:
                # a tracked extremum of |L| can vanish (merge with its neighbour) along the
                # step, which makes its stationarity row infeasible: solve again without
                self.nlp_solves += 1
                self.iterations += sol.iterations
                sol = solve_gridded(self.model, self.G, rows, x, y, min(cur.margin, tau_ub), **kw)
            self.nlp_solves += 1
            self.iterations += sol.iterations
            feasible_now = M is None or cur.peak <= M
            if feasible_now and sol.success and abs(sol.tau - cur.margin) <= self.stop_gain * max(cur.margin, 1e-3):
                break  # the local model predicts no gain: a KKT point of the NLP at the exact figures
            new = self.evaluate(sol.x)
            if new.stable and M is not None and new.peak > M * (1 - 1e-6) and math.isfinite(new.peak_w):
                sens_keep = np.union1d(sens_keep, [new.peak_w])
            if new.merit(M) > cur.merit(M):
                gain = new.merit(M)[1] - cur.merit(M)[1]
                cur = new
                y2 = roots_to_y(self.model.closed_loop_roots(cur.x), self.par.w0)
                y = y2 if y2 is not None else sol.y
                rad = min(rad * 1.5, 2.0)
                if 0 <= gain < 1e-9 and new.merit(M)[0] == 0:
                    rad *= 0.5
            else:
                rad *= 0.5
        return cur, rounds


# ----------------------------------------------------------------------------
# public entry point
# ----------------------------------------------------------------------------

def design(
    plant: SystemLike,
    order: int = 3,
    structure: str = "general",
    max_sensitivity: float | None = None,
    starts: int = 6,
    seed: int = 0,
    *,
    strictly_proper: bool = False,
    extra_seeds=(),
    time_limit: float = 60.0,
    start_time_limit: float = 20.0,
    max_rounds: int = 150,
    eps: float = 1e-3,
    progress=None,
) -> DesignResult:
    """Maximize the delay margin of a stable controller, optionally under ``||S||_inf <= M``.

    Parameters
    ----------
    plant : SystemLike
        The plant ``P`` (unity negative feedback, loop ``P C e^{-hs}``).
    order : int
        Controller order (``general``, ``leadlag``) or order of ``Co``
        (``paper``); ``pid`` is always order 2.
    structure : {"general", "paper", "pid", "leadlag"}
        Parameterization, see :mod:`synth.design.parameterize`.
    max_sensitivity : float, optional
        Bound ``M`` on ``||S||_inf`` at zero delay.
    starts : int
        Number of starts: the best seed, the homotopy in ``M`` from it (with
        a bound), the other seeds, then basin hops around the best point
        (random, drawn with ``seed``); see :mod:`synth.design`.
    seed : int
        Seed of the random draws.
    strictly_proper : bool
        Strictly proper core.
    extra_seeds : sequence of (name, controller)
        More seed controllers (stable; mapped into the parameterization).
    time_limit, start_time_limit : float
        Wall-time budgets (s) of the whole design and of one start (twice
        that for the homotopy start).
    max_rounds : int
        Trust-region rounds per start.
    eps : float
        Roll-off of the paper's structure.
    progress : callable, optional
        ``progress(message)`` for one line per start.

    Returns
    -------
    DesignResult

    Raises
    ------
    InfeasibleError
        When ``max_sensitivity`` is below the Nevanlinna-Pick bound (no
        stabilizing controller at all meets it).
    InvalidSystemError
        For a bad plant, order or structure.
    """
    from ..sensitivity_bound import min_sensitivity

    t_start = time.perf_counter()
    P = as_rational(plant, "plant")
    if max_sensitivity is not None:
        M = float(max_sensitivity)
        if not math.isfinite(M) or M <= 0:
            raise InvalidSystemError(f"max_sensitivity must be a positive number, got {max_sensitivity!r}")
    else:
        M = None
    if starts < 1:
        raise InvalidSystemError(f"starts must be at least 1, got {starts}")
    nps = min_sensitivity(P, rtol=0.01)
    if M is not None and M <= nps.bound * (1 + 1e-9):
        raise InfeasibleError(
            f"max_sensitivity = {M:g} is below the Nevanlinna-Pick bound {nps.bound:.6g} of this plant: "
            "no stabilizing controller reaches it")
    par = make_parameterization(P, structure, order, strictly_proper, eps)
    prob = _Problem(P, par, M)
    say = progress or (lambda msg: None)

    named = list(paper_seeds(P))
    if nps.controller is not None and nps.controller_stable:
        named.append(("Nevanlinna-Pick", nps.controller))
    named += list(extra_seeds) + _reduction_seeds(P, order)
    base = []
    for name, C in named:
        x = par.from_controller(C)
        if x is not None and prob.evaluate(x).stable:
            base.append((name, x))
    rng = np.random.default_rng(seed)
    # most promising seeds first: exact margin minus 0.3 ln(||S|| / M) when over the bound
    # (a seed slightly over the bound with a good margin beats a feasible poor one)
    ev = {name: prob.evaluate(x) for name, x in base}
    base.sort(key=lambda nx: ev[nx[0]].merit(M)[1] if ev[nx[0]].stable else -math.inf, reverse=True)
    records, best, best_name, plan, t_best = [], None, "", [], math.nan
    hop = 0
    # the order of the starts: the best seed, then (with a bound) the homotopy in M from
    # that seed, then the other seeds, then basin hops around the best point so far
    kinds = []
    if base:
        kinds.append(("seed", 0))
        if M is not None:
            kinds.append(("homotopy", 0))
        kinds += [("seed", i) for i in range(1, len(base))]
    for k in range(starts):
        if time.perf_counter() - t_start > time_limit:
            break
        kind, i = kinds[k] if k < len(kinds) else ("hop", 0)
        levels = [M]
        if kind == "seed":
            name, x0 = base[i]
        elif kind == "homotopy":
            # maximize under a looser bound first and tighten it geometrically back to M,
            # carrying each level's solution on as the next start
            name, x0 = base[i][0] + " + homotopy in M", base[i][1]
            levels = list(np.geomspace(HOMOTOPY_RATIO * M, M, HOMOTOPY_LEVELS))
        elif best is not None and best.stable:
            # basin hopping: perturb the best point found so far (log parameters by
            # +-scale, gains by a factor e^{+-scale}), alternating two scales
            hop += 1
            scale = (0.05, 0.15)[hop % 2]
            x0 = None
            for _ in range(30):
                cand = par.random(rng, best.x, scale)
                if prob.evaluate(cand).stable:
                    x0 = cand
                    break
            name = f"{best_name.split(' + ')[0]} + hop #{hop}"
        else:
            x0 = None
        if x0 is None and kind == "hop":
            # no stable point near the best one (an unbounded design ends at the edge of
            # stability): a random perturbation of a seed, or a random point made
            # stabilizing by a phase-one solve when no structured seed fits
            if base:
                name, xb = base[k % len(base)]
                name = f"{name} + random #{k + 1}"
                for _ in range(30):
                    cand = par.random(rng, xb, 0.3)
                    if prob.evaluate(cand).stable:
                        x0 = cand
                        break
            else:
                name, x0 = f"random #{k + 1}", _phase_one(prob, rng)
        plan.append(name)
        if x0 is None:
            continue
        t0 = time.perf_counter()
        it0 = prob.iterations
        budget = min(start_time_limit * (2 if len(levels) > 1 else 1), time_limit - (time.perf_counter() - t_start))
        rounds = 0
        res = prob.evaluate(x0)
        for j, Mj in enumerate(levels):
            prob.M = float(Mj) if j < len(levels) - 1 else M
            left = budget - (time.perf_counter() - t0)
            if left <= 0 or not res.stable:
                break
            last = j == len(levels) - 1
            # intermediate levels only carry the point along: a few rounds each
            r, nr = prob.run(res.x, max_rounds=max_rounds if last else min(max_rounds, HOMOTOPY_ROUNDS),
                             time_limit=left if last else left / (len(levels) - j))
            rounds += nr
            res = r
        prob.M = M
        res = prob.evaluate(res.x)
        first = prob.evaluate(x0)
        if first.merit(M) > res.merit(M):
            res = first
        ok = res.stable and (M is None or res.peak <= M)
        rec = StartRecord(name, "ok" if ok else ("bound not met" if res.stable else "unstable"),
                          res.margin, res.peak, rounds, prob.iterations - it0, time.perf_counter() - t0)
        records.append(rec)
        say(f"start {len(records)}/{starts} [{name}]: margin {res.margin:.5f} s, "
            f"||S|| {res.peak:.4g}, {rec.status}, {rec.time:.1f} s")
        if best is None or res.merit(M) > best.merit(M):
            best, best_name = res, name
            t_best = time.perf_counter() - t_start
    stats = {"nlp_solves": prob.nlp_solves, "ipopt_iterations": prob.iterations,
             "starts_run": len(records), "parameters": par.size, "time_to_best": t_best}
    ko = float(P.num[0])
    if best is None or not best.stable:
        return DesignResult(None, 0.0, math.inf, "failed", "no start gave a stabilizing controller",
                            structure, par.controller_order, M, nps.bound, ko,
                            tuple(plan), "", tuple(records), None, stats,
                            time.perf_counter() - t_start)
    C = par.controller(best.x)
    ver = verify_controller(P, C, M)
    status = "verified" if ver.verified else "unverified"
    return DesignResult(C, ver.delay_margin, ver.peak_sensitivity, status, ver.reason, structure,
                        par.controller_order, M, nps.bound, ko, tuple(plan), best_name,
                        tuple(records), ver, stats, time.perf_counter() - t_start)


def _phase_one(prob: _Problem, rng) -> np.ndarray | None:
    """A stabilizing point from a random draw: solve the closed-loop pole equalities only."""
    par = prob.par
    for _ in range(10):
        x = par.random(rng)
        n = prob.model.degree
        roots = -par.w0 * np.exp(rng.uniform(-1.0, 2.0, n))
        y = roots_to_y(roots, par.w0)
        sol = solve_gridded(prob.model, prob.G, Rows(), x, y, 0.0, delta=0.0, max_sensitivity=None,
                            tau_bounds=(0.0, 1.0), feasibility_only=True, max_iter=300)
        prob.nlp_solves += 1
        prob.iterations += sol.iterations
        if prob.evaluate(sol.x).stable:
            return sol.x
    return None
