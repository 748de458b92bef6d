"""Where to put the zero, and so the sensor: h_max against z and against lr (paper Figs. 3-5).

``h_max(z)`` is the maximal tolerable delay of the paper's construction
(:mod:`synth.strong`, exact solver :mod:`synth.hinf`) for the plant with its
right-half-plane zero at ``z``; :func:`hmax_curve` sweeps it (Fig. 4 for
``z > p2``, Fig. 5 for ``0 < z < p1``), :func:`best_zero` maximizes it on an
interval, and :func:`sensor_curve` maps it through the acrobot model
(``z = acrobot_zero(lr)``, Fig. 3) to the sensor position ``lr`` on link 2.

Where the zeros are imaginary (``lr`` in about (0.6667, 0.99871)) the paper's
construction does not apply, and beyond about ``lr = 1.0664`` parity
interlacing fails; those positions are reported with ``h_max = nan`` and a
status saying why.  At the position where the zero is at infinity the limit of
the construction (paper weight with ``a = 1 + 2 (p1 + p2)``, ``b = 1``, no
right-half-plane zero in ``N``) is used; ``h_max(z)`` increases towards it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import minimize_scalar

from .core.display import Display, data_frame
from .core.serialize import finite_or_none
from . import hinf
from .errors import InvalidSystemError, NotStronglyStabilizableError, SynthError
from .plants import AcrobotParams, acrobot_poles, acrobot_zero, sensor_positions_for_zero
from .strong import DEFAULT_P1, DEFAULT_P2, Weight, residual_coeffs, check_zero, first_order_weight, strong_problem

__all__ = [
    "HmaxCurve",
    "BestZero",
    "SensorCurve",
    "hmax_at_zero",
    "hmax_curve",
    "best_zero",
    "sensor_curve",
    "best_sensor_position",
]

WeightRule = Callable[[float], "Weight | None"]


def hmax_at_zero(z: float, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2, level: float = 1.0,
                 weight: Weight | WeightRule | None = None, method: str = "exact") -> hinf.HmaxResult:
    """``h_max`` of the paper's construction with the zero at ``z`` (``z = inf`` allowed).

    Parameters
    ----------
    z : float
        Right-half-plane zero; ``math.inf`` gives the limit of the family
        (no finite zero; the paper's weight tends to ``(s + 1 + 2(p1+p2)) / (s + 1)``).
    p1, p2 : float
        The plant's unstable poles (1/s), ``0 < p1 < p2`` (default: the paper's 2.24 and 6.101).
    level : float
        Threshold of ``h_max(level) = sup {h : gamma_h < level}`` (1: the small-gain bound).
    weight : Weight, callable or None
        ``Wo``; a callable ``z -> Weight`` chooses it per zero; default the paper's eqs. 10-12.
    method : {"exact", "pade", "convex"}
        Solver of :func:`synth.hinf.h_max`.
    """
    if isinstance(z, (int, float)) and math.isinf(z) and z > 0:
        w = weight(z) if callable(weight) else weight
        if w is None:
            w = first_order_weight(1.0 + 2.0 * (p1 + p2), 1.0)
        num, den = residual_coeffs(w, p1, p2)
        return hinf.h_max(hinf.one_block_problem((num, den), zeros=[]), level=level, method=method)
    w = weight(z) if callable(weight) else weight
    return strong_problem(z, p1, p2, w).h_max(level, method=method)


@dataclass(frozen=True)
class BestZero(Display):
    """The zero on an interval that maximizes ``h_max``.

    Attributes
    ----------
    z, h_max, level : float
    interval : tuple of float
        Search interval ``(lo, hi)``.
    at_boundary : bool
        The maximum sits at an end of the interval (a supremum).
    """

    _headline = ("z", ("h_max", "s"), "level", "at_boundary")

    z: float
    h_max: float
    level: float
    interval: tuple[float, float]
    at_boundary: bool = False

    def to_dict(self) -> dict:
        return {"z": self.z, "h_max": self.h_max, "level": self.level, "interval": list(self.interval),
                "at_boundary": self.at_boundary}


@dataclass(frozen=True, eq=False)
class HmaxCurve(Display):
    """``h_max`` on a set of zeros.

    Attributes
    ----------
    z, h_max : numpy.ndarray
        Zeros and maximal delays (s); ``nan`` where the zero is not admissible.
    status : tuple of str
        Per point: ``"ok"``, ``"infeasible"``, ``"unbounded"`` or the reason a zero is invalid.
    level : float
    p1, p2 : float
    best : BestZero or None
        Refined maximizer on the largest admissible run of the grid.
    """

    _headline = ("z", "level", "best")

    z: np.ndarray
    h_max: np.ndarray
    status: tuple[str, ...]
    level: float
    p1: float
    p2: float
    best: BestZero | None = None

    def to_pandas(self):
        """The curve as a :class:`pandas.DataFrame` indexed by ``z`` (pandas optional).

        Returns
        -------
        pandas.DataFrame
            Columns ``h_max`` (s, ``nan`` where not admissible) and ``status``.

        Raises
        ------
        SynthError
            When pandas is not installed.
        """
        return data_frame({"z": self.z, "h_max": self.h_max, "status": list(self.status)}, index="z")

    def to_dict(self) -> dict:
        # the JSON schema (docs/json.md): null where a point has no finite value (``status`` says why)
        return {"z": finite_or_none(self.z), "h_max": finite_or_none(self.h_max), "status": list(self.status),
                "level": self.level, "p1": self.p1, "p2": self.p2,
                "best": self.best.to_dict() if self.best else None}


def _curve_values(z_values, p1, p2, level, weight, method):
    hs, st = [], []
    for z in z_values:
        try:
            r = hmax_at_zero(float(z), p1, p2, level, weight, method)
            hs.append(r.h_max)
            st.append(r.status)
        except (InvalidSystemError, NotStronglyStabilizableError) as exc:
            hs.append(math.nan)
            st.append(str(exc))
    return np.array(hs, dtype=float), tuple(st)


def best_zero(lo: float, hi: float, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2, level: float = 1.0,
              weight: Weight | WeightRule | None = None, points: int = 41, xtol: float = 1e-7) -> BestZero:
    """Maximize ``h_max(z)`` over ``[lo, hi]`` (grid, then bounded Brent around the best point).

    Parameters
    ----------
    lo, hi : float
        Search interval of the zero (1/s), ``lo < hi``, inside ``(0, p1)`` or ``(p2, inf)``.
    p1, p2 : float
        The plant's unstable poles (1/s), ``0 < p1 < p2`` (default: the paper's 2.24 and 6.101).
    level : float
        Threshold of ``h_max(level) = sup {h : gamma_h < level}`` (1: the small-gain bound).
    weight : Weight, callable or None
        ``Wo``; a callable ``z -> Weight`` chooses it per zero; default the paper's eqs. 10-12.
    points : int
        Number of equally spaced zeros of the initial grid on ``[lo, hi]``.
    xtol : float
        Absolute tolerance on the zero (1/s) of the bounded Brent refinement.

    Raises
    ------
    SynthError
        If ``lo >= hi`` or the interval crosses a pole or the band ``(p1, p2)``.
    """
    lo, hi = float(lo), float(hi)
    if not (lo < hi):
        raise SynthError(f"need lo < hi, got [{lo}, {hi}]")
    check_zero(lo, p1, p2)
    if math.isfinite(hi):
        check_zero(hi, p1, p2)
    if lo < p1 < hi or lo < p2 < hi:
        raise SynthError(f"the interval [{lo:g}, {hi:g}] contains a pole; search (0, p1) and (p2, inf) separately")
    grid = np.linspace(lo, hi, points)
    vals, _ = _curve_values(grid, p1, p2, level, weight, "exact")
    vals = np.where(np.isfinite(vals), vals, -np.inf)
    k = int(np.argmax(vals))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, points - 1)]

    def neg(z):
        return -hmax_at_zero(z, p1, p2, level, weight).h_max

    res = minimize_scalar(neg, bounds=(a, b), method="bounded", options={"xatol": xtol})
    zb, hb = float(res.x), float(-res.fun)
    if vals[k] > hb:
        zb, hb = float(grid[k]), float(vals[k])
    at_b = min(abs(zb - lo), abs(zb - hi)) <= 10 * xtol * max(1.0, abs(zb))
    return BestZero(zb, hb, float(level), (lo, hi), at_b)


def hmax_curve(z_values: Sequence[float], p1: float = DEFAULT_P1, p2: float = DEFAULT_P2, level: float = 1.0,
               weight: Weight | WeightRule | None = None, method: str = "exact", refine: bool = True) -> HmaxCurve:
    """``h_max(z)`` on the given zeros (Figs. 4 and 5), with the refined best zero.

    Zeros that are not admissible (on a pole, between ``p1`` and ``p2``) get
    ``nan`` and their reason in ``status``.

    Parameters
    ----------
    z_values : sequence of float
        The zeros (1/s) at which to compute ``h_max``; ``math.inf`` allowed.
    p1, p2 : float
        The plant's unstable poles (1/s), ``0 < p1 < p2`` (default: the paper's 2.24 and 6.101).
    level : float
        Threshold of ``h_max(level) = sup {h : gamma_h < level}`` (1: the small-gain bound).
    weight : Weight, callable or None
        ``Wo``; a callable ``z -> Weight`` chooses it per zero; default the paper's eqs. 10-12.
    method : {"exact", "pade", "convex"}
        Solver of :func:`synth.hinf.h_max`.
    refine : bool
        Refine the best grid zero by bounded Brent search between its neighbours (result in
        ``best``).
    """
    z = np.asarray(list(z_values), dtype=float)
    if z.size == 0:
        raise SynthError("no zeros given")
    hs, st = _curve_values(z, p1, p2, level, weight, method)
    best = None
    if refine and np.any(np.isfinite(hs)):
        k = int(np.nanargmax(np.where(np.isfinite(hs), hs, -np.inf)))
        zs = np.sort(z)
        idx = int(np.searchsorted(zs, z[k]))
        a = zs[max(idx - 1, 0)]
        b = zs[min(idx + 1, zs.size - 1)]
        if (a < p1 < b) or (a < p2 < b) or a == b:
            best = BestZero(float(z[k]), float(hs[k]), float(level), (float(zs[0]), float(zs[-1])))
        else:
            def neg(x):
                return -hmax_at_zero(x, p1, p2, level, weight).h_max

            res = minimize_scalar(neg, bounds=(a, b), method="bounded", options={"xatol": 1e-7})
            zb, hb = (float(res.x), float(-res.fun)) if -res.fun >= hs[k] else (float(z[k]), float(hs[k]))
            at_b = zb in (float(zs[0]), float(zs[-1])) or abs(zb - zs[0]) < 1e-6 or abs(zb - zs[-1]) < 1e-6
            best = BestZero(zb, hb, float(level), (float(zs[0]), float(zs[-1])), bool(at_b))
    return HmaxCurve(z, hs, st, float(level), float(p1), float(p2), best)


@dataclass(frozen=True, eq=False)
class SensorCurve(Display):
    """``h_max`` against the sensor position ``lr`` on link 2 of the acrobot.

    Attributes
    ----------
    lr, z, h_max : numpy.ndarray
        Positions (m), the zero they give (``nan`` if imaginary, ``inf`` at
        infinity) and the maximal delay (``nan`` where not applicable).
    status : tuple of str
        ``"ok"``, ``"imaginary zeros"``, ``"parity interlacing fails"``, ...
    best_lr, best_z, best_h_max : float
        The best position found (refined), its zero and ``h_max``.
    best_is_supremum : bool
        The best value is approached at the end of an admissible run (for
        example at the position where the zero goes to infinity).
    level, p1, p2 : float
    """

    _headline = (("best_lr", "m"), "best_z", ("best_h_max", "s"), "best_is_supremum", "level")

    lr: np.ndarray
    z: np.ndarray
    h_max: np.ndarray
    status: tuple[str, ...]
    best_lr: float
    best_z: float
    best_h_max: float
    best_is_supremum: bool
    level: float
    p1: float
    p2: float

    def to_pandas(self):
        """The curve as a :class:`pandas.DataFrame` indexed by the sensor position ``lr`` (pandas optional).

        Returns
        -------
        pandas.DataFrame
            Columns ``z`` (the zero, ``nan`` if imaginary), ``h_max`` (s) and ``status``.

        Raises
        ------
        SynthError
            When pandas is not installed.
        """
        return data_frame({"lr": self.lr, "z": self.z, "h_max": self.h_max, "status": list(self.status)},
                          index="lr")

    def to_dict(self) -> dict:
        # the JSON schema (docs/json.md): the best point under ``best`` as in HmaxCurve; null where a
        # point has no finite value (``status`` says why)
        return {"lr": self.lr.tolist(), "z": finite_or_none(self.z), "h_max": finite_or_none(self.h_max),
                "status": list(self.status),
                "best": {"lr": self.best_lr, "z": self.best_z, "h_max": self.best_h_max,
                         "level": self.level, "is_supremum": self.best_is_supremum},
                "level": self.level, "p1": self.p1, "p2": self.p2}


def _at_lr(lr: float, params: AcrobotParams, p1: float, p2: float, level: float):
    """``(z, h_max, status)`` at one sensor position."""
    z = acrobot_zero(lr, params)
    if z is None:
        return math.nan, math.nan, "imaginary zeros"
    if z == 0.0:
        return 0.0, math.nan, "zero at the origin"
    try:
        r = hmax_at_zero(z, p1, p2, level)
    except NotStronglyStabilizableError:
        return z, math.nan, "parity interlacing fails"
    except InvalidSystemError as exc:
        return z, math.nan, str(exc)
    return z, r.h_max, r.status


def sensor_curve(lr_values: Sequence[float] | None = None, params: AcrobotParams = AcrobotParams(),
                 level: float = 1.0, lr_range: tuple[float, float] = (0.0, 2.0 / 3.0),
                 points: int = 200) -> SensorCurve:
    """``h_max`` against the sensor position (Fig. 3 composed with Figs. 4-5), with the best ``lr``.

    Parameters
    ----------
    lr_values : sequence of float, optional
        Positions (m); default ``points`` values spread over ``lr_range``.
    params : AcrobotParams
        The acrobot (poles ``p1, p2`` are taken from it).
    level : float
        Threshold of ``gamma_h < level``.
    lr_range : tuple of float
        ``(start, stop)`` positions (m) sampled when ``lr_values`` is not given.
    points : int
        Number of positions sampled over ``lr_range`` when ``lr_values`` is not given.

    Returns
    -------
    SensorCurve
        The best position is refined by bounded Brent search between the
        neighbours of the best sample, within a run of admissible positions.
    """
    p1, p2 = acrobot_poles(params)
    lr_inf = sensor_positions_for_zero(math.inf, params)
    if lr_values is None:
        lo, hi = float(lr_range[0]), float(lr_range[1])
        if not lo < hi:
            raise SynthError(f"lr range needs START < STOP, got {lr_range}")
        lr = np.linspace(lo, hi, points)
        # the zero runs to infinity in a tiny neighbourhood of lr_inf: sample that point itself
        if lr_inf and lo <= lr_inf[0] <= hi:
            lr = np.unique(np.append(lr, lr_inf[0]))
    else:
        lr = np.asarray(list(lr_values), dtype=float)
    if lr.size == 0:
        raise SynthError("no sensor positions given")
    zs, hs, st = [], [], []
    for x in lr:
        z, hm, s = _at_lr(float(x), params, p1, p2, level)
        zs.append(z)
        hs.append(hm)
        st.append(s)
    hs_a = np.array(hs, dtype=float)
    if not np.any(np.isfinite(hs_a)):
        raise SynthError("no sensor position in the range gives a real zero with parity interlacing")
    k = int(np.nanargmax(np.where(np.isfinite(hs_a), hs_a, -np.inf)))
    order = np.argsort(lr)
    pos = int(np.where(order == k)[0][0])
    nb = [order[j] for j in (pos - 1, pos + 1) if 0 <= j < lr.size and np.isfinite(hs_a[order[j]])]
    best_lr, best_h = float(lr[k]), float(hs_a[k])
    if nb:
        a = min([lr[k]] + [lr[j] for j in nb])
        b = max([lr[k]] + [lr[j] for j in nb])

        def neg(x):
            _, hm, _ = _at_lr(float(x), params, p1, p2, level)
            return -hm if np.isfinite(hm) else 0.0

        res = minimize_scalar(neg, bounds=(a, b), method="bounded", options={"xatol": 1e-9})
        if -res.fun > best_h:
            best_lr, best_h = float(res.x), float(-res.fun)
    edge = len(nb) < 2
    if lr_inf and lr.min() <= lr_inf[0] <= lr.max():
        _, h_inf, _ = _at_lr(lr_inf[0], params, p1, p2, level)
        if np.isfinite(h_inf) and h_inf > best_h:
            # the supremum over the run (p2, inf) of zeros: approached as the zero goes to infinity
            best_lr, best_h, edge = float(lr_inf[0]), float(h_inf), True
    best_z = acrobot_zero(best_lr, params)
    return SensorCurve(lr, np.array([np.nan if v is None else v for v in zs], dtype=float), hs_a, tuple(st),
                       best_lr, math.nan if best_z is None else float(best_z), best_h, bool(edge),
                       float(level), float(p1), float(p2))


def best_sensor_position(params: AcrobotParams = AcrobotParams(), level: float = 1.0,
                         lr_range: tuple[float, float] = (0.0, 2.0 / 3.0), points: int = 121) -> SensorCurve:
    """The sensor position on ``lr_range`` that maximizes ``h_max`` (see :func:`sensor_curve`).

    Parameters
    ----------
    params : AcrobotParams
        The acrobot (poles ``p1, p2`` are taken from it).
    level : float
        Threshold of ``gamma_h < level``.
    lr_range : tuple of float
        ``(start, stop)`` range of sensor positions (m) on link 2.
    points : int
        Number of positions sampled over ``lr_range`` before the refinement.
    """
    return sensor_curve(None, params, level, lr_range, points)
