"""Multistart trust-region driver: seeds, local NLP solves, exact acceptance."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import control
import numpy as np

from ..errors import InfeasibleError, InvalidSystemError
from ..lti import SystemLike, as_rational, coeffs_to_lists, series
from .nlp import LoopModel, Rows, roots_to_y, solve_gridded
from .parameterize import Parameterization, make_parameterization
from .refine import dense_grid
from .verify import Verification, verify_controller

__all__ = ["DesignResult", "StartRecord", "design", "paper_seeds"]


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
        Solver statistics (IPOPT iterations, NLP solves, rounds).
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


def _reduction_seeds(plant, order):  # pragma: no cover - hook for synth.reduce
    """Hook: ``synth.reduce.seed_controllers(plant, order) -> [(name, TF)]`` when that module provides it."""
    try:
        from .. import reduce as red  # type: ignore
    except Exception:
        return []
    fn = getattr(red, "seed_controllers", None)
    if fn is None:
        return []
    try:
        return list(fn(plant, order))
    except Exception:
        return []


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
        return (0.0, self.margin - 0.3 * viol)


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

    def guards(self, x, wg):
        Lg = self.G(wg) * self.par.core_response(x, wg)
        mg = np.abs(Lg)
        out = []
        for i in range(1, len(wg) - 1):
            if mg[i] >= mg[i - 1] and mg[i] >= mg[i + 1] and mg[i] < 1:
                b = min(0.98, 1 - (1 - mg[i]) / 2)
                out.append((wg[i], 0.0, b * b))
            elif mg[i] <= mg[i - 1] and mg[i] <= mg[i + 1] and mg[i] > 1:
                b = max(1.02, 1 + (mg[i] - 1) / 2)
                out.append((wg[i], b * b, math.inf))
        return tuple(out), Lg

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
            guards, Lg = self.guards(x, wg)
            rows = Rows()
            Mr = None
            if M is not None:
                # continuation: from an infeasible point ask for a reachable bound first
                Mr = M if cur.peak <= M else max(M, cur.peak * (1 - 0.3 * min(rad, 1.0)))
                Sg = 1.0 / np.abs(1 + Lg)
                rows.sens_w = np.union1d(sens_keep, wg[Sg > Mr / 3.0])
            dx = np.where(self.kinds, rad, rad * np.abs(x) + 1e-6)
            sol = solve_gridded(
                self.model, self.G, rows, x, y, min(cur.margin, tau_ub),
                delta=0.0, max_sensitivity=None if Mr is None else Mr * (1 - 1e-5),
                tau_bounds=(0.0, tau_ub), crossovers=cross, x_bounds=(x - dx, x + dx),
                y_bounds=(y - 2 * rad, y + 2 * rad), crossover_box=1 + rad, guards=guards,
                max_iter=200,
            )
            self.nlp_solves += 1
            self.iterations += sol.iterations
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
    continuation_steps: int = 4,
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
        Number of starts (the structured seeds first, then random
        perturbations of them drawn with ``seed``).
    seed : int
        Seed of the random draws.
    strictly_proper : bool
        Strictly proper core.
    extra_seeds : sequence of (name, controller)
        More seed controllers (stable; mapped into the parameterization).
    time_limit, start_time_limit : float
        Wall-time budgets (s) of the whole design and of one start.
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
    plan = list(base[:starts])
    k = 0
    while len(plan) < starts and base:
        name, xb = base[k % len(base)]
        xr = None
        for _ in range(30):
            cand = par.random(rng, xb, 0.3)
            if prob.evaluate(cand).stable:
                xr = cand
                break
        plan.append((f"{name} + random #{k + 1}", xr))
        k += 1
    if not plan:
        # no structured seed fits: random points, phase one by the pole equalities
        for k in range(starts):
            plan.append((f"random #{k + 1}", _phase_one(prob, rng)))
    records, best, best_name = [], None, ""
    for name, x0 in plan:
        if time.perf_counter() - t_start > time_limit:
            break
        t0 = time.perf_counter()
        it0 = prob.iterations
        if x0 is None:
            continue
        budget = min(start_time_limit, time_limit - (time.perf_counter() - t_start))
        res, rounds = _run_start(prob, x0, M, max_rounds, budget, continuation_steps)
        ok = res.stable and (M is None or res.peak <= M)
        rec = StartRecord(name, "ok" if ok else ("bound not met" if res.stable else "unstable"),
                          res.margin, res.peak, rounds, prob.iterations - it0, time.perf_counter() - t0)
        records.append(rec)
        say(f"start {len(records)}/{len(plan)} [{name}]: margin {res.margin:.5f} s, "
            f"||S|| {res.peak:.4g}, {rec.status}, {rec.time:.1f} s")
        if best is None or res.merit(M) > best.merit(M):
            best, best_name = res, name
    stats = {"nlp_solves": prob.nlp_solves, "ipopt_iterations": prob.iterations,
             "starts_run": len(records), "parameters": par.size}
    ko = float(P.num[0])
    if best is None or not best.stable:
        return DesignResult(None, 0.0, math.inf, "failed", "no start gave a stabilizing controller",
                            structure, par.controller_order, M, nps.bound, ko,
                            tuple(n for n, _ in plan), "", tuple(records), None, stats,
                            time.perf_counter() - t_start)
    C = par.controller(best.x)
    ver = verify_controller(P, C, M)
    status = "verified" if ver.verified else "unverified"
    return DesignResult(C, ver.delay_margin, ver.peak_sensitivity, status, ver.reason, structure,
                        par.controller_order, M, nps.bound, ko, tuple(n for n, _ in plan), best_name,
                        tuple(records), ver, stats, time.perf_counter() - t_start)


def _run_start(prob: _Problem, x0, M, max_rounds, budget, steps):
    """One start.

    Without a bound: the trust-region loop from ``x0``.  With a bound ``M``: if
    ``x0`` meets it, first the bounded loop from ``x0``; then (time allowing)
    the continuation path: maximize the margin without the bound and tighten
    the bound geometrically back to ``M``.  The best point by the exact merit
    at ``M`` over everything visited is returned.
    """
    t0 = time.perf_counter()
    best = prob.evaluate(x0)
    rounds = 0
    if M is None:
        prob.M = None
        res, rounds = prob.run(x0, max_rounds=max_rounds, time_limit=budget)
        return (res if res.merit(None) > best.merit(None) else best), rounds
    if best.stable and best.peak <= M:
        prob.M = M
        res, r = prob.run(x0, max_rounds=max_rounds, time_limit=0.5 * budget)
        rounds += r
        if res.merit(M) > best.merit(M):
            best = res
    left = budget - (time.perf_counter() - t0)
    if left > 0.05 * budget:
        prob.M = None
        res, r = prob.run(x0, max_rounds=max_rounds, time_limit=left / (steps + 1))
        rounds += r
        if res.stable:
            levels = [M] if res.peak <= M else list(np.geomspace(res.peak, M, steps + 1)[1:])
            for k, Mk in enumerate(levels):
                prob.M = float(Mk) if k < len(levels) - 1 else M
                left = budget - (time.perf_counter() - t0)
                if left <= 0:
                    break
                res, r = prob.run(res.x, max_rounds=max_rounds, time_limit=left / (len(levels) - k))
                rounds += r
                if not res.stable:
                    break
            res = prob.evaluate(res.x)
            if res.merit(M) > best.merit(M):
                best = res
    prob.M = M
    return best, rounds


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
