r"""A certified ceiling on the delay margin any LTI controller can reach.

Let a finite-dimensional LTI controller ``C`` (stable or not) keep
``P e^{-tau s}`` stable for every ``tau in [0, h)``; ``T = PC / (1 + PC)``.

**Lemma 1 (all-pass).**  ``C`` stabilizes ``P A_a``, ``A_a = (1 - a s)/(1 + a s)``,
for every ``a in [0, h/2]``.  *Proof.* ``A_a(jw) = e^{-j 2 atan(a w)}`` and
``2 atan(a w) < 2 a w <= w h``, so ``A_a(jw) = e^{-j w tau}`` with ``tau < h``.
Along ``a`` from 0 (where the extra root ``-1/a`` comes in from ``-inf``), a root
of the loop ``P A_a`` can reach the closed right half plane only through
``1 + L(jw) A_a(jw) = 0``, which would be a root of the delayed loop at
``tau < h``.

**Lemma 2 (the function F).**  The characteristic function of ``P A_a`` with
``C`` is that of ``P`` times ``1 + a s (1 - 2T(s))``.  By Lemma 1 the factor has
no zero in the closed right half plane, so ``F(s) = s (2T(s) - 1)`` never takes
a value in ``[2/h, inf)`` there.

**Lemma 3 (positive real).**  ``G = sqrt(2/h - F)`` (principal root) is analytic
with ``Re G > 0`` in the open right half plane, and ``G(conj s) = conj G(s)``.
Since ``T(p_i) = 1`` at unstable poles and ``T(z_j) = 0`` at right-half-plane
zeros, ``G(p_i) = sqrt(2/h - p_i)`` and ``G(z_j) = sqrt(2/h + z_j)``.  Hence

* **(cut)** ``2/h - p_i`` is not in ``(-inf, 0]``: for a real pole, ``h < 2/p_i``;
* **(Pick)** ``[(G_i + conj G_k) / (s_i + conj s_k)] >= 0`` over all points.

**Monotonicity.**  If a positive-real ``G_h`` interpolates the data of ``h``,
``sqrt(G_h^2 + 2/h' - 2/h)`` interpolates those of ``h' < h`` and is positive
real (``G_h^2`` avoids ``(-inf, 0]``, so does ``G_h^2 + c`` for ``c > 0``).  So
the Pick test passes on an interval ``(0, h*)``: bisection finds ``h*``.

**Lemma 4 (reweighting).**  For ``w >= 2 pi / h`` every phase ``e^{-j w tau}``
is reached by some ``tau < h``, so ``|L(jw)| != 1`` there; by continuity and
``|L(j inf)| < 1``, ``|L(jw)| < 1``, i.e. ``Re T(jw) < 1/2``, and then
``Im F(jw) < 0`` and ``G(jw)`` lies in the closed first quadrant (its
conjugate for ``w <= -2 pi/h``).  For ``w0 >= 2 pi / h`` and
``0 <= kappa <= 1/2`` the weight ``W = (1 + s^2/w0^2)^(-kappa)`` (principal
power; ``1 + s^2/w0^2`` avoids ``(-inf, 1]`` in the open right half plane) is
positive on ``|w| < w0`` and has phase ``-/+ pi kappa`` on ``|w| > w0``, so
``G W`` has boundary values with ``Re >= 0``.  It grows at most like
``|s|^{1/2}`` at infinity and like ``|s -/+ j w0|^{-1/2}`` at ``+-j w0``, so by
Phragmén-Lindelöf ``G W`` is positive real: the Pick test with values
``G_k W(s_k)`` is necessary too.  Each ``(w0, kappa)`` gives its own test; a
failure of any of them at ``h`` proves ``h`` out of reach.  (The family is not
known to be monotone in ``h``, so the bisection returns a certified failure
point ``hi`` and a bracket ``lo < hi`` in which the transition lies.)  Of these
weights, ``kappa = 1/2``, ``w0 = 2 pi / h`` uses the most: its phase is ``-pi/2``
on all of ``w > w0`` (the whole first quadrant is turned into the right half
plane) and ``0`` below; on every plant tried it is the weight that binds, and a
400-point grid gives the same ceilings as :data:`WEIGHT_GRID`.

**Lemma 5 (with norm bounds, pointwise).**  At real ``sigma > 0``, ``T(sigma)``
is real and ``T(sigma) = 1/2 + (2/h - G(sigma)^2) / (2 sigma)``.  The
positive-real extension of each (weighted) Pick problem bounds ``G(sigma)`` to
an interval, hence ``T(sigma)``.  With ``||S|| <= M``, the Nevanlinna-Pick
extension of ``S / M`` (``S(p_i) = 0``, ``S(z_j) = 1``) bounds ``S(sigma) = 1 -
T(sigma)``.  With ``||KS|| <= K``: ``KS = B V`` with ``B`` the Blaschke product
of the unstable poles, ``||V|| = ||KS||`` and ``V(p_i) = 1 / (P B)(p_i)``
(``T(p_i) = 1``), so the extension of ``V / K`` bounds
``T(sigma) = (P B)(sigma) V(sigma)``.  The intervals must intersect at every
``sigma``; an empty intersection proves ``h`` out of reach under the bound.
The intervals come from Cholesky solves in floating point and only propose
points (gaps above ``1e-9`` relative to the interval ends); a gap counts when
:mod:`synth.limits.pointwise` proves it with four certified Pick tests (a value
in the gap refused by both problems, one inside each interval admitted), so a
pointwise failure is a proof like the eigenvalue tests'.

**Lemma 6 (with ``||S|| <= M``, joint).**  The identity behind Lemma 5,
``G(s)^2 = 2/h - s + 2 s S(s)``, holds at all points at once, so the values
``g_k = G(sigma_k) > 0`` at 6 to 10 real points (geometric from half the
smallest ``|p_i|, |z_j|`` to twice the largest) must satisfy the positive-real
Pick tests (plain, and reweighted with ``w0 = 2 pi / h``, ``kappa = 1/2``)
*and*, through ``S(sigma_k) = 1/2 - (2/h - g_k^2) / (2 sigma_k)``, the
Nevanlinna-Pick test with bound ``M``, over the poles, zeros and all six
points together.  :mod:`synth.limits.joint` proves the absence of such ``g``
with a convex relaxation (``t = g^2`` replaced by ``g^2 <= t <=`` the chord on
a certified box: a larger feasible set, so its infeasibility is a proof) whose
Clarabel dual certificate is re-checked with rounding bounds.  The joint test
contains Lemma 5 at those points and couples them; it runs after the pointwise
bisection, on the grid ``h_pointwise k / 2^14`` (the relaxation's optimal
slack, continuous in ``h``, guides the steps: Illinois regula falsi; only
certified failures move the upper end; a grid fixed relative to
``h_pointwise`` keeps the result scale-exact).  Every
``h`` at which a test fails is a ceiling on its own (a controller with a larger
margin would pass at ``h``), so no monotonicity in ``h`` is needed for validity.

**Lemma 7 (with ``||KS|| <= K``, joint).**  ``V = K S / B`` is analytic with
``|V| <= K``, ``V(p_i) = 1 / (P B)(p_i)`` and ``V(sigma) = T(sigma) / (P
B)(sigma)``, affine in ``G(sigma)^2`` (:mod:`synth.limits.joint`), so its
Nevanlinna-Pick test over the poles and the same real points joins the
positive-real tests in the same relaxation, in place of or beside the block of
``S`` when both bounds are given.  The pointwise KS test often fails far from
the poles and zeros (``sigma`` up to 100 times the largest ``|p_i|``, or below
the smallest), so with ``||KS|| <= K`` the points are extended geometrically
toward the point where the pointwise test fails at its ceiling (at most 3 more,
ratio at most about 3).  The values ``V(p_i)`` and ``(P B)(sigma_k)`` are
those of the factored plant (the computed poles and zeros, as every other test
here uses them), one product with a proven rounding bound
(:mod:`synth.limits.factored`), so a KS failure is certified like the others.

Points on the imaginary axis are dropped (fewer conditions: still necessary).
All computations run in ``s / scale`` with ``scale`` a power of two, so results
scale exactly: ``ceiling(P(s / alpha)) = ceiling(P) / alpha``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ..core.display import Display
from ..core.status import SolveStatus
from ..errors import InvalidSystemError
from ..lti import SystemLike
from .factored import FactoredValues, blaschke_scaled_values
from .joint import PositiveRealBlock, control_sensitivity_block, joint_test, sensitivity_block
from .pick import (
    bounded_real_floor,
    bounded_real_interval,
    positive_real_interval,
    positive_real_pick,
)
from .points import InterpolationData, interpolation_data
from .pointwise import control_sensitivity_source, positive_real_source, proven_gap, sensitivity_source

__all__ = ["WEIGHT_GRID", "CeilingResult", "delay_margin_ceiling"]

_EPS = np.finfo(float).eps
# (w0 h / (2 pi), kappa) pairs of the reweighted tests
WEIGHT_GRID: tuple[tuple[float, float], ...] = tuple(
    (float(f), float(k)) for k in (0.125, 0.25, 0.375, 0.5) for f in np.geomspace(1.0, 16.0, 9))
_WEIGHT_ORDER = tuple(sorted(WEIGHT_GRID, key=lambda fk: (-fk[1], fk[0])))
# real points sigma / max |s_k| of the pointwise test
_SIGMA = np.geomspace(1e-3, 1e3, 121)
_RTOL = 1e-11
_GAP_RTOL = 1e-9
# the joint test's real points: geometric from half the smallest |s_k| to twice the largest,
# at most a ratio _JOINT_RATIO apart, between _JOINT_MIN and _JOINT_MAX of them
_JOINT_RATIO = 1.8
_JOINT_MIN, _JOINT_MAX = 6, 10
# the pointwise test's failure point, when outside that range, is reached in at most this many more points
_JOINT_EXTEND, _JOINT_EXTEND_RATIO = 3, 3.0
_JOINT_STEPS = 2 ** 14  # the joint ceiling is a multiple of h_pointwise / _JOINT_STEPS
# the positive-real functions of the joint test: plain G and G (1 + s^2/w0^2)^(-1/2) at w0 = 2 pi / h
# (w0 h / 2 pi = 2 and 4 as well changed no ceiling of the paper's plant in the fifth digit, at 40 % more CPU)
_JOINT_WEIGHTS = ((1.0, 0.0), (1.0, 0.5))


@dataclass(frozen=True, kw_only=True)
class CeilingResult(Display):
    """A certified upper bound on the delay margin of every LTI controller.

    Attributes
    ----------
    ceiling : float
        No finite-dimensional LTI controller (meeting the bounds, if given)
        keeps the loop stable for every delay below this (seconds); ``inf``
        without unstable poles, ``0`` when a bound is below its floor.
    lower : float
        The bisection bracket ``[lower, ceiling]``: at ``lower`` no test failed.
    status : SolveStatus
        ``OK``; ``INFEASIBLE`` (a bound below its floor: no controller at all);
        ``CAPPED`` (no test failed up to the cap: ``ceiling`` is ``inf``).
    binding : str
        The test that gave ``ceiling``: ``"no unstable poles"``, ``"pick"``,
        ``"reweighted"``, ``"sensitivity bound"`` (pointwise),
        ``"joint sensitivity bound"``, ``"control-sensitivity bound"``
        (pointwise), ``"joint control-sensitivity bound"``, ``"joint
        sensitivity and control-sensitivity bounds"`` (both bounds given, the
        joint test fails with both blocks but with neither alone) or
        ``"infeasible bound"``.
    pick_ceiling : float
        The ceiling of the plain Pick test (with the real-pole cut) alone.
    pointwise_ceiling : float or None
        Under bounds: the ceiling of the tests without the joint test
        (Lemma 5 and the unbounded tests); ``None`` without bounds.
    reweighted_ceiling : float
        The ceiling with the reweighted tests as well (before norm bounds).
    weight : dict or None
        ``{"w0_h": ..., "kappa": ...}`` of the failing weight at ``ceiling``
        when a reweighted test binds.
    sigma : float or None
        The real point where the intervals do not meet, when a bound binds.
    max_sensitivity, max_control_sensitivity : float or None
        The bounds the ceiling holds under.
    reason : str
        One sentence on how the ceiling was obtained.
    data : InterpolationData or None
        The plant's right-half-plane poles and zeros and frequency scale the
        tests were run on (not compared; :meth:`to_dict` merges in its fields).
    """

    _headline = (("ceiling", "s"), ("lower", "s"), "binding", "status")

    ceiling: float
    lower: float
    status: SolveStatus
    binding: str
    pick_ceiling: float
    reweighted_ceiling: float
    weight: dict | None = None
    pointwise_ceiling: float | None = None
    sigma: float | None = None
    max_sensitivity: float | None = None
    max_control_sensitivity: float | None = None
    reason: str = ""
    data: InterpolationData | None = field(default=None, repr=False, compare=False)

    def fraction(self, margin: float) -> float:
        """``margin / ceiling``: how much of what is possible a design reaches.

        Parameters
        ----------
        margin : float
            A verified delay margin (seconds).

        Returns
        -------
        float
            In ``[0, 1]`` for any valid margin; ``0`` for an infinite ceiling
            and NaN for an infeasible bound (ceiling 0).
        """
        if self.ceiling == 0.0:
            return math.nan
        return float(margin) / self.ceiling

    def to_dict(self) -> dict:
        out = {k: getattr(self, k) for k in ("ceiling", "lower", "status", "binding", "pick_ceiling",
                                                "reweighted_ceiling", "weight", "pointwise_ceiling", "sigma",
                                                "max_sensitivity",
                                                "max_control_sensitivity", "reason")}
        out["status"] = self.status.value
        if self.data is not None:
            out.update(self.data.to_dict())
        return out


@dataclass(frozen=True)
class _Problem:
    """Normalized data: points s / scale and their kinds."""

    poles: np.ndarray
    zeros: np.ndarray
    cut: float  # normalized h must stay below this (real poles), inf otherwise

    @property
    def points(self) -> np.ndarray:
        return np.concatenate([self.poles, self.zeros])

    def values(self, hn: float) -> tuple[np.ndarray, np.ndarray]:
        """``G_k`` at normalized ``h`` and their error bounds."""
        w = 2.0 / hn
        arg = np.concatenate([w - self.poles, w + self.zeros])
        g = np.sqrt(arg)
        mag = w + np.abs(self.points)
        err = 4.0 * _EPS * (np.abs(g) + mag / np.maximum(2.0 * np.abs(g), 1e-300))
        return g, err


def _weight(s: np.ndarray, w0: float, kappa: float) -> np.ndarray:
    return np.power(1.0 + (s / w0) ** 2, -kappa)


def _weighted(s: np.ndarray, g: np.ndarray, err: np.ndarray, hn: float, f: float, kappa: float,
              sig: np.ndarray | None = None) -> tuple:
    """``(G W at s, its error bounds, W at s, W at sig)`` for the weight ``w0 h / 2 pi = f``, ``kappa``.

    ``W(sig)`` is real on the positive axis (``None`` without ``sig``); the
    weight's own rounding enters the bounds as ``8 eps |G W|``.
    """
    if kappa == 0.0:
        W = np.ones(s.shape, complex)
        Ws = None if sig is None else np.ones(sig.shape)
    else:
        w0 = 2.0 * math.pi * f / hn
        W = _weight(s, w0, kappa)
        Ws = None if sig is None else np.real(_weight(sig.astype(complex), w0, kappa))
    vals = g * W
    return vals, err * np.abs(W) + 8 * _EPS * np.abs(vals), W, Ws


def _plain_fails(pb: _Problem, hn: float) -> bool:
    if hn >= pb.cut:
        return True
    g, err = pb.values(hn)
    return positive_real_pick(pb.points, g, err).fails


def _refined_fails(pb: _Problem, hn: float) -> bool:
    """The plain or a reweighted Pick test fails at ``hn`` (the unbounded tests)."""
    return _plain_fails(pb, hn) or _weighted_failure(pb, hn, first=True) is not None


def _weighted_failure(pb: _Problem, hn: float, first: bool = False) -> tuple[float, float] | None:
    """The weight of the grid whose test fails worst at ``hn`` (``None`` if all pass).

    With ``first``, the first failing weight (the strongest, ``kappa = 1/2``, is tried first).
    """
    g, err = pb.values(hn)
    s = pb.points
    worst = None
    for f, kappa in _WEIGHT_ORDER:
        vals, errs, _, _ = _weighted(s, g, err, hn, f, kappa)
        t = positive_real_pick(s, vals, errs)
        if t.fails and (worst is None or t.min_eigenvalue < worst[0]):
            worst = (t.min_eigenvalue, f, kappa)
            if first:
                break
    return None if worst is None else (worst[1], worst[2])


@dataclass(frozen=True)
class _Bounds:
    """The norm bounds of the pointwise test and, under a KS bound, its data on the sigma grid."""

    M: float | None
    K: float | None
    ks: _KSData | None  # V(p_i) and (P B)(sigma) on the sigma grid, with their proven errors


# (w0 h / (2 pi), kappa) of the pointwise test's positive-real problems
_POINTWISE_WEIGHTS = ((1.0, 0.0), (1.0, 0.5), (2.0, 0.5), (4.0, 0.5))
# candidate points (largest gaps first) the pointwise test tries to prove at one h
_POINTWISE_TRIES = 4


def _t_intervals(pb: _Problem, hn: float, sig: np.ndarray) -> list:
    """Per positive-real problem of Lemma 5: ``(name, values, errors, W(sigma), lo, hi)``.

    ``lo, hi``: the interval of ``T(sigma)`` (floating point) implied by the
    extension interval of ``G W``; NaN where it is empty.
    """
    g, err = pb.values(hn)
    s = pb.points
    w = 2.0 / hn
    out = []
    for f, kappa in _POINTWISE_WEIGHTS:
        vals, errs, _, Ws = _weighted(s, g, err, hn, f, kappa, sig)
        iv = positive_real_interval(s, vals, sig)
        if iv is None:
            continue
        glo, ghi = iv[0] / Ws, iv[1] / Ws
        glo = np.maximum(glo, 0.0)
        tlo = 0.5 + (w - ghi ** 2) / (2.0 * sig)
        thi = 0.5 + (w - glo ** 2) / (2.0 * sig)
        out.append((f"positive real (w0 h / 2 pi = {f:g}, kappa = {kappa:g})", vals, errs, Ws, tlo, thi))
    return out


def _pointwise_failure(pb: _Problem, bd: _Bounds, hn: float, sig: np.ndarray, s_iv, v_iv) -> tuple[float, str] | None:
    """A *proven* failure of Lemma 5 at ``hn``: ``(sigma, bound)``, or ``None``.

    The intervals on the grid (Cholesky solves, floating point) propose the
    points with the largest gaps between the positive-real intervals of
    ``T(sigma)`` and a bound's; a point counts only when
    :func:`synth.limits.pointwise.proven_gap` proves the gap with certified
    Pick tests, so a failure is a proof like every other test's.
    """
    tiv = _t_intervals(pb, hn, sig)
    lo = np.full(sig.shape, -np.inf)
    hi = np.full(sig.shape, np.inf)
    for *_, tlo, thi in tiv:
        lo = np.fmax(lo, np.where(np.isnan(tlo), np.inf, tlo))
        hi = np.fmin(hi, np.where(np.isnan(thi), -np.inf, thi))
    sources = []
    if s_iv is not None:
        # T = 1 - M y
        sources.append(("sensitivity bound", 1.0 - bd.M * s_iv[1], 1.0 - bd.M * s_iv[0]))
    if v_iv is not None:
        a = bd.ks.pb_sigma * bd.K * v_iv[0]
        b = bd.ks.pb_sigma * bd.K * v_iv[1]
        sources.append(("control-sensitivity bound", np.minimum(a, b), np.maximum(a, b)))
    candidates = []
    for name, slo, shi in sources:
        L = np.fmax(lo, slo)
        H = np.fmin(hi, shi)
        gap = (L - H) / (1.0 + np.abs(L) + np.abs(H))
        gap = np.where(np.isnan(gap), np.inf, gap)
        candidates += [(float(gap[k]), k, name, slo[k], shi[k]) for k in np.flatnonzero(gap > _GAP_RTOL)]
    candidates.sort(key=lambda c: -c[0])
    w = 2.0 / hn
    for _, k, name, slo, shi in candidates[:_POINTWISE_TRIES]:
        x = float(sig[k])
        tests = [positive_real_source(nm, pb.points, vals, errs, x, float(Ws[k]), w, float(tlo[k]), float(thi[k]))
                 for nm, vals, errs, Ws, tlo, thi in tiv]
        if name == "sensitivity bound":
            tests.append(sensitivity_source(pb.points, len(pb.poles), bd.M, x, float(slo), float(shi)))
        else:
            ks = bd.ks
            tests.append(control_sensitivity_source(pb.poles, ks.pole_values, ks.pole_errors, float(ks.pb_sigma[k]),
                                                    float(ks.pb_errors[k]), bd.K, x, float(slo), float(shi)))
        if proven_gap(tests) is not None:
            return x, name
    return None


def _joint_points(pts: np.ndarray, extra: float | None = None) -> np.ndarray:
    """Real points of the joint test (scale with the plant: they follow the points themselves).

    ``extra``: the real point where the pointwise test fails at its ceiling.
    When it lies outside the range (by more than ``sqrt(_JOINT_RATIO)``, as
    the ``||KS||`` test often does: its failures sit far above or below the
    poles and zeros), the range is extended to it geometrically, in at most
    ``_JOINT_EXTEND`` steps of ratio at most ``_JOINT_EXTEND_RATIO`` or so
    (inside the range the points are already within ``sqrt(_JOINT_RATIO)``
    of it; a point closer than that to another one only makes the Cauchy
    matrices worse conditioned).
    """
    a, b = 0.5 * float(np.min(np.abs(pts))), 2.0 * float(np.max(np.abs(pts)))
    k = int(np.clip(math.ceil(math.log(b / a) / math.log(_JOINT_RATIO)) + 1, _JOINT_MIN, _JOINT_MAX))
    base = np.geomspace(a, b, k)
    if extra is None or not math.isfinite(extra) or extra <= 0:
        return base
    root = math.sqrt(_JOINT_RATIO)
    if extra > b * root:
        end = b
    elif extra < a / root:
        end = a
    else:
        return base
    n = max(1, min(_JOINT_EXTEND, math.ceil(abs(math.log(extra / end)) / math.log(_JOINT_EXTEND_RATIO))))
    return np.sort(np.concatenate([base, np.geomspace(end, extra, n + 1)[1:]]))


@dataclass(frozen=True)
class _KSData:
    """Data of ``V = K S / B`` for the joint test: ``V(p_i)`` and ``(P B)(sigma_k)``, with proven error bounds."""

    K: float
    pole_values: np.ndarray
    pole_errors: np.ndarray
    pb_sigma: np.ndarray
    pb_errors: np.ndarray


def _ks_data(data: InterpolationData, at_poles: FactoredValues, jsig: np.ndarray, K: float) -> _KSData:
    """``V(p_i) = 1 / (P B)(p_i)`` and ``(P B)(sigma_k)`` (``sigma_k`` normalized) of the factored plant.

    :func:`synth.limits.factored.blaschke_scaled_values` gives the values with
    proven rounding bounds; here they become bounds on ``1 / (P B)(p_i)`` and on
    the real part at the real points (the exact value there is real: the root
    sets are closed under conjugation; the computed imaginary part is added to
    the bound all the same).  ``at_poles``: the values at ``data.poles``.
    """
    rel = at_poles.errors / np.abs(at_poles.values)
    # 1 / (x (1 + d)) = (1 / x) (1 - d / (1 + d)): relative error rel / (1 - rel), plus the reciprocal's rounding
    vv = 1.0 / at_poles.values
    verr = np.where(rel < 0.5, rel / (1.0 - rel) + 4 * _EPS, np.inf) * np.abs(vv)
    at_sig = blaschke_scaled_values(data, jsig * data.scale)
    pbs = np.real(at_sig.values)
    perr = at_sig.errors + np.abs(at_sig.values.imag)
    perr = np.where(np.isfinite(perr) & (pbs != 0.0), perr, np.inf)  # (P B)(sigma) = 0: no claim from that point
    return _KSData(K=K, pole_values=vv, pole_errors=verr, pb_sigma=pbs, pb_errors=perr)


def _joint_fails(pb: _Problem, hn: float, sig: np.ndarray, M: float | None = None,
                 ks: _KSData | None = None) -> tuple[bool, float]:
    """The joint test of :mod:`synth.limits.joint` at normalized ``hn``: (certified failure, solver slack).

    The bounded maps: ``S / M`` with ``M``, ``V / K`` with ``ks``, or both.
    """
    if hn >= pb.cut:
        return True, math.nan
    g, err = pb.values(hn)
    s = pb.points
    blocks = []
    for f, kappa in _JOINT_WEIGHTS:
        vals, errs, W, Ws = _weighted(s, g, err, hn, f, kappa, sig)
        blocks.append(PositiveRealBlock(values=vals, errors=errs, sigma_weights=Ws, point_weights=W))
    bounded = []
    if M is not None:
        S0 = np.concatenate([np.zeros(len(pb.poles)), np.ones(len(pb.zeros))])
        bounded.append(sensitivity_block(s, S0, sig, 2.0 / hn, M))
    if ks is not None:
        bounded.append(control_sensitivity_block(pb.poles, ks.pole_values, ks.pole_errors, ks.pb_sigma,
                                                 ks.pb_errors, sig, 2.0 / hn, ks.K))
    res = joint_test(s, blocks, bounded, sig)
    return res.fails, res.slack


def _bracket_by_slack(test, hi: float, steps: int) -> tuple[float, float]:
    """Bracket ``[lo, hi]`` on the grid ``hi k / steps`` (``hi`` a known failure point).

    ``test(h) -> (fails, slack)``; ``fails`` decides every move (certified),
    the slack (continuous in ``h``, positive where the relaxation is feasible)
    only chooses the next grid point: Illinois regula falsi when both ends
    have a slack of the right sign, bisection otherwise.  A first probe one
    grid step below ``hi`` ends the search at once when the test passes there.
    The grid is fixed relative to ``hi`` (which scales with the plant), so a
    rescaled plant meets the same grid points and the same decisions.
    """
    def at(k):
        return hi * k / steps

    fails, tau = test(at(steps - 1))
    if not fails:
        return at(steps - 1), hi
    lo_k, t_lo = 0, math.nan
    hi_k, t_hi = steps - 1, (tau if tau < 0 else math.nan)
    side = -1
    while hi_k - lo_k > 1:
        k = (lo_k + hi_k) // 2
        if t_lo > 0 and t_hi < 0:
            c = hi_k - t_hi * (hi_k - lo_k) / (t_hi - t_lo)
            k = min(max(round(c), lo_k + 1), hi_k - 1)
        fails, tau = test(at(k))
        if fails:
            hi_k, t_hi = k, (tau if tau < 0 else math.nan)
            if side == -1:
                t_lo *= 0.5  # Illinois: the end that stays twice has its slack halved
            side = -1
        else:
            lo_k, t_lo = k, (tau if tau > 0 else math.nan)
            if side == 1:
                t_hi *= 0.5
            side = 1
    return at(lo_k), at(hi_k)


def _bisect(fails, hi: float, lo_start: float) -> tuple[float, float]:
    """Bracket ``[lo, hi]`` with ``fails(hi)`` certain and ``fails(lo)`` false."""
    lo = lo_start
    for _ in range(200):
        if not fails(lo):
            break
        hi, lo = lo, lo / 2.0
    else:  # pragma: no cover - the tests pass as h -> 0
        return 0.0, hi
    while hi - lo > _RTOL * hi:
        mid = 0.5 * (lo + hi)
        if fails(mid):
            hi = mid
        else:
            lo = mid
    return lo, hi


def _upper(fails, start: float, cap: float = 2.0 ** 40) -> float:
    h = start
    while h <= cap:
        if fails(h):
            return h
        h *= 2.0
    return math.inf


def _check_bound(value: float | None, name: str) -> float | None:
    if value is None:
        return None
    v = float(value)
    if not math.isfinite(v) or v <= 0:
        raise InvalidSystemError(f"{name} must be a positive finite number, got {value!r}")
    return v


def _normalized(data: InterpolationData) -> _Problem:
    poles = np.array(data.poles, complex) / data.scale
    zeros = np.array(data.zeros, complex) / data.scale
    real = [p.real for p in poles if p.imag == 0.0]
    cut = 2.0 / max(real) if real else math.inf
    return _Problem(poles, zeros, cut)


@functools.lru_cache(maxsize=128)
def _unbounded_stage(poles: bytes, zeros: bytes, cut: float) -> tuple:
    """The tests without norm bounds on the normalized points (given as the bytes of their arrays).

    ``(p_lo, p_hi, r_lo, r_hi, binding, (f, kappa) or None)``: the brackets of the plain Pick test
    (with the pole cut) and of the reweighted tests, the test that binds and its failing weight.  A
    deterministic function of the normalized points, memoized per process: every bounded ceiling of a
    plant starts from it (0.1 to 0.2 s of CPU on the paper's plant), and a rescaled plant by a power
    of two has the same normalized points.
    """
    pb = _Problem(np.frombuffer(poles, complex), np.frombuffer(zeros, complex), cut)
    start = pb.cut if math.isfinite(pb.cut) else 1.0
    plain_hi = pb.cut if math.isfinite(pb.cut) else _upper(lambda h: _plain_fails(pb, h), start)
    if math.isfinite(plain_hi):
        p_lo, p_hi = _bisect(lambda h: _plain_fails(pb, h), plain_hi, plain_hi * (1 - 1e-12))
    else:
        p_lo, p_hi = math.inf, math.inf

    refined_fails = functools.partial(_refined_fails, pb)

    r_hi0 = p_hi if math.isfinite(p_hi) else _upper(refined_fails, start)
    if math.isfinite(r_hi0):
        r_lo, r_hi = _bisect(refined_fails, r_hi0, r_hi0)
    else:
        r_lo, r_hi = math.inf, math.inf
    binding = "reweighted" if r_hi < p_hi else ("pole cut" if p_hi >= pb.cut else "pick")
    fk = _weighted_failure(pb, r_hi) if binding == "reweighted" else None
    return p_lo, p_hi, r_lo, r_hi, binding, fk


def delay_margin_ceiling(plant: SystemLike, *, max_sensitivity: float | None = None,
                         max_control_sensitivity: float | None = None) -> CeilingResult:
    """Certified ceiling on the delay margin of every finite-dimensional LTI controller.

    Parameters
    ----------
    plant : SystemLike
        A proper SISO plant; its open right-half-plane poles and zeros must
        be distinct (imaginary-axis points are allowed and ignored).
    max_sensitivity : float, optional
        Only controllers with ``||S||_inf <= max_sensitivity`` (no delay).
    max_control_sensitivity : float, optional
        Only controllers with ``||K S||_inf <= max_control_sensitivity``.

    Returns
    -------
    CeilingResult
        ``ceiling`` is certified: the test that binds fails there beyond
        rounding (see the module docstring for each necessary condition).

    Raises
    ------
    InvalidSystemError
        For an improper plant, repeated right-half-plane poles or zeros, an
        unstable pole-zero cancellation, or a non-positive bound.

    Examples
    --------
    >>> import control
    >>> round(delay_margin_ceiling(control.tf([1], [1, -2])).ceiling, 9)  # 2 / p
    1.0
    """
    M = _check_bound(max_sensitivity, "max_sensitivity")
    K = _check_bound(max_control_sensitivity, "max_control_sensitivity")
    data = interpolation_data(plant)
    common = {"max_sensitivity": M, "max_control_sensitivity": K, "data": data}
    pb0 = _normalized(data)
    pts = pb0.points
    floors = []
    if M is not None:
        vals = np.concatenate([np.zeros(len(pb0.poles)), np.ones(len(pb0.zeros))])
        fl = bounded_real_floor(pts, vals)
        if data.plant.relative_degree > 0:
            fl = max(fl, 1.0)
        if M <= fl * (1 + 1e-9):
            floors.append(f"max_sensitivity {M:g} is not above the floor {fl:.6g}")
    vv = np.zeros(0, complex)
    at_poles = None
    if K is not None:
        at_poles = blaschke_scaled_values(data, np.array(data.poles, complex))
        vv = 1.0 / at_poles.values
        fl = bounded_real_floor(pb0.poles, vv)
        if K <= fl * (1 + 1e-9):
            floors.append(f"max_control_sensitivity {K:g} is not above the floor {fl:.6g}")
    if floors:
        return CeilingResult(ceiling=0.0, lower=0.0, status=SolveStatus.INFEASIBLE, binding="infeasible bound",
                             pick_ceiling=math.nan, reweighted_ceiling=math.nan,
                             reason="; ".join(floors) + ": no stabilizing controller meets it", **common)
    if not data.poles:
        return CeilingResult(ceiling=math.inf, lower=math.inf, status=SolveStatus.OK, binding="no unstable poles",
                             pick_ceiling=math.inf, reweighted_ceiling=math.inf,
                             reason="no open right-half-plane pole: C = 0 keeps every delay", **common)
    pb = pb0
    sc = data.scale
    start = pb.cut if math.isfinite(pb.cut) else 1.0

    refined_fails = functools.partial(_refined_fails, pb)

    p_lo, p_hi, r_lo, r_hi, binding, fk = _unbounded_stage(pb.poles.tobytes(), pb.zeros.tobytes(), pb.cut)
    lo, hi = (r_lo, r_hi) if r_hi < p_hi else (p_lo, p_hi)
    weight = None if fk is None else {"w0_h": 2 * math.pi * fk[0], "kappa": fk[1]}
    sigma = None
    pointwise = None
    status = SolveStatus.OK if math.isfinite(hi) else SolveStatus.CAPPED

    if M is not None or K is not None:
        # the grid follows the points themselves (not the power of two), so it scales with the plant
        sig = _SIGMA * float(np.max(np.abs(pts)))
        sig = np.array([x for x in sig if np.min(np.abs(pts - x)) > 1e-6 * x])
        s_iv = v_iv = None
        if M is not None:
            s_iv = bounded_real_interval(pts, np.concatenate([np.zeros(len(pb.poles)), np.ones(len(pb.zeros))]) / M, sig)
        ks_grid = None
        if K is not None:
            v_iv = bounded_real_interval(pb.poles, vv / K, sig)
            ks_grid = _ks_data(data, at_poles, sig, K)
        bd = _Bounds(M, K, ks_grid)

        def bounded_fails(h):
            return refined_fails(h) or _pointwise_failure(pb, bd, h, sig, s_iv, v_iv) is not None

        b_hi0 = min(hi, r_hi) if math.isfinite(min(hi, r_hi)) else _upper(bounded_fails, start)
        if math.isfinite(b_hi0):
            b_lo, b_hi = _bisect(bounded_fails, b_hi0, b_hi0)
            if b_hi < hi * (1 - 1e-9):
                pf = _pointwise_failure(pb, bd, b_hi, sig, s_iv, v_iv)
                if pf is not None:
                    sigma, binding, weight = pf[0] * sc, pf[1], None
                elif _weighted_failure(pb, b_hi) is not None and not _plain_fails(pb, b_hi):
                    f, kappa = _weighted_failure(pb, b_hi)
                    binding, weight = "reweighted", {"w0_h": 2 * math.pi * f, "kappa": kappa}
                else:
                    binding = "pole cut" if b_hi >= pb.cut else "pick"
                lo, hi = b_lo, b_hi
                status = SolveStatus.OK
        pointwise = hi / sc
        if math.isfinite(hi):
            # (only under a KS bound: its pointwise failures often lie far from the poles and zeros)
            pf = _pointwise_failure(pb, bd, hi, sig, s_iv, v_iv) if K is not None else None
            jsig = _joint_points(pts, None if pf is None else pf[0])
            jsig = np.array([x for x in jsig if np.min(np.abs(pts - x)) > 1e-3 * x])
            ks = _ks_data(data, at_poles, jsig, K) if K is not None else None

            def joint_check(h, m=M, k=ks):
                if bounded_fails(h):
                    return True, math.nan
                return _joint_fails(pb, h, jsig, m, k)

            j_lo, j_hi = _bracket_by_slack(joint_check, hi, _JOINT_STEPS)
            if j_hi < hi * (1 - 1e-9):
                # every failure point is certified; the label says which test failed there
                lo, hi = j_lo, j_hi
                weight, sigma = None, None
                if M is None:
                    binding = "joint control-sensitivity bound"
                elif K is None or joint_check(j_hi, M, None)[0]:
                    binding = "joint sensitivity bound"
                elif joint_check(j_hi, None, ks)[0]:
                    binding = "joint control-sensitivity bound"
                else:
                    binding = "joint sensitivity and control-sensitivity bounds"
                if bounded_fails(j_hi):  # (the tests are not known to be monotone in h)
                    pf = _pointwise_failure(pb, bd, j_hi, sig, s_iv, v_iv)
                    binding, sigma = ("pick", None) if pf is None else (pf[1], pf[0] * sc)
    ceiling = hi / sc
    reason = {"pole cut": "h < 2/p at the largest real unstable pole p (the Pick matrix stays semidefinite below)",
              "pick": "first failure of the Pick test of the positive-real function sqrt(2/h - s(2T - 1))",
              "reweighted": "a reweighted Pick test (|L| < 1 beyond 2 pi / h) fails",
              "sensitivity bound": "the Pick interval of T(sigma) misses the Nevanlinna-Pick interval of S(sigma)",
              "joint sensitivity bound": "no values G(sigma_k) at 6 to 10 real points satisfy the positive-real and "
                                         "Nevanlinna-Pick tests together (certified semidefinite relaxation)",
              "control-sensitivity bound": "the Pick interval of T(sigma) misses the Nevanlinna-Pick interval of KS",
              "joint control-sensitivity bound": ("no values G(sigma_k) at 6 to 13 real points satisfy the "
                                                  "positive-real tests and the Nevanlinna-Pick test of KS / B "
                                                  "together (certified semidefinite relaxation)"),
              "joint sensitivity and control-sensitivity bounds": ("no values G(sigma_k) at 6 to 13 real points "
                                                                   "satisfy the positive-real tests and the "
                                                                   "Nevanlinna-Pick tests of S and KS / B together "
                                                                   "(neither alone fails; certified semidefinite "
                                                                   "relaxation)")}
    return CeilingResult(ceiling=float(ceiling), lower=float(lo / sc), status=status, binding=binding,
                         pick_ceiling=float(p_hi / sc), reweighted_ceiling=float(min(p_hi, r_hi) / sc), weight=weight,
                         pointwise_ceiling=None if pointwise is None else float(pointwise),
                         sigma=sigma, reason=reason.get(binding, "no test fails up to the cap"), **common)
