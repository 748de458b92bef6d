"""Better weights than the paper's: maximize h_max over first- and second-order Wo.

The paper (Section 5) says its first-order weight (eqs. 10-12) is not proven
best.  Here ``Wo`` ranges over

``order=1``
    ``Wo = (s + a) / (s + b)``, ``a, b > 0`` (the paper's family, eq. 10);
``order=2``
    ``Wo = (s^2 + a1 s + a0) / (s^2 + b1 s + b0)``, all coefficients positive
    (stable, minimum phase);

both monic, so ``R = 1 - Wo D`` is strictly proper, like the paper's.  With
``gain=True`` a factor ``k > 0`` is freed as well (``Wo = k ...``).  Beware:
at ``level = 1`` the gain runs to 0; then ``R -> 1``, ``|R(z)| -> 1`` from
below, and ``gamma_h < 1`` degenerates into a positive-real condition on
``Wo (D + e^{-hs} N Co)`` with a vanishing robustness margin, so the optimum is a
supremum, not a weight; the search keeps ``k >= k_min``.

The objective is the exact ``h_max(level)`` of :mod:`synth.hinf`; a weight
with ``|R(z)| >= level`` gives ``h_max = 0`` (infeasible), never ``inf``.  The
search is a coarse grid over ``(a, b)`` followed by Nelder-Mead in the
logarithms of the coefficients; order 2 starts from the best order-1 weight
with a cancelling pole-zero pair added (so it can only do better).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import minimize

from .core.display import Display, data_frame
from . import hinf
from .errors import InvalidSystemError, SynthError
from .strong import DEFAULT_P1, DEFAULT_P2, Weight, residual_coeffs, check_zero, paper_weight

__all__ = [
    "WeightOptimum",
    "WeightCurve",
    "weight_hmax",
    "weight_from_params",
    "optimize_weight",
    "weight_curve",
]


def weight_from_params(params: Sequence[float], order: int = 1, gain: bool = False) -> Weight:
    """A :class:`~synth.strong.Weight` from positive coefficients.

    ``order=1``: ``(a, b[, k])``; ``order=2``: ``(a1, a0, b1, b0[, k])``.

    Parameters
    ----------
    params : sequence of float
        Positive coefficients: ``(a, b[, k])`` for ``k (s + a) / (s + b)`` (order 1) or
        ``(a1, a0, b1, b0[, k])`` for ``k (s^2 + a1 s + a0) / (s^2 + b1 s + b0)`` (order 2).
    order : {1, 2}
        Order of the weight.
    gain : bool
        Whether ``params`` ends with the gain ``k`` (else ``k = 1``).
    """
    p = [float(x) for x in params]
    need = (2 if order == 1 else 4) + (1 if gain else 0)
    if order not in (1, 2):
        raise SynthError(f"weight order must be 1 or 2, got {order}")
    if len(p) != need:
        raise SynthError(f"an order-{order} weight{' with gain' if gain else ''} needs {need} parameters, got {len(p)}")
    k = p[-1] if gain else 1.0
    if order == 1:
        a, b = p[0], p[1]
        return Weight(np.array([k, k * a]), np.array([1.0, b]), "k (s+a)/(s+b)" if gain else "(s+a)/(s+b)",
                      {"a": a, "b": b, "k": k})
    a1, a0, b1, b0 = p[:4]
    return Weight(np.array([k, k * a1, k * a0]), np.array([1.0, b1, b0]),
                  "k (s^2+a1 s+a0)/(s^2+b1 s+b0)" if gain else "(s^2+a1 s+a0)/(s^2+b1 s+b0)",
                  {"a1": a1, "a0": a0, "b1": b1, "b0": b0, "k": k})


H_CAP = 1.0  # seconds; the search treats longer delays as this (weights near ||R||_inf = level)
MAX_STEPS = 4000  # scan budget per evaluation inside the search


def weight_hmax(z: float, weight: Weight, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2,
                level: float = 1.0, h_cap: float = math.inf) -> hinf.HmaxResult:
    """Exact ``h_max(level)`` of the construction with weight ``Wo`` at zero ``z``.

    Parameters
    ----------
    z : float
        The plant's right-half-plane zero (1/s).
    weight : Weight
        The weight ``Wo`` (validated).
    p1, p2 : float
        The plant's unstable poles (1/s), ``0 < p1 < p2`` (default: the paper's 2.24 and 6.101).
    level : float
        Threshold of ``h_max(level) = sup {h : gamma_h < level}``.
    h_cap : float
        Largest delay (s) scanned; if finite, the scan also stops after ``MAX_STEPS`` steps and
        longer delays are reported as capped (the weight search uses ``H_CAP``). ``inf``: the exact
        solver's defaults.
    """
    num, den = residual_coeffs(weight, p1, p2)
    if math.isfinite(h_cap):
        return hinf.h_max((num, den), zeros=[z], level=level, h_cap=h_cap, max_steps=MAX_STEPS)
    return hinf.h_max((num, den), zeros=[z], level=level)


@dataclass(frozen=True)
class WeightOptimum(Display):
    """The best weight found at one zero.

    Attributes
    ----------
    z, level : float
    order : int
    gain : bool
        Whether the gain ``k`` was free.
    weight : Weight
        The optimized ``Wo`` (coefficients in ``weight.params``).
    h_max : float
        Its maximal delay (s).
    paper_h_max : float
        ``h_max`` of the paper's weight (eqs. 10-12) at the same zero and level.
    gain_s : float
        ``h_max - paper_h_max`` (seconds of delay the paper's weight leaves).
    r_at_z : float
        ``R(z)`` of the optimized weight (0 for the paper's).
    status : str
        ``"ok"``; ``"at_gain_floor"`` when ``k`` sits at ``k_min`` (a supremum).
    evaluations : int
        Exact ``h_max`` evaluations spent.
    """

    _headline = ("z", "order", ("h_max", "s"), ("paper_h_max", "s"), "level", "status")

    z: float
    level: float
    order: int
    gain: bool
    weight: Weight
    h_max: float
    paper_h_max: float
    gain_s: float
    r_at_z: float
    status: str
    evaluations: int

    @property
    def relative_gain(self) -> float:
        return self.gain_s / self.paper_h_max if self.paper_h_max > 0 else math.inf

    def to_dict(self) -> dict:
        return {"z": self.z, "level": self.level, "order": self.order, "gain": self.gain,
                "weight": self.weight.to_dict(), "h_max": self.h_max, "paper_h_max": self.paper_h_max,
                "gain_s": self.gain_s, "relative_gain": self.relative_gain, "r_at_z": self.r_at_z,
                "status": self.status, "evaluations": self.evaluations}


class _Objective:
    """``-h_max`` of log-parameters; infeasible or invalid weights score 0."""

    def __init__(self, z, p1, p2, level, order, gain, k_min, zeta_min=0.2):
        self.z, self.p1, self.p2, self.level = z, p1, p2, level
        self.order, self.gain, self.k_min, self.zeta_min = order, gain, k_min, zeta_min
        self.count = 0
        self.best = (0.0, None)

    def params(self, theta):
        """Coefficient parameters from the search variables.

        Order 1: ``theta = log(a, b[, k])``.  Order 2: ``theta = (log wa,
        log(za - zeta_min), log wb, log(zb - zeta_min)[, log k])`` for
        ``s^2 + 2 za wa s + wa^2`` over ``s^2 + 2 zb wb s + wb^2``.
        """
        t = np.clip(np.asarray(theta, dtype=float), -30, 30)
        if self.order == 1:
            p = np.exp(t)
        else:
            wa, za = math.exp(t[0]), self.zeta_min + math.exp(t[1])
            wb, zb = math.exp(t[2]), self.zeta_min + math.exp(t[3])
            p = np.array([2 * za * wa, wa * wa, 2 * zb * wb, wb * wb] + ([math.exp(t[4])] if self.gain else []))
        if self.gain:
            p[-1] = max(p[-1], self.k_min)
        return p

    def __call__(self, theta):
        self.count += 1
        try:
            w = weight_from_params(self.params(theta), self.order, self.gain)
            r = weight_hmax(self.z, w, self.p1, self.p2, self.level, h_cap=H_CAP)
        except (InvalidSystemError, SynthError):
            return 0.0
        hm = r.h_max if math.isfinite(r.h_max) and r.status != "capped" else 0.0
        if hm > self.best[0]:
            self.best = (hm, np.array(theta, dtype=float))
        return -hm


def _nelder_mead(obj, theta0, maxfev, scale=0.3):
    n = len(theta0)
    simplex = [np.asarray(theta0, float)] + [np.asarray(theta0, float) + scale * np.eye(n)[i] for i in range(n)]
    res = minimize(obj, theta0, method="Nelder-Mead",
                   options={"xatol": 1e-7, "fatol": 1e-10, "maxfev": maxfev, "initial_simplex": np.array(simplex),
                            "adaptive": n > 2})
    return res


def optimize_weight(
    z: float,
    p1: float = DEFAULT_P1,
    p2: float = DEFAULT_P2,
    level: float = 1.0,
    order: int = 1,
    gain: bool = False,
    start: Weight | None = None,
    k_min: float = 1e-3,
    maxfev: int | None = None,
    zeta_min: float = 0.2,
) -> WeightOptimum:
    """Maximize the exact ``h_max(level)`` over weights of the given order.

    Parameters
    ----------
    z, p1, p2 : float
        The plant (``0 < z < p1`` or ``z > p2``).
    level : float
        Threshold of ``gamma_h < level``.
    order : {1, 2}
        Weight order (monic numerator and denominator unless ``gain``).
    gain : bool
        Also optimize a gain ``k >= k_min`` (see the module notes on ``k -> 0``).
    start : Weight, optional
        Warm start (e.g. the optimum at a neighbouring zero); same order and form.
    k_min : float
        Floor of the gain ``k`` when ``gain`` is true (``k -> 0`` is a supremum, not a weight).
    maxfev : int, optional
        Nelder-Mead budget per start (default 400 for order 1, 1500 for order 2).
    zeta_min : float
        Order 2: smallest damping ratio of the weight's poles and zeros.  Without
        it the search drives them onto the imaginary axis (``Wo`` leaves H-inf in
        the limit, a supremum rather than a weight).

    Returns
    -------
    WeightOptimum
        Never worse than the paper's weight (order 1) or the best order-1
        weight (order 2): the starting points are included.
    """
    z, p1, p2 = check_zero(z, p1, p2)
    if order not in (1, 2):
        raise SynthError(f"weight order must be 1 or 2, got {order}")
    level = float(level)
    if not (math.isfinite(level) and level > 0):
        raise SynthError(f"level must be a positive finite number, got {level!r}")
    pw = paper_weight(z, p1, p2)
    paper_h = weight_hmax(z, pw, p1, p2, level).h_max
    obj = _Objective(z, p1, p2, level, order, gain, k_min, zeta_min)
    evals = 0

    def start1():
        """Best order-1 start: the paper's weight, a coarse (a, b) grid and the warm start."""
        cands = [np.log([pw.params["a"], pw.params["b"]])]
        o1 = _Objective(z, p1, p2, level, 1, False, k_min)
        for a in np.geomspace(2.0, 400.0, 9):
            for b in np.geomspace(0.1, 50.0, 9):
                o1(np.log([a, b]))
        cands.append(o1.best[1])
        best = min((c for c in cands if c is not None), key=o1)
        return best, o1.count

    if order == 1:
        if start is not None and start.order == 1:
            th0 = np.log([start.params["a"], start.params["b"]])
            c0 = 0
        else:
            th0, c0 = start1()
        evals += c0
        if gain:
            th0 = np.append(th0, 0.0 if start is None else math.log(max(start.params.get("k", 1.0), k_min)))
        res = _nelder_mead(obj, th0, maxfev or 400)
    else:
        def theta2(a1, a0, b1, b0, k):
            wa, wb = math.sqrt(a0), math.sqrt(b0)
            za, zb = a1 / (2 * wa), b1 / (2 * wb)
            th = [math.log(wa), math.log(max(za - zeta_min, 1e-9)), math.log(wb), math.log(max(zb - zeta_min, 1e-9))]
            return np.array(th + ([math.log(max(k, k_min))] if gain else []))

        if start is not None and start.order == 2:
            sp = start.params
            starts = [theta2(sp["a1"], sp["a0"], sp["b1"], sp["b0"], sp.get("k", 1.0))]
        else:
            o1 = optimize_weight(z, p1, p2, level, 1, gain, None, k_min)
            evals += o1.evaluations
            a, b = o1.weight.params["a"], o1.weight.params["b"]
            k = o1.weight.params["k"]
            # (s+a)(s+c)/((s+b)(s+c)) is the order-1 optimum: damping >= 1, inside the search set
            starts = [theta2(a + c, a * c, b + c, b * c, k) for c in (0.3 * b, 3.0 * b, 3.0 * a)]
        res = None
        for th0 in starts:
            r = _nelder_mead(obj, th0, maxfev or 1500)
            if res is None or r.fun < res.fun:
                res = r
    evals += obj.count
    hbest, thbest = obj.best
    if thbest is None:
        w, hbest = pw, paper_h
    else:
        w = weight_from_params(obj.params(thbest), order, gain)
    if order == 1 and not gain and hbest < paper_h:
        w, hbest = pw, paper_h
    if order == 2 and start is None and hbest < o1.h_max:
        w, hbest = o1.weight, o1.h_max
    num, den = residual_coeffs(w, p1, p2)
    rz = float(np.polyval(num, z) / np.polyval(den, z))
    status = "at_gain_floor" if gain and w.params.get("k", 1.0) <= k_min * 1.0001 else "ok"
    # independent check of the winner (Padé-10 Nehari): guards against a spurious spike of the objective
    try:
        hp = hinf.h_max((num, den), zeros=[z], level=level, method="pade", order=10).h_max
    except SynthError:
        hp = math.nan
    if not (abs(hp - hbest) <= 1e-6 * max(1.0, hbest)):
        fallback = pw if order == 1 or start is not None else o1.weight
        fh = paper_h if fallback is pw else o1.h_max
        w, hbest, status = fallback, fh, "unverified optimum discarded"
        num, den = residual_coeffs(w, p1, p2)
        rz = float(np.polyval(num, z) / np.polyval(den, z))
    return WeightOptimum(z, level, order, gain, w, float(hbest), float(paper_h), float(hbest - paper_h), rz,
                         status, evals)


@dataclass(frozen=True, eq=False)
class WeightCurve(Display):
    """Optimized ``h_max`` against ``z`` beside the paper's weight.

    Attributes
    ----------
    z : numpy.ndarray
    paper : numpy.ndarray
        ``h_max`` with the paper's weight.
    optimized : dict of int -> numpy.ndarray
        ``h_max`` with the best weight of each order.
    optima : dict of int -> tuple of WeightOptimum
    level : float
    """

    _headline = ("z", "level", "optimized")

    z: np.ndarray
    paper: np.ndarray
    optimized: dict
    optima: dict
    level: float

    def to_pandas(self):
        """The curves as a :class:`pandas.DataFrame` indexed by ``z`` (pandas optional).

        Returns
        -------
        pandas.DataFrame
            Column ``paper`` (``h_max`` with the paper's weight, s) and one column
            ``order_k`` per optimized weight order ``k``.

        Raises
        ------
        SynthError
            When pandas is not installed.
        """
        columns = {"z": self.z, "paper": self.paper}
        columns.update({f"order_{k}": np.asarray(v, dtype=float) for k, v in sorted(self.optimized.items())})
        return data_frame(columns, index="z")

    def to_dict(self) -> dict:
        return {"z": self.z.tolist(), "paper": self.paper.tolist(), "level": self.level,
                "optimized": {str(k): v.tolist() for k, v in self.optimized.items()},
                "weights": {str(k): [o.weight.to_dict() for o in v] for k, v in self.optima.items()}}


def weight_curve(z_values: Sequence[float], p1: float = DEFAULT_P1, p2: float = DEFAULT_P2, level: float = 1.0,
                 orders: Sequence[int] = (1, 2), progress=None) -> WeightCurve:
    """Optimize the weight at each zero (warm-started along ``z``) for each order.

    Parameters
    ----------
    z_values : sequence of float
        The zeros (1/s), in the order of the warm starts.
    p1, p2 : float
        The plant's unstable poles (1/s), ``0 < p1 < p2`` (default: the paper's 2.24 and 6.101).
    level : float
        Threshold of ``gamma_h < level``.
    orders : sequence of int
        Weight orders to optimize (each 1 or 2).
    progress : callable, optional
        Called with a one-line message (str) after each zero.
    """
    z = np.asarray(list(z_values), dtype=float)
    optima: dict = {}
    paper = None
    for order in orders:
        prev = None
        out = []
        for i, zi in enumerate(z):
            o = optimize_weight(float(zi), p1, p2, level, order, start=prev, maxfev=250 if order == 1 else 600)
            if prev is not None:
                cold = None
                # a warm start can get stuck on the wrong ridge: compare with a cold start now and then
                if i % 4 == 0:
                    cold = optimize_weight(float(zi), p1, p2, level, order, maxfev=250 if order == 1 else 600)
                if cold is not None and cold.h_max > o.h_max:
                    o = cold
            out.append(o)
            prev = o.weight
            if progress:
                progress(f"weight order {order}: z = {zi:.4g}, h_max {o.paper_h_max:.4f} -> {o.h_max:.4f}")
        optima[order] = tuple(out)
        paper = np.array([o.paper_h_max for o in out])
    opt = {k: np.array([o.h_max for o in v]) for k, v in optima.items()}
    return WeightCurve(z, paper if paper is not None else np.zeros(0), opt, optima, float(level))
