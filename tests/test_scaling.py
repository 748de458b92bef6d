"""Exact at any scale and order: time and gain scalings, high-order zpk loops.

A loop ``L(s)`` with its frequencies multiplied by ``alpha``, ``L_alpha(s) = L(s / alpha)``,
has the delay margin ``DM / alpha``, the same closed-loop stability and the same
``||S||_inf`` (the closed-loop roots are ``alpha`` times the original ones); a gain ``g``
moved from the controller into the plant changes nothing of ``L = P C``.  These
identities are the independent reference: the unscaled numbers are themselves checked
against the paper, closed forms and second methods in ``test_analysis.py``, and here
against the textbook polynomial recipe (``independent.poly_delay_margin``) at
moderate order.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from independent import poly_delay_margin
from synth import problems
from synth.analysis import delay_margin, loop_norms, peak_sensitivity, stability_intervals
from synth.loop import as_loop
from synth.errors import InvalidSystemError
from synth.lti import as_rational, series, zpk

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
PAPER = {name: problems.load(ROOT / "problems" / f"{name}.toml") for name in ("c3", "co1")}
FAST = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])

alphas = st.floats(min_value=-3.0, max_value=3.0).map(lambda e: 10.0 ** e)
gains = st.floats(min_value=-6.0, max_value=6.0).map(lambda e: 10.0 ** e)


def time_scaled_coeffs(sys, alpha):
    """Coefficients of ``G(s / alpha)`` (numerator and denominator rescaled power by power)."""
    r = as_rational(sys)
    n = len(r.den) - 1

    def sc(c):
        k = len(c) - 1
        return np.array([ci * alpha ** (n - (k - i)) for i, ci in enumerate(c)])
    # G(s/alpha) = sum a_i (s/alpha)^i / sum b_j (s/alpha)^j; multiply both by alpha^n
    return sc(r.num), sc(r.den)


def time_scaled_zpk(sys, alpha):
    """``G(s / alpha)`` in factored form: roots times ``alpha``, gain times ``alpha^(np - nz)``."""
    r = as_rational(sys)
    z, p = r.zeros(), r.poles()
    return zpk(alpha * z, alpha * p, r.gain() * alpha ** (len(p) - len(z)))


def rel(a, b):
    if math.isinf(a) or math.isinf(b):
        return 0.0 if a == b else math.inf
    return abs(a - b) / max(abs(b), 1e-300)


# --------------------------------------------------------------------------- paper loops


@pytest.mark.parametrize("name", ["c3", "co1"])
@FAST
@given(alpha=alphas)
def test_paper_loop_time_scaling(name, alpha):
    prob = PAPER[name]
    L = series(prob.plant, prob.controller)
    base = delay_margin(L)
    base_s = peak_sensitivity(L).peak
    Pa = time_scaled_coeffs(prob.plant, alpha)
    Ca = time_scaled_coeffs(prob.controller, alpha)
    for La in (series(Pa, Ca), series(time_scaled_zpk(prob.plant, alpha), time_scaled_zpk(prob.controller, alpha))):
        r = delay_margin(La)
        assert r.stable_at_zero == base.stable_at_zero
        assert r.unstable_poles_at_zero == base.unstable_poles_at_zero
        assert rel(r.margin, base.margin / alpha) <= 1e-9
        assert rel(peak_sensitivity(La).peak, base_s) <= 1e-9
        # every stability interval scales too
        h = prob.horizon
        iv0 = stability_intervals(L, h).intervals
        iva = stability_intervals(La, h / alpha).intervals
        assert len(iva) == len(iv0)
        for a, b in zip(iva, iv0):
            assert a.lower == pytest.approx(b.lower / alpha, rel=1e-9, abs=0.0)
            assert a.upper == pytest.approx(b.upper / alpha, rel=1e-9)


@pytest.mark.parametrize("name", ["c3", "co1"])
@FAST
@given(g=gains)
def test_paper_loop_gain_scaling(name, g):
    prob = PAPER[name]
    P, C = as_rational(prob.plant), as_rational(prob.controller)
    base = delay_margin(series(P, C))
    base_n = loop_norms(P, C)
    Pg, Cg = P.scaled(g), C.scaled(1.0 / g)
    r = delay_margin(series(Pg, Cg))
    assert r.stable_at_zero == base.stable_at_zero
    assert rel(r.margin, base.margin) <= 1e-9
    n = loop_norms(Pg, Cg)
    assert rel(n.sensitivity, base_n.sensitivity) <= 1e-9
    assert rel(n.complementary_sensitivity, base_n.complementary_sensitivity) <= 1e-9
    # K S = C S: the controller carries 1/g
    assert rel(n.control_sensitivity, base_n.control_sensitivity / g) <= 1e-9
    assert rel(n.controller, base_n.controller / g) <= 1e-9


# --------------------------------------------------------------------------- random zpk loops


@st.composite
def zpk_loops(draw, max_order=60):
    """A random real loop: a dominant low-order part plus fast poles and far zeros.

    Dominant part ``k / ((s + a)(s + b))`` (crossover near ``sqrt(k)``, finite delay
    margin), optionally with an unstable pole and a right-half-plane zero; then
    lightly to well damped pole pairs and real poles 10 to 1000 times faster than
    the crossover (unit DC gain each) and far minimum- or non-minimum-phase zeros,
    up to ``max_order`` poles in all.
    """
    a = draw(st.floats(0.2, 5.0))
    b = draw(st.floats(0.2, 5.0))
    sign_a = draw(st.sampled_from([1.0, 1.0, -1.0]))
    k_rel = draw(st.floats(1.5, 20.0))
    zeros, poles = [], [-sign_a * a, -b]
    k = k_rel * a * b
    wc = math.sqrt(k)
    order = draw(st.integers(2, max_order))
    while len(poles) < order:
        w = wc * 10.0 ** draw(st.floats(1.0, 3.0))
        if order - len(poles) >= 2 and draw(st.booleans()):
            zeta = draw(st.floats(0.2, 1.0))
            re, im = -zeta * w, w * math.sqrt(1 - zeta * zeta)
            poles += [complex(re, im), complex(re, -im)]
            k *= w * w
        else:
            poles.append(-w)
            k *= w
        if len(zeros) < len(poles) - 2 and draw(st.integers(0, 4)) == 0:
            wz = wc * 10.0 ** draw(st.floats(1.0, 3.0))
            side = draw(st.sampled_from([1.0, -1.0]))
            zeros.append(side * wz)
            k /= -side * wz  # keep the DC gain: (s - z) / (-z)
    return np.array(zeros, complex), np.array(poles, complex), float(k)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(loop=zpk_loops(), alpha=alphas)
def test_random_zpk_loops_time_scaling(loop, alpha):
    z, p, k = loop
    L = zpk(z, p, k)
    ka = k * alpha ** (len(p) - len(z))
    with np.errstate(over="ignore"):
        representable = math.isfinite(ka) and bool(np.all(np.isfinite(np.poly(alpha * p))))
    if not representable:
        # (e.g. 60 poles near 8e6 rad/s: coefficients beyond 1e308) refused by name, never analysed
        with pytest.raises(InvalidSystemError, match="overflow|NaN or infinite"):
            zpk(alpha * z, alpha * p, ka)
        return
    La = zpk(alpha * z, alpha * p, ka)
    base, scaled = delay_margin(L), delay_margin(La)
    assert scaled.stable_at_zero == base.stable_at_zero
    assert scaled.unstable_poles_at_zero == base.unstable_poles_at_zero
    assert rel(scaled.margin, base.margin / alpha) <= 1e-9
    assert rel(peak_sensitivity(La).peak, peak_sensitivity(L).peak) <= 1e-9


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(loop=zpk_loops(max_order=6))
def test_random_moderate_loops_against_polynomial_recipe(loop):
    """At moderate order the textbook recipe on expanded coefficients is a second method."""
    z, p, k = loop
    L = zpk(z, p, k)
    num = k * np.real(np.poly(z)) if len(z) else np.array([k])
    den = np.real(np.poly(p))
    cl = np.roots(np.polyadd(den, num))
    r = delay_margin(L)
    assert r.stable_at_zero == bool(np.all(cl.real < 0))
    assert delay_margin((num, den)).stable_at_zero == r.stable_at_zero
    if r.stable_at_zero:
        assert rel(r.margin, poly_delay_margin(num, den)) <= 1e-8


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(loop=zpk_loops(), g=gains)
def test_random_zpk_loops_gain_moved_between_plant_and_controller(loop, g):
    z, p, k = loop
    # plant: the first two (dominant) poles; controller: the rest
    P = zpk([], p[:2], g * k)
    C = zpk(z, p[2:], 1.0 / g)
    base = delay_margin(zpk(z, p, k))
    r = delay_margin(series(P, C))
    assert r.stable_at_zero == base.stable_at_zero
    assert rel(r.margin, base.margin) <= 1e-9
    if base.stable_at_zero:
        assert rel(loop_norms(P, C).sensitivity, peak_sensitivity(zpk(z, p, k)).peak) <= 1e-9


def test_high_order_loop_stays_high_order():
    """Order 60, real poles from 1 to 1e3 rad/s: no pole lost; crossover and margin in closed form."""
    rng = np.random.default_rng(7)
    p = -np.sort(10.0 ** rng.uniform(0, 3, 60))
    K = 2.0 * float(np.prod(-p))
    L = zpk([], p, K)
    loop = as_loop(L)
    assert loop.order == 60 and loop.poles.size == 60
    # |L(jw)| = K / prod |jw - p| is decreasing: one crossover, log|L| = 0 solved independently
    import scipy.optimize as sopt

    def log_mag(w):
        return math.log(K) - float(np.sum(0.5 * np.log(w * w + p * p)))
    w_c = sopt.brentq(log_mag, 1e-6, 1e6, xtol=1e-14, rtol=1e-15)
    r = delay_margin(L)
    assert len(r.crossings) == 1 and rel(r.crossings[0].frequency, w_c) <= 1e-12
    phase = -float(np.sum(np.arctan(w_c / -p)))
    h0 = ((phase + math.pi) % (2 * math.pi)) / w_c
    if r.stable_at_zero:
        assert rel(r.margin, h0) <= 1e-9
    assert rel(r.crossings[0].delay, h0) <= 1e-9


def test_clustered_poles_peak_found_at_every_scale():
    """A loop found by the property test above: 26 poles with repeated clusters, where the
    Hamiltonian iteration stopped 3.6e-5 below the true ``||S||`` (3.2188172 at 3.7528 rad/s,
    confirmed on a 400001-point grid); the grid refinement must recover it at both scales."""
    z = np.array([-654.51504708, -654.51504708, 3680.60858932, -368.06085893])
    p = np.array([-2.29161635, -1 / 3, -155.209977, -65.4515047, -276.006707, -3680.60859,
                  -168.167863 + 120.658877j, -168.167863 - 120.658877j, -206.975831, -368.060859,
                  -29.0977658 + 112.69516233j, -29.0977658 - 112.69516233j, -3680.60859, -3680.60859,
                  -19.8748871 + 46.83731257j, -19.8748871 - 46.83731257j, -1163.91063, -1163.91063,
                  -395.52108, -395.52108, -80.0188559 + 84.52137175j, -80.0188559 - 84.52137175j,
                  -65.4515047, -490.817044, -490.817044, -654.515047])
    k = -1.1065778587313023e+49
    alpha = 10 ** 0.5
    L = zpk(z, p, k)
    La = zpk(alpha * z, alpha * p, k * alpha ** (len(p) - len(z)))
    w = np.linspace(3.70, 3.80, 20001)
    grid_peak = float(np.max(np.abs(1.0 / (1.0 + as_loop(L).freqresp(w)))))
    for sys in (L, La):
        ps = peak_sensitivity(sys)
        assert ps.peak >= grid_peak * (1 - 1e-12)
        assert rel(ps.peak, grid_peak) <= 1e-9
