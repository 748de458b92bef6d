"""Exact delay analysis against the paper, closed forms and independent methods."""

import math

import control
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from independent import (dde_rightmost_root, growth_rate, poly_crossovers, poly_delay_margin,
                         realization, simulate_dde)
from paper_cases import c3, co1, plant
from synth.analysis import (closed_loop_poles, delay_margin, encirclements, peak_sensitivity,
                            stability_intervals)
from synth.errors import InvalidSystemError, SynthError
from synth.lti import series


def loop_coeffs(L):
    return np.asarray(L.num, float), np.asarray(L.den, float)


# --------------------------------------------------------------------------- paper


def test_c3_delay_margin_matches_paper():
    r = delay_margin(series(plant(), c3()))
    assert r.stable_at_zero
    assert r.margin == pytest.approx(0.1602, abs=1e-4)


def test_kappa_c3_delay_margin_in_paper_range():
    r = delay_margin(series(plant(), c3(1.09)))
    assert 0.147 <= r.margin <= 0.150


def test_co1_margin_and_sensitivity():
    L = series(plant(), co1())
    assert delay_margin(L).margin == pytest.approx(0.0021, abs=1e-4)
    assert peak_sensitivity(L).peak == pytest.approx(5.6231, rel=0.01)


def test_c3_nyquist_encircles_twice_ccw():
    L = series(plant(), c3())
    assert encirclements(L, 0.1575) == 2
    # Nyquist: Z = P - N = 2 - 2 = 0, consistent with the interval count
    assert stability_intervals(L, 0.2).is_stable(0.1575)
    # beyond the margin the count drops (two closed-loop roots in the RHP)
    assert encirclements(L, 0.17) == 0


def test_peak_sensitivity_c3_against_python_control():
    L = series(plant(), c3(1.09))
    S = control.feedback(1, control.tf(L.num, L.den))
    ref = control.norm(S, "inf", tol=1e-10)
    ps = peak_sensitivity(L)
    assert ps.peak == pytest.approx(ref, rel=1e-6)
    assert abs(1 / (1 + L.freqresp(ps.frequency)[()])) == pytest.approx(ps.peak, rel=1e-9)


# --------------------------------------------------------------------------- closed forms


@pytest.mark.parametrize("k,a", [(2.0, 1.0), (5.0, 1.0), (1.5, 0.3), (10.0, 9.0)])
def test_first_order_unstable_closed_form(k, a):
    # L = k/(s - a), k > a > 0: w = sqrt(k^2 - a^2), DM = atan(w / a) / w
    w = math.sqrt(k * k - a * a)
    r = delay_margin(([k], [1.0, -a]))
    assert r.margin == pytest.approx(math.atan(w / a) / w, rel=1e-12)
    assert r.critical_frequency == pytest.approx(w, rel=1e-12)


@pytest.mark.parametrize("k,a", [(2.0, 1.0), (3.0, 0.5)])
def test_first_order_stable_closed_form(k, a):
    w = math.sqrt(k * k - a * a)
    r = delay_margin(([k], [1.0, a]))
    assert r.margin == pytest.approx((math.pi - math.atan2(w, a)) / w, rel=1e-12)


def test_no_crossover_gives_infinite_margin():
    r = delay_margin(([0.5], [1.0, 1.0]))
    assert r.margin == math.inf and r.crossings == ()


def test_unstable_at_zero_delay_gives_zero_margin():
    r = delay_margin(([0.5], [1.0, -1.0]))  # s - 1 + 0.5: unstable
    assert r.margin == 0.0 and not r.stable_at_zero and r.unstable_poles_at_zero == 1


# --------------------------------------------------------------------------- independent methods


def random_stable_loop(rng, order):
    """A loop of the given order whose closed loop is stable without delay."""
    while True:
        poles = -np.abs(rng.lognormal(0, 1.2, order))
        num_roots = -np.abs(rng.lognormal(0, 1.2, rng.integers(0, order)))
        num = np.atleast_1d(np.poly(num_roots)) * rng.uniform(0.5, 5) * np.prod(np.abs(poles)) / max(np.prod(np.abs(num_roots)), 1e-9)
        den = np.poly(poles)
        if np.all(np.roots(np.polyadd(den, num)).real < 0):
            return num, den


@pytest.mark.parametrize("seed", range(8))
def test_margin_matches_polynomial_method(seed):
    rng = np.random.default_rng(seed)
    num, den = random_stable_loop(rng, int(rng.integers(2, 7)))
    ours = delay_margin((num, den)).margin
    ref = poly_delay_margin(num, den)
    assert ours == pytest.approx(ref, rel=1e-8) or (math.isinf(ours) and math.isinf(ref))


def test_crossovers_match_polynomial_roots():
    L = series(plant(), c3())
    ours = sorted(c.frequency for c in delay_margin(L).crossings)
    ref = poly_crossovers(*loop_coeffs(L))
    np.testing.assert_allclose(ours, ref, rtol=1e-7)


LOOPS = {
    "first-order unstable": (np.array([2.0]), np.array([1.0, -1.0])),
    "second-order lag": (np.array([4.0]), np.array([1.0, 1.2, 1.0])),
    "1.09 C3 acrobot": loop_coeffs(series(plant(), c3(1.09))),
    "C3 acrobot": loop_coeffs(series(plant(), c3())),
}


@pytest.mark.parametrize("name", list(LOOPS))
def test_intervals_agree_with_spectral_roots(name):
    num, den = LOOPS[name]
    iv = stability_intervals((num, den), 1.5)
    A, B, C = realization(num, den)
    switches = sorted({s[0] for s in iv.switches})
    hs = np.linspace(0.0, 1.5, 31)
    checked = 0
    for h in hs:
        if any(abs(h - s) < 0.01 for s in switches):
            continue  # too close to a crossing for a finite discretization
        root = dde_rightmost_root(A, B, C, h, N=30)
        assert (root.real < 0) == iv.is_stable(h), (name, h, root)
        assert iv.unstable_count(h) == 0 or root.real > 0
        checked += 1
    assert checked > 20


def test_interval_that_starts_after_zero():
    # unstable open and closed loop at h = 0, stabilized by delays in about (1.171, 1.612)
    num, den = np.array([-1.81415642, -1.44506536]), np.array([1.0, -0.17062441, 2.16320636])
    iv = stability_intervals((num, den), 6.0)
    A, B, C = realization(num, den)
    assert iv.unstable_poles_at_zero == 2
    assert len(iv.intervals) == 1 and iv.intervals[0].lower > 1.0
    v = iv.intervals[0]
    for h in np.linspace(v.lower, v.upper, 9)[1:-1]:
        assert dde_rightmost_root(A, B, C, h, N=40).real < 0
    for h in (0.5 * v.lower, 0.98 * v.lower, 1.02 * v.upper, 1.5 * v.upper):
        assert dde_rightmost_root(A, B, C, h, N=40).real > 0
    assert delay_margin((num, den)).margin == 0.0


@pytest.mark.parametrize("name", ["first-order unstable", "second-order lag", "1.09 C3 acrobot"])
def test_time_domain_simulation_brackets_margin(name):
    num, den = LOOPS[name]
    dm = delay_margin((num, den)).margin
    A, B, C = realization(num, den)
    for factor, stable in ((0.97, True), (1.03, False)):
        h = factor * dm
        steps = max(int(math.ceil(h / 2e-3)), 1)
        root = dde_rightmost_root(A, B, C, h, N=40)
        T = min(80.0, 6.0 / abs(root.real))
        t, y = simulate_dde(A, B, C, h, T=T, dt=h / steps)
        rate = growth_rate(t, y)
        assert (rate < 0) == stable, (name, factor, rate)


def test_closed_loop_poles_are_roots_of_characteristic_polynomial():
    L = series(plant(), c3())
    num, den = loop_coeffs(L)
    ref = np.sort_complex(np.roots(np.polyadd(den, num)))
    ours = np.sort_complex(closed_loop_poles(L))
    np.testing.assert_allclose(ours, ref, rtol=1e-6, atol=1e-6)


# --------------------------------------------------------------------------- sensitivity with delay


def test_delayed_peak_sensitivity_against_dense_grid():
    L = series(plant(), c3(1.09))
    w = np.linspace(1e-3, 60, 400001)
    for h in (0.05, 0.12):
        ps = peak_sensitivity(L, h)
        grid = np.max(np.abs(1 / (1 + L.freqresp(w) * np.exp(-1j * w * h))))
        assert ps.stable
        assert ps.peak >= grid * (1 - 1e-9)
        assert ps.peak == pytest.approx(grid, rel=1e-4)


def test_delayed_peak_is_infinite_when_unstable():
    L = series(plant(), c3(1.09))
    assert peak_sensitivity(L, 0.2).peak == math.inf


def test_delayed_peak_tends_to_undelayed_peak():
    L = series(plant(), c3(1.09))
    assert peak_sensitivity(L, 1e-9).peak == pytest.approx(peak_sensitivity(L).peak, rel=1e-6)


# --------------------------------------------------------------------------- properties


@st.composite
def stable_loops(draw):
    seed = draw(st.integers(0, 10_000))
    order = draw(st.integers(1, 6))
    return random_stable_loop(np.random.default_rng(seed), order)


@settings(max_examples=30, deadline=None)
@given(stable_loops(), st.floats(0.05, 0.95))
def test_extra_delay_reduces_margin_by_itself(loop, frac):
    num, den = loop
    dm = delay_margin((num, den)).margin
    if not math.isfinite(dm):
        return
    theta = frac * dm
    r = delay_margin((num, den), delay=theta)
    assert r.margin == pytest.approx(dm - theta, rel=1e-9, abs=1e-12)
    # and the loop with that delay is confirmed stable/unstable either side by the spectral method
    A, B, C = realization(num, den) if len(num) < len(den) else (None, None, None)
    if A is not None and dm < 50:
        assert dde_rightmost_root(A, B, C, theta, N=30).real < 0


@settings(max_examples=30, deadline=None)
@given(stable_loops(), st.floats(0.1, 10.0))
def test_time_scaling_scales_margin(loop, alpha):
    num, den = loop
    dm = delay_margin((num, den)).margin
    # L(s / alpha): coefficient of s^k divided by alpha^k  (time runs alpha times faster)
    def scale(p):
        k = len(p) - 1
        return np.array([c / alpha ** (k - i) for i, c in enumerate(p)])
    dm_a = delay_margin((scale(num), scale(den))).margin
    if math.isinf(dm):
        assert math.isinf(dm_a)
    else:
        assert dm_a == pytest.approx(dm / alpha, rel=1e-8)


# --------------------------------------------------------------------------- high order


def test_order_40_loop_with_far_poles():
    rng = np.random.default_rng(7)
    # 2/(s+1), 19 lead-lag pairs, 20 poles between -100 and -1e4: order 40
    sys = control.ss(control.tf([2.0], [1.0, 1.0]))
    for _ in range(19):
        p = rng.uniform(0.5, 20)
        zz = p * rng.uniform(0.8, 1.25)
        sys = control.series(sys, control.ss(control.tf([p / zz, p], [1.0, p])))
    for p in rng.uniform(100, 1e4, 20):
        sys = control.series(sys, control.ss(control.tf([p], [1.0, p])))
    assert sys.nstates == 40
    L = sys
    r = delay_margin(L)
    assert r.stable_at_zero
    # check against the characteristic roots at delays just below and above the margin
    A = np.asarray(L.A); B = np.asarray(L.B); C = np.asarray(L.C)
    assert dde_rightmost_root(A, B, C, 0.98 * r.margin, N=16).real < 0
    assert dde_rightmost_root(A, B, C, 1.02 * r.margin, N=16).real > 0


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "L, fragment",
    [
        (([1.0, 2.0, 3.0], [1.0, 1.0]), "improper"),
        (([float("nan")], [1.0, 1.0]), "NaN"),
        (([1.0], [float("inf"), 1.0]), "NaN or infinite"),
        (([2.0, 1.0], [1.0, 1.0]), "|L(inf)|"),
        (([1.0, 1.0], [1.0, 1.0]), "|L(inf)|"),
        (([1.0], [0.0]), "zero denominator"),
        ("not a system", "TransferFunction"),
    ],
)
def test_bad_loops_raise_synth_error(L, fragment):
    with pytest.raises(InvalidSystemError) as exc:
        delay_margin(L)
    assert fragment in str(exc.value)
    assert isinstance(exc.value, SynthError)


def test_bad_delay_arguments():
    with pytest.raises(InvalidSystemError):
        peak_sensitivity(([1.0], [1.0, 1.0]), delay=-1.0)
    with pytest.raises(InvalidSystemError):
        stability_intervals(([1.0], [1.0, 1.0]), float("nan"))


def test_fast_crossover_does_not_enumerate_every_event():
    # L = k/(s + 1), k = 1e8: crossings every 2 pi / 1e8 s; the horizon of 1 s holds 1.6e7 of them
    k = 1e8
    w = math.sqrt(k * k - 1)
    iv = stability_intervals(([k], [1.0, 1.0]), 1.0)
    dm = (math.pi - math.atan(w)) / w
    assert len(iv.intervals) == 1 and iv.intervals[0].upper == pytest.approx(dm, rel=1e-9)
    assert len(iv.switches) < 10 and not iv.switches_complete
    # the root count is still known in closed form anywhere in the horizon
    h = 0.5
    assert iv.unstable_count(h) == 2 * (math.floor((h - dm) / (2 * math.pi / w)) + 1)
