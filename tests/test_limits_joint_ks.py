"""The joint Pick test under ||KS|| <= K (synth.limits.joint with V = KS / B): never below a real loop, never above
the pointwise ceiling, tighter than it where the bound binds, scale-exact, and its relaxation rewritten in cvxpy."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.signal
from limits_memo import ceiling as _ceiling
from test_limits import _random_controllers, _time_scaled
from test_limits_joint import _blocks, _loop_data, _placed_controller, _rhp

from synth.analysis import loop_norms
from synth.core.status import SolveStatus
from synth.errors import InvalidSystemError
from synth.limits import control_sensitivity_floor, delay_margin_ceiling
from synth.limits.joint import control_sensitivity_block, joint_matrices, joint_test, sensitivity_block
from synth.plants import paper_plant

PAPER = paper_plant(1.281)
COMPLEX_PLANT = control.tf([1.0, -4.0], np.real(np.poly([0.5 + 2j, 0.5 - 2j, -1.0])))  # poles 0.5 +- 2j, zero 4


@pytest.fixture(scope="module")
def ceilings():
    """Ceilings computed once per (plant name, K / floor, M) (:mod:`limits_memo`: once per process)."""
    plants = {"paper": PAPER, "paper z=1.7321": paper_plant(1.7321), "complex": COMPLEX_PLANT}

    def get(name, f=None, M=None):
        P = plants[name]
        K = None if f is None else f * control_sensitivity_floor(P).floor
        return _ceiling(P, max_control_sensitivity=K, max_sensitivity=M)

    return get


# ----------------------------------------------------------------- independent data of V = KS / B
def _tf(P):
    num, den = control.tfdata(P)
    return np.asarray(num[0][0], float), np.asarray(den[0][0], float)


def _blaschke(poles, s):
    out = np.ones(np.shape(s), complex)
    for p in poles:
        out = out * (s - p) / (s + np.conj(p))
    return out


def _v_at_poles(P, poles):
    """``V(p_i) = 1 / (P B)(p_i)`` from scipy's partial fractions (``(P B)(p) = r_p B_rest(p) / (2 Re p)``)."""
    num, den = _tf(P)
    r, p, _ = scipy.signal.residue(num, den)
    out = []
    for q in poles:
        k = int(np.argmin(np.abs(p - q)))
        rest = _blaschke([x for x in poles if x != q], np.array(q))
        out.append(1.0 / (r[k] * rest / (q + np.conj(q))))
    return np.array(out, complex)


def _pb(P, poles, s):
    num, den = _tf(P)
    return np.real(np.polyval(num, s) / np.polyval(den, s) * _blaschke(poles, s))


def _ks_norm(P, C) -> float:
    return float(loop_norms(P, C, only=["control_sensitivity"]).control_sensitivity)


def _ks_block(P, poles, sig, h, K):
    vv = _v_at_poles(P, poles)
    pbs = _pb(P, poles, sig)
    return control_sensitivity_block(poles, vv, 1e-12 * np.abs(vv), pbs, 1e-12 * np.abs(pbs), sig, 2 / h, K)


def _check_ks_loop(P, C, margin, peak, ks_norm, with_s=False):
    """At h just below the margin and K = 1.0001 ||KS|| (``ks_norm``): the joint test passes, and the loop's own V fits.

    The block's affine map is checked against ``V = C / (1 + P C) / B`` of the loop itself at the real
    points, its values at the poles against the mean of ``V`` at ``p (1 +- 1e-5)``.
    """
    h = margin * (1 - 1e-7)
    K = ks_norm * 1.0001
    poles, zeros = _rhp(P)
    big = float(np.max(np.abs(np.concatenate([poles, zeros]))))
    sig = np.geomspace(0.05, 30.0, 8) * big  # beyond the poles and zeros, where the pointwise KS test often binds
    s, blocks = _blocks((poles, zeros), h, sig)
    vb = _ks_block(P, poles, sig, h, K)
    bounded = [vb]
    if with_s:
        S0 = np.concatenate([np.zeros(poles.size), np.ones(zeros.size)])
        bounded.append(sensitivity_block(s, S0, sig, 2 / h, peak * (1 + 1e-4)))
    res = joint_test(s, blocks, bounded, sig)
    assert not res.fails, (margin, K, res)
    Tcl = control.feedback(P * C, 1)
    T = np.real(np.array([control.evalfr(Tcl, x) for x in sig]))
    g = np.sqrt(2 / h - sig * (2 * T - 1))
    lo, hi = res.box
    assert np.all(lo <= g * (1 + 1e-9)) and np.all(g <= hi * (1 + 1e-9)), (g, lo, hi)
    ks = control.feedback(C, P)
    V = np.real(np.array([control.evalfr(ks, x) for x in sig])) / np.real(_blaschke(poles, sig))
    assert vb.offset + vb.slope * g ** 2 == pytest.approx(V / K, rel=1e-7, abs=1e-9)
    def v_near(q, d):
        return control.evalfr(ks, q * (1 + d)) / _blaschke(poles, q * (1 + d))

    Vp = np.array([0.5 * (v_near(q, 1e-5) + v_near(q, -1e-5)) for q in poles])  # O(1e-10) from V(p_i)
    assert vb.values == pytest.approx(Vp / K, rel=1e-7)
    assert np.max(np.abs(vb.values)) <= 1.0 and np.all(np.abs(vb.offset + vb.slope * g ** 2) <= 1.0)
    for A in joint_matrices(s, blocks, bounded, sig, g):
        lam = np.linalg.eigvalsh(A)
        assert lam[0] >= -1e-8 * max(1.0, lam[-1]), lam[:3]
    return K


# ----------------------------------------------------------------- against the other ceilings
@pytest.mark.parametrize("name,f", [("paper", 1.01), ("paper", 1.1), ("paper", 2.0), ("paper", 10.0),
                                    ("paper z=1.7321", 1.1), ("paper z=1.7321", 10.0), ("complex", 1.1),
                                    ("complex", 10.0)])
def test_never_above_the_pointwise_nor_the_unbounded_ceiling(ceilings, name, f):
    free = ceilings(name).ceiling
    res = ceilings(name, f)
    assert res.status == SolveStatus.OK
    assert res.lower <= res.ceiling <= res.pointwise_ceiling <= free * (1 + 1e-12)
    assert res.to_dict()["pointwise_ceiling"] == res.pointwise_ceiling
    assert res.to_dict()["max_control_sensitivity"] == pytest.approx(f * control_sensitivity_floor(
        {"paper": PAPER, "paper z=1.7321": paper_plant(1.7321), "complex": COMPLEX_PLANT}[name]).floor, rel=1e-15)


def test_strictly_tighter_than_the_pointwise_test(ceilings):
    """paper_plant(1.281) at K = 1.1 floors: 0.0797 s against the pointwise 0.1328 s."""
    res = ceilings("paper", 1.1)
    assert res.binding == "joint control-sensitivity bound"
    assert "KS / B" in res.reason and res.sigma is None and res.weight is None
    assert res.ceiling < 0.7 * res.pointwise_ceiling
    # far from the floor the gain shrinks but stays: 10 floors, 0.2423 against 0.2510
    far = ceilings("paper", 10.0)
    assert far.binding == "joint control-sensitivity bound" and far.ceiling < 0.98 * far.pointwise_ceiling
    cx = ceilings("complex", 1.1)
    assert cx.binding == "joint control-sensitivity bound" and cx.ceiling < 0.5 * cx.pointwise_ceiling


@pytest.mark.slow
def test_both_bounds_together(ceilings):
    """With both bounds the test holds both blocks: below both pointwise ceilings, and a label naming what fails."""
    both = ceilings("paper", 2.0, 13.0)
    ks, s = ceilings("paper", 2.0), ceilings("paper", None, 13.0)
    assert both.ceiling <= both.pointwise_ceiling <= min(ks.pointwise_ceiling, s.pointwise_ceiling) * (1 + 1e-12)
    assert both.binding.startswith("joint")
    assert both.ceiling <= min(ks.ceiling, s.ceiling) * (1 + 1e-3)
    cx = ceilings("complex", 2.0, 4.0)
    assert cx.ceiling < min(ceilings("complex", 2.0).ceiling, ceilings("complex", None, 4.0).ceiling)
    assert cx.binding == "joint sensitivity and control-sensitivity bounds"


def test_large_bound_approaches_the_unbounded_ceiling(ceilings):
    free = ceilings("paper").ceiling
    ladder = [ceilings("paper", f).ceiling for f in (1.01, 1.1, 2.0, 10.0)]
    assert all(a <= b * (1 + 1e-4) for a, b in zip(ladder, ladder[1:]))
    assert ladder[-1] <= free


# ----------------------------------------------------------------- against real loops
def _loops(P, rng_seed, count):
    """Stabilizing controllers of orders 1 to 6 (pole placement, stable and unstable), each loop re-verified."""
    rng = np.random.default_rng(rng_seed)
    out = []
    cands = [_placed_controller(rng, P, int(rng.integers(1, 7))) for _ in range(count)]
    cands += _random_controllers(P, count // 2, seed=rng_seed, max_order=6)
    for C in cands:
        data = _loop_data(P, C)
        if data is not None and math.isfinite(ks := _ks_norm(P, C)):
            out.append((C, data[1], data[2], ks))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("plant,seed", [(PAPER, 11), (COMPLEX_PLANT, 12)], ids=["paper", "complex"])
def test_random_stabilizing_controllers_fit_the_joint_ks_test(plant, seed):
    """Each loop passes the joint test (KS alone, and KS with S) at its own exact margin, ||KS|| and ||S||,
    and stays below the joint KS ceiling at K = 1.0001 ||KS|| (computed for three of them: those of the smallest
    ||KS||, nearest the floor, where the joint KS test gains most on the pointwise one).  20 + 10 candidates per
    plant; the study with more (``python benchmarks/bench_falsify.py --joint-ks 40``, the same seeds: these
    loops are its first ones) is a benchmark."""
    loops = _loops(plant, seed, 20)
    assert len(loops) >= 8
    for i, (C, margin, peak, ks) in enumerate(loops):
        _check_ks_loop(plant, C, margin, peak, ks, with_s=i % 2 == 0)
    for C, margin, peak, ks in sorted(loops, key=lambda row: row[3])[:3]:
        K = ks * 1.0001
        res = delay_margin_ceiling(plant, max_control_sensitivity=K)
        assert margin <= res.ceiling <= res.pointwise_ceiling, (margin, K, res)


# ----------------------------------------------------------------- scaling
@pytest.mark.slow
@pytest.mark.parametrize("alpha", [0.01, 2.0 ** 5])  # (one power of two: bit-exact; one other scale)
@pytest.mark.parametrize("plant", [PAPER, COMPLEX_PLANT], ids=["paper", "complex"])
def test_time_scaling(alpha, plant):
    """P(s / alpha): the ceiling divides by alpha; ||KS|| does not change (K as given).

    (K = 2 floors, and M = 13 for the paper plant, 4 for the complex one: the unscaled ceilings are those of
    test_both_bounds_together and test_never_above_..., computed once per process by :mod:`limits_memo`.)"""
    K = 2.0 * control_sensitivity_floor(plant).floor
    M = 13.0 if plant is PAPER else 4.0
    rtol = 0.0 if math.log2(alpha).is_integer() else 1e-9
    for kw in ({"max_control_sensitivity": K}, {"max_control_sensitivity": K, "max_sensitivity": M}):
        a = _ceiling(plant, **kw)
        b = delay_margin_ceiling(_time_scaled(plant, alpha), **kw)
        assert b.ceiling * alpha == pytest.approx(a.ceiling, rel=rtol, abs=0)
        assert b.pointwise_ceiling * alpha == pytest.approx(a.pointwise_ceiling, rel=rtol, abs=0)
        assert b.binding == a.binding


@pytest.mark.parametrize("gain", [1e3, -2e-4])
def test_gain_scaling(gain):
    """c P: KS divides by c, so K / |c| gives the same ceiling (K = 2 floors: the ceiling of the tests above)."""
    K = 2.0 * control_sensitivity_floor(PAPER).floor
    a = _ceiling(PAPER, max_control_sensitivity=K)
    b = delay_margin_ceiling(gain * PAPER, max_control_sensitivity=K / abs(gain))
    assert b.ceiling == pytest.approx(a.ceiling, rel=1e-9)
    assert b.binding == a.binding == "joint control-sensitivity bound"


# ----------------------------------------------------------------- bad bounds
def test_bad_bounds():
    fl = control_sensitivity_floor(PAPER).floor
    for K in (fl * 0.999, fl):
        r = delay_margin_ceiling(PAPER, max_control_sensitivity=K)
        assert r.status == SolveStatus.INFEASIBLE and r.ceiling == 0.0 and "503.5" in r.reason
    r = delay_margin_ceiling(PAPER, max_control_sensitivity=fl, max_sensitivity=13.0)
    assert r.status == SolveStatus.INFEASIBLE and r.binding == "infeasible bound"
    for K in (math.nan, -1.0, 0.0, math.inf):
        with pytest.raises(InvalidSystemError, match="max_control_sensitivity"):
            delay_margin_ceiling(PAPER, max_control_sensitivity=K)


# ----------------------------------------------------------------- the relaxation in cvxpy
def _cvxpy_ks_slack(z, h, K, M=None):
    """The relaxed joint problem with the KS block, written independently in cvxpy: the largest common slack.

    ``V = K S / B``: ``V(p_i) = 1 / (P B)(p_i)`` (scipy residues) and ``V(sigma_k) = T(sigma_k) / (P B)(sigma_k)``,
    ``T = 1/2 + (2/h - t) / (2 sigma)``; the box from the one-point intervals of G, G W and V.  Negative: infeasible.
    """
    import cvxpy as cp

    from synth.limits.pick import bounded_real_interval, positive_real_interval

    P = paper_plant(z)
    poles, zeros = np.array([2.24, 6.101]), np.array([z])
    pts = np.concatenate([poles, zeros])
    a, b = 0.5 * np.min(pts), 2 * np.max(pts)
    sig = np.geomspace(a, b, int(np.clip(math.ceil(math.log(b / a) / math.log(1.8)) + 1, 6, 10)))
    gk = np.sqrt(np.concatenate([2 / h - poles, 2 / h + zeros]))
    w0 = 2 * math.pi / h
    Wp, Ws = (1 + (pts / w0) ** 2) ** -0.5, (1 + (sig / w0) ** 2) ** -0.5
    vv = _v_at_poles(P, poles) / K
    pbs = _pb(P, poles, sig)
    lo, hi = np.zeros(sig.size), np.full(sig.size, np.inf)
    for v, w in ((gk, np.ones(sig.size)), (gk * Wp, Ws)):
        ia, ib = positive_real_interval(pts, v, sig)
        lo, hi = np.maximum(lo, ia / w), np.minimum(hi, ib / w)
    ia, ib = bounded_real_interval(poles, vv, sig)
    # V / K = y in [ia, ib]; T = pb K y; t = 2/h + sig - 2 sig T
    t1, t2 = 2 / h + sig - 2 * sig * pbs * K * ia, 2 / h + sig - 2 * sig * pbs * K * ib
    tl, th = np.minimum(t1, t2), np.maximum(t1, t2)
    lo, hi = np.maximum(lo, np.sqrt(np.maximum(tl, 0))), np.minimum(hi, np.sqrt(np.maximum(th, 0)))
    if M is not None:  # S / M = y in [ia, ib]; t = 2 sig M y - sig + 2/h
        ia, ib = bounded_real_interval(pts, np.concatenate([np.zeros(poles.size), np.ones(zeros.size)]) / M, sig)
        tl, th = 2 * sig * M * ia - sig + 2 / h, 2 * sig * M * ib - sig + 2 / h
        lo, hi = np.maximum(lo, np.sqrt(np.maximum(tl, 0))), np.minimum(hi, np.sqrt(np.maximum(th, 0)))
    if np.any(lo > hi):
        return -np.inf
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    u, v, tau = cp.Variable(sig.size), cp.Variable(sig.size), cp.Variable()
    g = mid + cp.multiply(half, u)
    t = mid ** 2 + cp.multiply(2 * mid * half, u) + cp.multiply(half ** 2, v)
    cons = [u >= -1 + tau, u <= 1 - tau, v <= 1 - tau, v >= cp.square(u) + tau]

    def cauchy(x):
        dd = np.sqrt(2 * x)
        return np.outer(dd, dd) / (x[:, None] + x[None, :])

    s = np.concatenate([pts, sig])
    N = s.size
    C = cauchy(s)
    ones = np.ones((1, N))
    for val0, w in ((gk, np.ones(sig.size)), (gk * Wp, Ws)):
        val = cp.hstack([val0, cp.multiply(w, g)])
        wall = np.concatenate([val0 / gk, w])
        Pm = cp.multiply(C / 2, cp.reshape(val, (N, 1), order="C") @ ones + ones.T @ cp.reshape(val, (1, N), order="C"))
        Li = np.linalg.inv(np.linalg.cholesky(C / 2 * (wall[:, None] + wall[None, :])))
        Q = Li @ Pm @ Li.T
        cons.append(0.5 * (Q + Q.T) - tau * np.eye(N) >> 0)

    def nevanlinna(points, fixed, free):
        Cn = cauchy(points)
        n = points.size
        D = cp.diag(cp.hstack([fixed, free]))
        X = cp.bmat([[Cn, D @ Cn], [Cn @ D, Cn]])
        Li = np.linalg.inv(np.linalg.cholesky(Cn))
        Z = np.zeros((n, n))
        Li2 = np.block([[Li, Z], [Z, Li]])
        Y = Li2 @ X @ Li2.T
        return 0.5 * (Y + Y.T) - tau * np.eye(2 * n) >> 0

    T = 0.5 + (2 / h - t) / (2 * sig)
    cons.append(nevanlinna(np.concatenate([poles, sig]), np.real(vv), cp.multiply(1 / (pbs * K), T)))
    if M is not None:
        cons.append(nevanlinna(s, np.concatenate([np.zeros(poles.size), np.ones(zeros.size)]) / M, (1 - T) / M))
    prob = cp.Problem(cp.Maximize(tau), cons + [tau <= 1])
    prob.solve(solver=cp.CLARABEL)
    assert prob.status in ("optimal", "optimal_inaccurate"), prob.status
    return float(tau.value)


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
@pytest.mark.parametrize("z,f", [(1.281, 1.1), (1.7321, 1.1)])
def test_the_relaxation_written_in_cvxpy_agrees(ceilings, z, f):
    """Near the floor the joint KS test uses the plain points (the pointwise failure lies inside their range):
    the independent cvxpy model is infeasible 3 % above the ceiling and feasible 3 % below."""
    res = ceilings("paper" if z == 1.281 else "paper z=1.7321", f)
    assert res.binding == "joint control-sensitivity bound"
    K = res.max_control_sensitivity
    assert _cvxpy_ks_slack(z, res.ceiling * 1.03, K) < -1e-3
    assert _cvxpy_ks_slack(z, res.lower * 0.97, K) > 1e-3


@pytest.mark.filterwarnings("ignore:Solution may be inaccurate")
def test_the_relaxation_with_both_blocks_in_cvxpy():
    """Both blocks in the cvxpy model: infeasible wherever synth's joint test (same points) certifies a failure."""
    z, K, M = 1.281, 2.0 * control_sensitivity_floor(PAPER).floor, 13.0
    poles, zeros = np.array([2.24, 6.101]), np.array([z])
    pts = np.concatenate([poles, zeros])
    a, b = 0.5 * np.min(pts), 2 * np.max(pts)
    sig = np.geomspace(a, b, int(np.clip(math.ceil(math.log(b / a) / math.log(1.8)) + 1, 6, 10)))
    S0 = np.concatenate([np.zeros(2), np.ones(1)])
    seen = set()
    for h in (0.16, 0.2, 0.215, 0.23, 0.26):
        s, blocks = _blocks((poles, zeros), h, sig)
        blocks = blocks[:2]  # plain and w0 = 2 pi / h, as in the cvxpy model
        res = joint_test(s, blocks, [_ks_block(PAPER, poles, sig, h, K), sensitivity_block(s, S0, sig, 2 / h, M)], sig)
        slack = _cvxpy_ks_slack(z, h, K, M)
        seen.add(res.fails)
        if res.fails:
            assert slack < 0, (h, res, slack)
        else:
            assert slack > -1e-6, (h, res, slack)
    assert seen == {True, False}


# ----------------------------------------------------------------- the points
def test_points_extend_toward_the_pointwise_failure():
    """Beyond sqrt(1.8) of the range the points reach the extra point geometrically (<= 3 steps, ratio ~<= 3);
    inside it they do not change; they scale with the points."""
    from synth.limits.ceiling import _joint_points

    pts = np.array([2.24, 6.101, 1.281]) / 8
    base = _joint_points(pts)
    assert base[0] == pytest.approx(0.5 * 1.281 / 8) and base[-1] == pytest.approx(2 * 6.101 / 8)
    assert np.array_equal(_joint_points(pts, base[-1] * 1.2), base)
    assert np.array_equal(_joint_points(pts, base[0] / 1.2), base)
    for extra, n in ((base[-1] * 2.5, 1), (base[-1] * 20.0, 3), (base[-1] * 1e4, 3), (base[0] / 5.0, 2)):
        out = _joint_points(pts, extra)
        assert out.size == base.size + n and np.all(np.diff(out) > 0)
        assert extra in (out[0], out[-1]) or min(abs(out - extra)) <= 1e-15 * extra
        new = np.setdiff1d(out, base)
        end = base[-1] if extra > base[-1] else base[0]
        ratios = np.exp(np.diff(np.log(np.sort(np.concatenate([[end], new])))))
        assert np.allclose(ratios, ratios[0]) and (n == 3 or ratios[0] <= 3.0 + 1e-12)
    assert _joint_points(pts * 4, base[-1] * 80) == pytest.approx(4 * _joint_points(pts, base[-1] * 20), rel=1e-15)
