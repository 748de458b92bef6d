"""Tests of synth.limits: closed forms, tightness, falsification by random controllers, floors, scaling."""

from __future__ import annotations

import itertools
import json
import math
import zlib
from pathlib import Path

import control
import numpy as np
import pytest
from limits_memo import ceiling as _ceiling
from limits_memo import limits_of

from synth.analysis import _crossings, closed_loop_poles, delay_margin, peak_sensitivity
from synth.core.status import DesignStatus, SolveStatus
from synth.errors import InvalidSystemError, SynthError
from synth.limits import (
    complementary_floor,
    control_sensitivity_floor,
    delay_margin_ceiling,
    limits,
    sensitivity_floor,
)
from synth.loop import as_loop
from synth.lti import as_rational, series
from synth.plants import paper_plant
from synth.problems import load
from synth.sensitivity_bound import pick_closed_form

ROOT = Path(__file__).resolve().parents[1]
COMPLEX_PLANT = control.tf([1.0, 3.0], np.real(np.poly([1 + 3j, 1 - 3j])))  # poles 1 +- 3j, zero -3
COMPLEX_ZERO_PLANT = control.tf([1.0, -4.0], np.real(np.poly([0.5 + 2j, 0.5 - 2j, -1.0])))


# ----------------------------------------------------------------- closed forms
@pytest.mark.parametrize("p", [0.01, 0.5, 2.0, 37.5, 4e3])
def test_one_pole_ceiling_is_two_over_p(p):
    res = delay_margin_ceiling(control.tf([3.0], [1.0, -p]))
    assert res.status == SolveStatus.OK and res.binding == "pole cut"
    assert res.ceiling == pytest.approx(2.0 / p, rel=1e-10)
    assert res.lower <= res.ceiling


@pytest.mark.parametrize("p,z", [(1.0, 3.0), (2.0, 5.0), (0.3, 0.31), (10.0, 1e3)])
def test_one_pole_one_zero_ceiling(p, z):
    P = control.tf([1.0, -z], np.polymul([1.0, -p], [1.0, 2.0]))
    res = delay_margin_ceiling(P)
    assert res.ceiling == pytest.approx(2.0 / p - 2.0 / z, rel=1e-9)
    assert res.binding == "pick"


def _margin_closed_form(p, k, eps):
    """Delay margin of k (s+p)/((s-p)(eps s+1)^2): |L| = k / (1 + eps^2 w^2), one crossover."""
    wc = math.sqrt(k - 1.0) / eps
    return (2 * math.atan(wc / p) - 2 * math.atan(math.sqrt(k - 1.0))) / wc


@pytest.mark.parametrize("p", [0.5, 2.0, 30.0])
def test_controller_family_attains_two_over_p(p):
    """k (s+p)/(eps s+1)^2 with k -> 1+ then eps -> 0: the margin tends to 2/p - 2 eps -> 2/p."""
    P = control.tf([1.0], [1.0, -p])
    ceiling = delay_margin_ceiling(P).ceiling
    gaps = []
    for eps in (0.05 / p, 0.02 / p, 0.01 / p):
        k = 1.0 + (0.05 * eps * p) ** 2  # crossover 0.05 / eps p below the pole
        C = control.tf([k, k * p], np.polymul([eps, 1.0], [eps, 1.0]))
        m = delay_margin(series(P, C)).margin
        assert m == pytest.approx(_margin_closed_form(p, k, eps), rel=1e-6)
        assert m < ceiling
        gaps.append(ceiling - m)
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[-1] < 0.015 * ceiling  # within 1.5 % of the ceiling (2 eps p / 2 = 1 %)


# ----------------------------------------------------------------- random controllers
def _place(N, D, cl_roots, extra_roots):
    """Controller X / (Y0 R) with D Y0 R + N X = prod (s - cl_roots); R = prod (s - extra_roots)."""
    n = len(D) - 1
    R = np.real(np.poly(extra_roots)) if len(extra_roots) else np.ones(1)
    m = n - 1 + len(extra_roots)
    deg = n + m
    DR = np.polymul(D, R)

    def pad(c):
        return np.concatenate([np.zeros(deg + 1 - len(c)), c])

    # (the product with the unit vector e_i is a shift: np.convolve, exact, without np.polymul's poly1d trimming)
    cols = [pad(np.convolve(DR, np.eye(n)[i])[i:]) for i in range(1, n)]
    cols += [pad(np.convolve(N, np.eye(m + 1)[i])[i:]) for i in range(m + 1)]
    A = np.array(cols).T[1:]
    b = (np.real(np.poly(cl_roots)) - pad(np.convolve(DR, np.eye(n)[0])))[1:]
    x = np.linalg.solve(A, b)
    return x[n - 1:], np.polymul(np.concatenate([[1.0], x[:n - 1]]), R)


def _roots(rng, k, lo, hi, sign=-1.0):
    out = []
    while len(out) < k:
        mag = math.exp(rng.uniform(math.log(lo), math.log(hi)))
        if k - len(out) >= 2 and rng.random() < 0.5:
            a = rng.uniform(0.05, 1.5)
            out += [complex(sign * mag * math.cos(a), mag * math.sin(a)),
                    complex(sign * mag * math.cos(a), -mag * math.sin(a))]
        else:
            out.append(sign * mag)
    return np.array(out)


def _random_controllers(P, count, seed, max_order=8):
    """Stabilizing controllers (stable and unstable) of orders n-1 .. max_order by random pole placement."""
    rng = np.random.default_rng(seed)
    r = as_rational(P)
    N, D = r.num, r.den
    n = len(D) - 1
    scale = float(np.max(np.abs(np.roots(D))))
    out = []
    while len(out) < count:
        m = int(rng.integers(max(n - 1, 0), max_order + 1))
        cl = _roots(rng, n + m, 0.05 * scale, 20 * scale)
        extra = _roots(rng, m - (n - 1), 0.1 * scale, 10 * scale, -1.0 if rng.random() < 0.6 else 1.0)
        try:
            X, Y = _place(N, D, cl, extra)
        except np.linalg.LinAlgError:
            continue
        if not np.all(np.isfinite(X)):
            continue
        out.append(control.tf(X, Y))
    return out


FALSIFY_PLANTS = {
    "paper z=1.281": paper_plant(1.281),
    "paper z=1.7321": paper_plant(1.7321),
    "paper z=0.5": paper_plant(0.5),
    "paper z=10": paper_plant(10.0),
    "one pole": control.tf([2.0], [1.0, -1.5]),
    "pole and zero": control.tf([1.0, -6.0], np.polymul([1.0, -1.0], [1.0, 3.0])),
    "complex poles": COMPLEX_PLANT,
    "complex poles, zero": COMPLEX_ZERO_PLANT,
}


def _falsify(name, count, seed):
    """Every random controller's exact delay margin is at most the ceiling; at least half of them stabilize.

    The exact margin is 0 (a loop unstable at zero delay) or the smallest delay of a destabilizing
    crossover (:func:`synth.analysis.delay_margin`), so a destabilizing crossover at a delay <= ceiling
    proves ``margin <= ceiling`` without the exact stability count; only the other loops (no such
    crossover) go through :func:`delay_margin`, and so does every eighth loop, where the shortcut is
    checked against it.  Stability at zero delay, for the count, from the closed-loop poles.
    """
    P = FALSIFY_PLANTS[name]
    ceiling = _ceiling(P).ceiling
    n_stab = n_exact = 0
    for i, C in enumerate(_random_controllers(P, count, seed)):
        try:
            loop = as_loop(series(P, C))
            first = min((c.delay for c in _crossings(loop) if c.direction > 0), default=math.inf)
        except SynthError:  # |L(inf)| >= 1: not a delay-robust loop
            continue
        n_stab += bool(np.all(closed_loop_poles(loop).real < 0))
        if first > ceiling or i % 8 == 0:
            try:
                dm = delay_margin(loop)
            except SynthError:
                continue
            n_exact += 1
            assert dm.margin == (first if dm.stable_at_zero else 0.0)
            assert dm.margin <= ceiling, (name, dm.margin, ceiling, C)
    assert n_stab >= count // 2
    return ceiling, n_exact


@pytest.mark.parametrize("name", sorted(FALSIFY_PLANTS))
def test_random_controllers_never_beat_the_ceiling(name):
    _falsify(name, 40, seed=zlib.crc32(name.encode()) % 1000)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FALSIFY_PLANTS))
def test_random_controllers_never_beat_the_ceiling_many(name):
    """125 controllers per plant (1,000 over the eight plants, orders n - 1 to 8, complex-pole plants included);
    the full study (400 per plant, the same seeds: these are its first 125) is ``benchmarks/bench_falsify.py``."""
    _falsify(name, 125, seed=1 + zlib.crc32(name.encode()) % 1000)


def _hinf(sys) -> float:
    return float(control.linfnorm(sys)[0])


@pytest.mark.slow
def test_random_controllers_respect_the_bounded_ceilings():
    P = paper_plant(1.281)
    # (8.5, 13, 40; 1.1 floors and 1000 are ceilings other tests of test_limits*.py share)
    bounds_s = (8.5, 13.0, 40.0, 1e3)
    bounds_ks = (1.1 * control_sensitivity_floor(P).floor, 1e3, 1e4)
    cs = {m: _ceiling(P, max_sensitivity=m).ceiling for m in bounds_s}
    cks = {k: _ceiling(P, max_control_sensitivity=k).ceiling for k in bounds_ks}
    checked = 0
    for C in _random_controllers(P, 60, seed=7, max_order=6):
        L = series(P, C)
        try:
            dm = delay_margin(L)
        except SynthError:
            continue
        if not dm.stable_at_zero:
            continue
        ms = peak_sensitivity(L).peak
        ks = _hinf(control.feedback(C, P))
        for m, c in cs.items():
            if ms <= m:
                checked += 1
                assert dm.margin <= c
        for k, c in cks.items():
            if ks <= k:
                checked += 1
                assert dm.margin <= c
    assert checked >= 10


@pytest.mark.slow
def test_paper_controllers_below_the_ceiling():
    for f in ("c3.toml", "co1.toml", "kappa_c3.toml"):
        prob = load(ROOT / "problems" / f)
        m = delay_margin(series(prob.plant, prob.controller)).margin
        lim = limits(prob.plant, max_sensitivity=peak_sensitivity(series(prob.plant, prob.controller)).peak * 1.001,
                     max_control_sensitivity=_hinf(control.feedback(prob.controller, prob.plant)) * 1.001)
        assert m <= lim.ceiling.ceiling
        assert m <= lim.bounded_ceiling.ceiling <= lim.ceiling.ceiling
    c3 = load(ROOT / "problems" / "c3.toml")
    m = delay_margin(series(c3.plant, c3.controller)).margin
    assert m == pytest.approx(0.1602, abs=5e-5)
    assert _ceiling(c3.plant).fraction(m) == pytest.approx(0.1602 / 0.284913, abs=2e-4)


@pytest.mark.slow
@pytest.mark.parametrize("bound", [None, 13.0])
def test_designed_controller_below_the_ceiling(bound):
    from design_memo import paper_order3

    P = paper_plant(1.281)
    # an IPOPT-iteration budget (exactly reproducible) well short of a full design: 0.2105 s and 0.1934 s
    # (design_memo: test_practical_section.py starts from the same design at 13, computed once per run)
    res = paper_order3(bound)
    assert res.status == DesignStatus.VERIFIED
    L = series(P, res.controller)
    assert delay_margin(L).margin == pytest.approx(res.delay_margin, rel=1e-9)
    if bound is not None:
        assert peak_sensitivity(L).peak <= bound
    ceiling = _ceiling(P, max_sensitivity=bound).ceiling
    assert res.ceiling.ceiling == ceiling
    assert 0.15 < res.delay_margin <= ceiling


# ----------------------------------------------------------------- the tests themselves
def _pick_min_eig(points, values):
    s = np.asarray(points, complex)
    g = np.asarray(values, complex)
    M = (g[:, None] + g.conj()[None, :]) / (s[:, None] + s.conj()[None, :])
    d = np.sqrt(np.real(np.diag(M)))
    return float(np.linalg.eigvalsh(M / d[:, None] / d[None, :])[0])


def test_pick_bracket_independently():
    """At the z = 1.7321 ceiling the plain Pick matrix (computed here) changes sign."""
    z = 1.7321
    res = _ceiling(paper_plant(z))
    assert res.binding == "pick"
    pts = [2.24, 6.101, z]

    def vals(h):
        return [np.sqrt(2 / h - 2.24 + 0j), np.sqrt(2 / h - 6.101 + 0j), np.sqrt(2 / h + z)]

    assert _pick_min_eig(pts, vals(res.ceiling * (1 - 1e-6))) > 0
    assert _pick_min_eig(pts, vals(res.ceiling * (1 + 1e-6))) < 0
    assert res.ceiling - res.lower <= 1e-9 * res.ceiling


def test_complex_poles_need_the_reweighted_test():
    """Poles 1 +- 3j (angle > 60 deg): the plain Pick test never fails; the reweighted one does."""
    res = _ceiling(COMPLEX_PLANT)
    assert math.isinf(res.pick_ceiling)
    assert res.binding == "reweighted" and math.isfinite(res.ceiling)
    assert res.weight["kappa"] == 0.5 and res.weight["w0_h"] == pytest.approx(2 * math.pi)
    # the failure at the ceiling, recomputed here: values G W with W = (1 + s^2 / w0^2)^(-1/2)
    h = res.ceiling
    p = np.array([1 + 3j, 1 - 3j])
    W = (1 + (p * h / (2 * math.pi)) ** 2) ** -0.5
    assert _pick_min_eig(p, np.sqrt(2 / h - p) * W) < 0
    # and the plain Pick matrix stays positive definite there
    assert _pick_min_eig(p, np.sqrt(2 / h - p)) > 0


def test_reweighting_tightens_the_paper_plant():
    res = _ceiling(paper_plant(1.281))
    assert res.binding == "reweighted"
    assert res.ceiling < res.pick_ceiling
    assert res.ceiling == pytest.approx(0.284913, abs=2e-6)
    assert _ceiling(paper_plant(1.7321)).ceiling == pytest.approx(0.186111, abs=2e-6)


@pytest.mark.slow
def test_bounds_lower_the_ceiling_monotonically():
    P = paper_plant(1.281)
    free = _ceiling(P).ceiling
    cs = [_ceiling(P, max_sensitivity=m).ceiling for m in (6.0, 8.5, 13.0, 100.0)]
    assert all(a <= b + 1e-12 for a, b in itertools.pairwise(cs))
    assert cs[-1] <= free and cs[0] < 0.5 * free
    ks = _ceiling(P, max_control_sensitivity=1000.0)
    assert ks.binding == "joint control-sensitivity bound" and ks.ceiling < ks.pointwise_ceiling < free
    both = _ceiling(P, max_sensitivity=13.0, max_control_sensitivity=1000.0)
    assert both.ceiling <= min(ks.ceiling, cs[2]) + 1e-12


def test_bound_below_its_floor_is_infeasible():
    P = paper_plant(1.281)
    r = delay_margin_ceiling(P, max_sensitivity=5.6)
    assert r.status == SolveStatus.INFEASIBLE and r.ceiling == 0.0 and "5.62308" in r.reason
    r = delay_margin_ceiling(P, max_control_sensitivity=500.0)
    assert r.status == SolveStatus.INFEASIBLE and "503.5" in r.reason
    with pytest.raises(InvalidSystemError):
        delay_margin_ceiling(P, max_sensitivity=-1.0)


# ----------------------------------------------------------------- floors
@pytest.mark.parametrize("p,b", [(2.0, 3.0), (0.1, -0.5), (50.0, 7.0)])
def test_glover_floor_one_pole(p, b):
    # P = b / (s - p): the mirror -b/(s + p) has Hankel singular value |b| / (2p)
    assert control_sensitivity_floor(control.tf([b], [1.0, -p])).floor == pytest.approx(2 * p / abs(b), rel=1e-12)
    # with a stable part and a zero added, only the antistable part counts
    P = control.tf(np.polymul([b], [1.0, 4.0]), np.polymul([1.0, -p], [1.0, 4.0 + p]))
    res = (b * (p + 4.0) / (2 * p + 4.0))  # residue at p
    assert control_sensitivity_floor(P).floor == pytest.approx(2 * p / abs(res), rel=1e-9)


def _ks_floor_by_nevanlinna_pick(P):
    """inf ||KS|| as a Nevanlinna-Pick problem on V = KS / B, V(p_i) = 1 / (P B)(p_i) (B: Blaschke)."""
    r = as_rational(P)
    poles = [q for q in np.roots(r.den) if q.real > 0]
    v = []
    for p in poles:
        # (s - p) P(s) at s = p by deflating the denominator
        q, _ = np.polydiv(r.den, np.real_if_close(np.poly([p])))
        res = np.polyval(r.num, p) / np.polyval(q, p)
        blas = np.prod([(p - o) / (p + np.conj(o)) for o in poles if o != p]) / (p + np.conj(p))
        v.append(1.0 / (res * blas))
    s = np.array(poles)
    v = np.array(v)
    A = 1 / (s[:, None] + s.conj()[None, :])
    B = A * v[:, None] * v.conj()[None, :]
    import scipy.linalg as sla

    return math.sqrt(sla.eigh(B, A, eigvals_only=True)[-1])


@pytest.mark.parametrize("plant", [paper_plant(1.281), paper_plant(1.7321), COMPLEX_PLANT, COMPLEX_ZERO_PLANT],
                         ids=["z1.281", "z1.7321", "complex", "complex-zero"])
def test_glover_floor_against_nevanlinna_pick(plant):
    assert control_sensitivity_floor(plant).floor == pytest.approx(_ks_floor_by_nevanlinna_pick(plant), rel=1e-8)


def test_glover_floor_against_an_sdp():
    """The Nehari distance as a cvxpy SDP: min g with [[g^2 A - v v^H o A]] >= 0 (one variable t = g^2)."""
    import cvxpy as cp

    P = paper_plant(1.281)
    s = np.array([2.24, 6.101])
    r = as_rational(P)
    v = []
    for p in s:
        q, _ = np.polydiv(r.den, [1.0, -p])
        other = next(o for o in s if o != p)
        v.append(1 / (np.polyval(r.num, p) / np.polyval(q, p) * (p - other) / (p + other) / (2 * p)))
    v = np.array(v)
    A = 1 / (s[:, None] + s[None, :])
    t = cp.Variable()
    cp.Problem(cp.Minimize(t), [t * A - np.outer(v, v) * A >> 0]).solve(solver=cp.CLARABEL)
    assert control_sensitivity_floor(P).floor == pytest.approx(math.sqrt(t.value), rel=1e-5)


@pytest.mark.parametrize("p,z", [(1.0, 3.0), (2.0, 0.5), (0.2, 40.0)])
def test_complementary_floor_one_pole_one_zero(p, z):
    P = control.tf([1.0, -z], np.polymul([1.0, -p], [1.0, 1.0]))
    assert complementary_floor(P).floor == pytest.approx(abs(z + p) / abs(z - p), rel=1e-10)


def test_floors_of_the_paper_plant():
    P = paper_plant(1.281)
    assert sensitivity_floor(P).floor == pytest.approx(5.6231, abs=1e-4)
    # one zero: inf ||T|| = prod |(z + p_i) / (z - p_i)| as for S
    assert complementary_floor(P).floor == pytest.approx(pick_closed_form(1.281, 2.24, 6.101), rel=1e-9)
    assert complementary_floor(control.tf([1.0], [1.0, -2.0])).floor == pytest.approx(1.0)
    assert control_sensitivity_floor(control.tf([1.0], [1.0, 2.0])).floor == 0.0


# ----------------------------------------------------------------- scale and input handling
def _time_scaled(P, alpha):
    """P(s / alpha)."""
    r = as_rational(P)
    num = r.num * alpha ** -np.arange(len(r.num) - 1, -1, -1.0)
    den = r.den * alpha ** -np.arange(len(r.den) - 1, -1, -1.0)
    return control.tf(num, den)


SCALE_PLANTS = {"paper": paper_plant(1.281), "complex": COMPLEX_PLANT}
# the bounded ceilings (0.7 to 2.6 s of CPU each) at one power of two (bit-exact) and one other scale per plant;
# between the two plants every scale meets the bounds once.  (The paper plant's ||KS||-bounded ceiling scales in
# test_limits_joint_ks.py::test_time_scaling, alone and with ||S|| <= 13, at 0.01 and 2^5.)
BOUNDED_SCALES = {"paper": (2.0 ** -7, 13.7), "complex": (0.37, 2.0 ** 8)}
SCALE_BOUNDS = {"paper": ({"max_sensitivity": 13.0},),
                "complex": ({"max_sensitivity": 13.0}, {"max_control_sensitivity": 1500.0})}


@pytest.mark.slow
@pytest.mark.parametrize("alpha", [2.0 ** -7, 0.37, 13.7, 2.0 ** 8])  # (synth.lti trims coefficients below 1e-14 of the largest)
@pytest.mark.parametrize("name", sorted(SCALE_PLANTS))
def test_results_scale_exactly(alpha, name):
    """Frequencies times alpha: every ceiling divides by alpha, the floors do not change."""
    plant = SCALE_PLANTS[name]
    rtol = 0.0 if math.log2(alpha).is_integer() else 1e-9
    la, lb = limits_of(plant), limits(_time_scaled(plant, alpha))
    assert lb.ceiling.ceiling * alpha == pytest.approx(la.ceiling.ceiling, rel=rtol, abs=0)  # (no bound)
    if alpha in BOUNDED_SCALES[name]:
        for kw in SCALE_BOUNDS[name]:
            a = _ceiling(plant, **kw)
            b = delay_margin_ceiling(_time_scaled(plant, alpha), **kw)
            assert b.ceiling * alpha == pytest.approx(a.ceiling, rel=rtol, abs=0)
    assert lb.complementary.floor == pytest.approx(la.complementary.floor, rel=1e-9)
    assert lb.control_sensitivity.floor == pytest.approx(la.control_sensitivity.floor, rel=1e-9)


@pytest.mark.parametrize("name", sorted(SCALE_PLANTS))
def test_gain_leaves_the_ceiling_and_divides_the_ks_floor(name):
    """c P: the ceiling ignores the gain, the KS floor divides by it."""
    plant = SCALE_PLANTS[name]
    la = limits_of(plant)
    g = delay_margin_ceiling(1e6 * plant).ceiling
    assert g == pytest.approx(la.ceiling.ceiling, rel=1e-12)
    assert control_sensitivity_floor(1e6 * plant).floor == pytest.approx(la.control_sensitivity.floor / 1e6, rel=1e-9)


def test_special_plants():
    assert math.isinf(delay_margin_ceiling(control.tf([1.0], [1.0, 1.0])).ceiling)  # stable: C = 0
    # an integrator is not an open right-half-plane pole: 1/(s (s - 2)) has the ceiling of 1/(s - 2)
    r = delay_margin_ceiling(control.tf([1.0], [1.0, -2.0, 0.0]))
    assert r.ceiling == pytest.approx(1.0, rel=1e-10) and r.data.axis_poles == (0j,)
    assert math.isinf(delay_margin_ceiling(control.tf([1.0], [1.0, 0.0, 1.0])).ceiling)
    # a stable strictly proper plant: ||S|| >= 1 (S(inf) = 1) still holds, C = 0 meets any M > 1
    stable_nmp = control.tf([1.0, -1.0], [1.0, 2.0, 1.0])
    assert delay_margin_ceiling(stable_nmp, max_sensitivity=0.9).status == SolveStatus.INFEASIBLE
    assert math.isinf(delay_margin_ceiling(stable_nmp, max_sensitivity=1.1).ceiling)
    with pytest.raises(InvalidSystemError, match="repeated"):
        delay_margin_ceiling(control.tf([1.0], [1.0, -2.0, 1.0]))
    with pytest.raises(InvalidSystemError, match="cancellation"):
        delay_margin_ceiling(control.tf([1.0, -1.0], [1.0, 1.0, -2.0]))


def test_result_to_dict_is_json():
    res = limits(paper_plant(1.281), max_sensitivity=13.0)
    d = json.loads(json.dumps(__import__("synth.core.serialize", fromlist=["to_jsonable"]).to_jsonable(res)))
    assert d["status"] == "ok"
    assert d["ceiling"]["ceiling"] == pytest.approx(res.ceiling.ceiling)
    assert d["bounded_ceiling"]["max_sensitivity"] == 13.0
    assert d["floors"]["control_sensitivity"]["floor"] == pytest.approx(503.528, abs=1e-3)


# ----------------------------------------------------------------- CLI
class _Run:
    def __init__(self, code, out, err):
        self.returncode, self.stdout, self.stderr = code, out, err


@pytest.fixture
def _cli(capsys):
    from synth.cli import main

    def run(*args):
        code = main(["limits", *args])
        cap = capsys.readouterr()
        return _Run(code, cap.out, cap.err)

    return run


@pytest.mark.slow
def test_cli_paper_plant_json(_cli):
    out = _cli("--z", "1.281", "--max-sensitivity", "13", "--max-control-sensitivity", "1000", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["ceiling"]["ceiling"] == pytest.approx(_ceiling(paper_plant(1.281)).ceiling, rel=1e-12)
    both = _ceiling(paper_plant(1.281), max_sensitivity=13.0, max_control_sensitivity=1000.0)
    assert d["bounded_ceiling"]["ceiling"] == pytest.approx(both.ceiling, rel=1e-12)
    assert d["bounded_ceiling"]["binding"] == "joint control-sensitivity bound"
    assert d["bounded_ceiling"]["ceiling"] < d["bounded_ceiling"]["pointwise_ceiling"]


def test_cli_problem_file_and_coefficients(_cli):
    out = _cli(str(ROOT / "problems" / "c3.toml"))
    assert out.returncode == 0 and "0.284913 s" in out.stdout
    out = _cli("--plant-num", "1,-5", "--plant-den", "1,-2")
    assert out.returncode == 0 and "0.6 s" in out.stdout


@pytest.mark.parametrize("args,msg", [(("--z", "2.24"), "cancels"), ((), "exactly one plant"),
                                      (("--plant-num", "1"), "both"),
                                      (("--plant-num", "1", "--plant-den", "1,-2,1"), "repeated")])
def test_cli_errors_are_one_line(_cli, args, msg):
    try:
        out = _cli(*args)
    except SystemExit as exc:  # argparse usage errors
        pytest.fail(f"usage error {exc}")
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and msg in out.stderr and "Traceback" not in out.stderr


def test_extension_intervals_contain_an_actual_loop():
    """C3 (margin 0.1602 s, ||S|| = 740.6): at h = 0.16 its own G(sigma), S(sigma), V(sigma) lie in the intervals."""
    from synth.limits.pick import bounded_real_interval, positive_real_interval

    prob = load(ROOT / "problems" / "c3.toml")
    P, C = prob.plant, prob.controller
    L = series(P, C)
    h = 0.16
    M = peak_sensitivity(L).peak * 1.0001
    sig = np.geomspace(0.05, 200.0, 40)
    T = np.real(L(sig) / (1 + L(sig)))
    G = np.sqrt(2 / h - sig * (2 * T - 1))
    pts = np.array([2.24, 6.101, 1.281])
    lo, hi = positive_real_interval(pts, np.sqrt(2 / h + np.array([-2.24, -6.101, 1.281])), sig)
    assert np.all(lo <= G * (1 + 1e-9)) and np.all(G <= hi * (1 + 1e-9))
    assert np.max(hi - lo) > 0  # not a trivial interval
    lo, hi = bounded_real_interval(pts, np.array([0.0, 0.0, 1.0]) / M, sig)
    S = 1 - T
    assert np.all(lo * M <= S + 1e-9) and np.all(S <= hi * M + 1e-9)
