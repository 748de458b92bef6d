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
    """Coefficients of a loop that ``series`` returned as a ``control.TransferFunction``."""
    assert isinstance(L, control.TransferFunction)
    return np.asarray(L.num[0][0], float), np.asarray(L.den[0][0], float)


def freqresp(L, w):
    """``L(jw)`` from python-control's own evaluation."""
    return np.asarray(L(1j * np.asarray(w, dtype=float)), dtype=complex)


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
    S = control.feedback(1, L)
    ref = control.norm(S, "inf", tol=1e-10)
    ps = peak_sensitivity(L)
    assert ps.peak == pytest.approx(ref, rel=1e-6)
    assert abs(1 / (1 + freqresp(L, ps.frequency))) == pytest.approx(ps.peak, rel=1e-9)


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
        grid = np.max(np.abs(1 / (1 + freqresp(L, w) * np.exp(-1j * w * h))))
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


@pytest.mark.slow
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


# --------------------------------------------------------------------------- scale, order, structure


def test_scaled_fourth_order_loop_against_closed_form():
    # 2e16 / (s + 1e4)^4 = 2 / (s'/1 + 1)^4 with s = 1e4 s': |L| = 1 at w'^2 = sqrt(2) - 1
    wp = math.sqrt(math.sqrt(2.0) - 1.0)
    dm = (math.pi - 4.0 * math.atan(wp)) / wp / 1e4
    r = delay_margin(([2e16], [1.0, 4e4, 6e8, 4e12, 1e16]))
    assert r.stable_at_zero and r.margin == pytest.approx(dm, rel=1e-12)
    assert r.critical_frequency == pytest.approx(1e4 * wp, rel=1e-13)
    from synth.lti import zpk
    assert delay_margin(zpk([], [-1e4] * 4, 2e16)).margin == pytest.approx(dm, rel=1e-12)
    ss = control.ss(control.tf([2e16], [1.0, 4e4, 6e8, 4e12, 1e16]))
    assert delay_margin(ss).margin == pytest.approx(dm, rel=1e-9)


def test_proper_loop_with_tiny_leading_coefficients_stays_proper():
    # L = 0.1 (s/1e8)^2 / (s/1e8 + 1)^2: both leading coefficients are 1e-16 of the largest
    from synth.loop import as_loop
    L = ([1e-17, 0.0, 0.0], [1e-16, 2e-8, 1.0])
    loop = as_loop(L)
    assert loop.order == 2 and loop.d == pytest.approx(0.1, rel=1e-14)
    # |L(jw)| = 0.1 x^2 / (1 + x^2) < 1 for every w: no crossover, stable for every delay
    r = delay_margin(L)
    assert r.stable_at_zero and math.isinf(r.margin)


def test_cli_scaled_loop_prints_the_closed_form_margin():
    import json
    import subprocess
    import sys
    from pathlib import Path

    wp = math.sqrt(math.sqrt(2.0) - 1.0)
    dm = (math.pi - 4.0 * math.atan(wp)) / wp / 1e4
    r = subprocess.run([sys.executable, "-m", "synth.cli", "margin", "--plant-num", "2e16", "--plant-den",
                        "1,4e4,6e8,4e12,1e16", "--controller-num", "1", "--controller-den", "1", "--json"],
                       capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1], timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["delay_margin"] == pytest.approx(dm, rel=1e-12)


@pytest.mark.parametrize("form", ["zpk", "coefficients"])
def test_36th_order_loop_against_closed_form(form):
    # K/(s+3)^36 with |L(0)| = 1.1: crossover (w^2 + 9)^18 = K, phase -36 atan(w/3); closed-loop
    # roots -3 + K^(1/36) e^{j pi (2k+1)/36}, the rightmost at -3 + 3 * 1.1^(1/36) cos(pi/36) < 0
    from synth.lti import zpk
    K = 1.1 * 3.0 ** 36
    w = 3.0 * math.sqrt(1.1 ** (1.0 / 18.0) - 1.0)
    dm = (math.pi - 36.0 * math.atan(w / 3.0)) / w
    assert -3.0 + 3.0 * 1.1 ** (1.0 / 36.0) * math.cos(math.pi / 36.0) < 0
    L = zpk([], [-3.0] * 36, K) if form == "zpk" else ([K], np.poly([-3.0] * 36))
    r = delay_margin(L)
    assert r.stable_at_zero and r.unstable_poles_at_zero == 0
    assert r.margin == pytest.approx(dm, rel=1e-9)
    assert r.margin == pytest.approx(2.39, abs=0.01)


def test_no_relative_trimming_of_coefficients():
    from synth.lti import as_rational
    # degree 40 with roots near 1e2: the leading coefficient is 1e-80 of the largest
    den = np.poly(-np.linspace(50.0, 150.0, 40))
    num = np.array([1e-3, 1.0])
    r = as_rational((num, den / den[-1]))
    assert r.order == 40 and r.relative_degree == 39
    # only exact zeros are removed
    assert as_rational(([0.0, 0.0, 1.0], [0.0, 1.0, 2.0])).order == 1


def test_state_space_degrees_are_structural():
    from synth.lti import as_rational
    sys_ = control.ss(control.tf([1.0, 3.0], [1.0, 2e3, 1e6, 0.5]))
    r = as_rational(sys_)
    assert r.relative_degree == 2 and r.is_proper
    assert as_rational(control.ss(control.tf([2.0, 1.0], [1.0, 1.0]))).relative_degree == 0


def test_complex_coefficients_refused_unless_exactly_real():
    from synth.lti import as_rational, zpk
    with pytest.raises(InvalidSystemError, match="complex"):
        as_rational((np.array([1.0 + 1e-9j]), np.array([1.0, 1.0])))
    with pytest.raises(InvalidSystemError, match="complex"):
        delay_margin((np.array([1.0]), np.array([1.0, 1.0 + 2j])))
    r = as_rational((np.array([2.0 + 0j]), np.array([1.0 + 0j, 1.0 + 0j])))
    assert r.num.dtype == float and r.num[0] == 2.0
    with pytest.raises(InvalidSystemError, match="NaN"):
        as_rational(([1.0], [1.0, float("inf")]))
    with pytest.raises(InvalidSystemError, match="conjugate"):
        zpk([], [-1.0 + 1.0j], 1.0)
    with pytest.raises(InvalidSystemError):
        zpk([], [-1.0, float("nan")], 1.0)


def test_horizon_keyword_and_bounded_work(monkeypatch):
    import synth.analysis as analysis

    L = series(plant(), c3())
    assert stability_intervals(L, horizon=0.2).horizon == 0.2
    monkeypatch.setattr(analysis, "MAX_CROSSING_EVENTS", 500)
    with pytest.raises(InvalidSystemError, match="500 crossing events") as exc:
        stability_intervals(L, 1e8)
    # the message names a horizon that fits the budget
    suggested = float(str(exc.value).rsplit("at most ", 1)[1].split(" s")[0])
    assert stability_intervals(L, 0.999 * suggested).horizon == pytest.approx(0.999 * suggested)


# --------------------------------------------------------------------------- margins, loop norms

MARGIN_LOOPS = {
    "c3": lambda: series(plant(), c3()),
    "co1": lambda: series(plant(), co1()),
    "third_order": lambda: ([4.0], [1.0, 3.0, 3.0, 1.0]),
    "lead": lambda: ([20.0, 10.0], np.polymul([1.0, 0.5], np.polymul([1.0, 5.0], [1.0, 20.0]))),
}


@pytest.mark.parametrize("name", sorted(MARGIN_LOOPS))
def test_margins_against_python_control(name):
    from synth.analysis import margins
    from synth.lti import as_rational

    L = MARGIN_LOOPS[name]()
    r = as_rational(L)
    gm, pm, sm, wpc, wgc, _ = control.stability_margins(control.tf(r.num, r.den), returnall=True)
    m = margins(L)
    np.testing.assert_allclose(m.gain_crossover_frequencies, np.sort(wgc), rtol=1e-8)
    np.testing.assert_allclose(m.phase_margins_deg, np.asarray(pm)[np.argsort(wgc)], rtol=1e-8, atol=1e-8)
    order = np.argsort(wpc)
    np.testing.assert_allclose(m.phase_crossover_frequencies, np.asarray(wpc)[order], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(m.gain_margins, np.asarray(gm)[order], rtol=1e-8)
    np.testing.assert_allclose(m.gain_margins_db, 20 * np.log10(np.asarray(gm)[order]), rtol=1e-8, atol=1e-9)
    if m.stable:
        assert m.stability_margin == pytest.approx(float(np.min(sm)), rel=1e-6)
    assert m.delay_margin == delay_margin(L).margin


def test_margins_with_delay_against_frequency_data():
    import scipy.optimize as sopt
    from synth.analysis import margins

    num, den = [4.0], [1.0, 3.0, 3.0, 1.0]
    theta = 0.3
    m = margins((num, den), delay=theta)

    def resp(w):
        return np.polyval(num, 1j * w) / np.polyval(den, 1j * w) * np.exp(-1j * w * theta)
    # second method: sign changes of Im and |L| - 1 on a dense linear grid, brentq on the exact response
    w = np.linspace(1e-6, 20.0, 200001)
    im = resp(w).imag
    wpc = [sopt.brentq(lambda x: resp(x).imag, w[i], w[i + 1], xtol=1e-14)
           for i in np.flatnonzero(np.sign(im[:-1]) != np.sign(im[1:]))]
    wpc = [x for x in wpc if resp(x).real < 0 and abs(resp(x)) >= 1e-3]
    mag = np.abs(resp(w)) - 1.0
    wgc = [sopt.brentq(lambda x: abs(resp(x)) - 1.0, w[i], w[i + 1], xtol=1e-14)
           for i in np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))]
    assert len(m.gain_crossover_frequencies) == len(wgc) == 1
    assert m.gain_crossover_frequencies[0] == pytest.approx(wgc[0], rel=1e-10)
    pm = np.remainder(np.angle(resp(wgc[0]), deg=True), 360.0) - 180.0
    assert m.phase_margins_deg[0] == pytest.approx(pm, abs=1e-8)
    np.testing.assert_allclose(m.phase_crossover_frequencies, wpc, rtol=1e-10)
    np.testing.assert_allclose(m.gain_margins, [1.0 / abs(resp(x)) for x in wpc], rtol=1e-9)
    # the delay margin left: from the exact analysis with the delay added
    assert m.delay_margin == pytest.approx(delay_margin((num, den)).margin - theta, rel=1e-12)


def _grid_peak(f, lo, hi):
    """Dense log grid plus bounded refinement at the best point: an independent peak search."""
    import scipy.optimize as sopt

    w = np.logspace(math.log10(lo), math.log10(hi), 200001)
    v = f(w)
    i = int(np.argmax(v))
    res = sopt.minimize_scalar(lambda x: -f(np.array([x]))[0], bounds=(w[max(i - 1, 0)], w[min(i + 1, len(w) - 1)]),
                               method="bounded", options={"xatol": 1e-14 * w[i]})
    return max(float(v[i]), float(-res.fun))


@pytest.mark.parametrize("which", ["c3", "co1"])
def test_loop_norms_against_python_control_and_grid(which):
    from synth.analysis import loop_norms
    from synth.lti import as_rational

    P = as_rational(plant())
    C = as_rational(c3() if which == "c3" else co1())
    n = loop_norms(P, C)
    Pt, Ct = control.tf(P.num, P.den), control.tf(C.num, C.den)
    S = control.feedback(1, Pt * Ct)
    T = control.feedback(Pt * Ct, 1)
    KS = control.feedback(Ct, Pt)
    assert n.stable
    assert n.sensitivity == pytest.approx(control.norm(S, "inf", tol=1e-12), rel=1e-8)
    assert n.complementary_sensitivity == pytest.approx(control.norm(T, "inf", tol=1e-12), rel=1e-8)

    def mag(sys):
        return lambda w: np.abs(sys(1j * w))
    for value, sys_ in ((n.sensitivity, S), (n.complementary_sensitivity, T), (n.control_sensitivity, KS),
                        (n.controller, Ct)):
        grid = _grid_peak(mag(sys_), 1e-3, 1e7)
        assert value >= grid * (1 - 1e-9)
        assert value == pytest.approx(max(grid, abs(sys_(1j * 1e9))), rel=1e-6)
    assert n.controller_high_frequency_gain == pytest.approx(abs(C.num[0] / C.den[0]) if len(C.num) == len(C.den) else 0.0)
    assert n.controller_pole_magnitude == pytest.approx(float(np.max(np.abs(np.roots(C.den)))), rel=1e-9)


def test_loop_norms_of_an_unstable_loop_are_infinite():
    from synth.analysis import loop_norms

    n = loop_norms(([1.0], [1.0, -1.0]), ([0.5], [1.0]))
    assert not n.stable and math.isinf(n.sensitivity) and math.isinf(n.control_sensitivity)
    assert n.controller == 0.5 and n.controller_pole_magnitude == 0.0


@pytest.mark.parametrize("a", [0.5, 3.0])
def test_closed_loop_poles_on_the_axis_are_not_stable_in_either_form(a):
    # L = 2 a^2 / (s^2 - a^2): L(jw) runs along the negative real axis and passes through -1 at
    # w = a, so the closed loop s^2 + a^2 has its poles on the imaginary axis (marginal, not stable)
    from synth.lti import zpk

    num, den = np.array([2 * a * a]), np.array([1.0, 0.0, -a * a])
    cl = np.roots(np.polyadd(den, num))
    np.testing.assert_allclose(np.abs(cl.imag), [a, a], rtol=1e-12)
    assert np.all(np.abs(cl.real) <= 1e-12 * a)
    for L in ((num, den), zpk([], [a, -a], 2 * a * a)):
        r = delay_margin(L)
        assert not r.stable_at_zero and r.margin == 0.0


# An order-5 design for z = 1.281 at ||S|| <= 13 whose |L(jw)| stays within 1e-8 of 1 over
# 9.74..9.77 rad/s: a nearly double pair of crossovers there whose Hamiltonian eigenvalues leave
# the imaginary axis by ~1e-6 relative (they were missed in some time units: margin 0.2059 s
# instead of 0.1864 s).
_FLAT_C_NUM = [234932508827.3106, 5.6694021180134984e+16, 4.014111253590642e+21, 6.398302292302177e+22,
               3.2582434663661396e+23, 6.203059237740449e+23]
_FLAT_C_DEN = [1.0, 1119811.7089396238, 436624251309.36426, 7.1042739832091624e+16, 4.06711726632995e+21,
               5.905329775392758e+21]


@pytest.mark.parametrize("alpha", [0.1, 1.0, 3.0, 10.0, 30.0, 100.0])
def test_nearly_double_crossovers_found_in_every_time_unit(alpha):
    from synth.design.scaling import loop_of, structural_rational, time_scaled
    from synth.plants import paper_plant

    P = paper_plant(1.281)
    num = np.polymul(P.num[0][0], _FLAT_C_NUM)
    den = np.polymul(P.den[0][0], _FLAT_C_DEN)
    # independent: sign changes of |L| - 1 on a fine linear grid (the pair is 0.0056 rad/s apart)
    w = np.linspace(9.70, 9.80, 20001)
    g = np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w)) - 1.0
    pair = w[np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:]))]
    assert len(pair) == 2 and pair[1] - pair[0] > 5e-3
    # the loop in the time unit 1/alpha: L(alpha s), margins in that unit
    Ls = loop_of(time_scaled(structural_rational(P.num[0][0], P.den[0][0]), alpha),
                 time_scaled(structural_rational(_FLAT_C_NUM, _FLAT_C_DEN), alpha))
    dm = delay_margin(Ls)
    freqs = sorted(c.frequency * alpha for c in dm.crossings)
    assert len(freqs) == 4
    assert freqs[2] == pytest.approx(pair[0], abs=1e-5) and freqs[3] == pytest.approx(pair[1], abs=1e-5)
    # the destabilizing one of the pair (|L| decreasing through 1) sets the margin: (phase + pi) / w
    i_down = np.flatnonzero((g[:-1] > 0) & (g[1:] <= 0))
    assert len(i_down) == 1
    w_down = w[i_down[0]]
    Lw = np.polyval(num, 1j * w_down) / np.polyval(den, 1j * w_down)
    h_pair = (np.angle(Lw) + math.pi) % (2 * math.pi) / w_down
    assert dm.margin / alpha == pytest.approx(h_pair, rel=1e-4)
    assert dm.margin / alpha == pytest.approx(0.186355, abs=2e-6)
    iv = stability_intervals(Ls, 0.25 * alpha).intervals
    assert iv[0].upper == pytest.approx(dm.margin, rel=1e-9) and len(iv) == 2


def _exact_gain2_minus_1(num_factors, den_factors, w: float) -> float:
    """``|L(jw)|^2 - 1`` in rational arithmetic (the coefficients taken as exact)."""
    from fractions import Fraction

    W = Fraction(w)

    def at(c):
        re, im = Fraction(0), Fraction(0)
        for a in c:
            re, im = -im * W + Fraction(float(a)), re * W
        return re * re + im * im

    n = d = Fraction(1)
    for c in num_factors:
        n *= at(c)
    for c in den_factors:
        d *= at(c)
    return float(n / d - 1)


# order-6 design, z = 1.281 unbounded: |L| stays 3e-9 above 1 near 1.315 rad/s (no crossover)
_TOUCH_C_NUM = [80955364935.36096, 135630658940943.66, 4.5400272787206386e+21, 6.86370936219168e+22,
                3.3115419947883863e+23, 5.134405891943987e+23, 3.3752899333147696e+22]
_TOUCH_C_DEN = [1.0, 383081.2873168124, 154519753053.0329, 2.582791873000767e+16, 4.5456656279798263e+21,
                5.127116616379728e+21, 1.208901511550059e+21]
# order-5 design, z = 1.7321 unbounded: a real crossover pair 3.5601 / 3.5691 rad/s where |L| dips
# 1e-11 below 1
_DIP_C_NUM = [-1570269283.3730536, -3070636264438322.5, 4.696686846627886e+16, 1.2000109323881114e+18,
              6.292291197957469e+18, 9.42029695417482e+18]
_DIP_C_DEN = [1.0, 584254.0142047798, 96016245069.75003, 3073441953486404.0, 1.0108630641923514e+17,
              1.5132561129808736e+17]


def test_a_touch_of_the_unit_circle_is_no_crossover():
    from synth.plants import paper_plant

    P = paper_plant(1.281)
    pn, pd = P.num[0][0], P.den[0][0]
    # independent: in exact arithmetic |L| > 1 over the whole band of the near-touch
    for w in np.linspace(1.3149, 1.3153, 9):
        assert _exact_gain2_minus_1([pn, _TOUCH_C_NUM], [pd, _TOUCH_C_DEN], w) > 5e-9
    L = (np.polymul(pn, _TOUCH_C_NUM), np.polymul(pd, _TOUCH_C_DEN))
    dm = delay_margin(L)
    assert not any(1.30 < c.frequency < 1.33 for c in dm.crossings)
    iv = stability_intervals(L, 0.3).intervals
    assert len(iv) == 1 and iv[0].upper == pytest.approx(dm.margin, rel=1e-12)
    assert dm.margin == pytest.approx(0.2144922, abs=1e-6)


def test_a_dip_below_the_unit_circle_is_a_crossover_pair():
    from synth.plants import paper_plant

    P = paper_plant(1.7321)
    pn, pd = P.num[0][0], P.den[0][0]
    L = (np.polymul(pn, _DIP_C_NUM), np.polymul(pd, _DIP_C_DEN))
    dm = delay_margin(L)
    pair = sorted((c for c in dm.crossings if 3.5 < c.frequency < 3.6), key=lambda c: c.frequency)
    assert len(pair) == 2
    a, b = pair[0].frequency, pair[1].frequency
    # independent: exact arithmetic shows |L| < 1 between them and > 1 just outside
    assert _exact_gain2_minus_1([pn, _DIP_C_NUM], [pd, _DIP_C_DEN], 0.5 * (a + b)) < -1e-12
    assert _exact_gain2_minus_1([pn, _DIP_C_NUM], [pd, _DIP_C_DEN], a * (1 - 1e-6)) > 1e-12
    assert _exact_gain2_minus_1([pn, _DIP_C_NUM], [pd, _DIP_C_DEN], b * (1 + 1e-6)) > 1e-12
    # the pair's destabilizing crossing (|L| falling through 1 at a) sets the margin
    assert pair[0].direction == 1 and dm.margin == pytest.approx(pair[0].delay, rel=1e-12)
    assert dm.margin == pytest.approx(0.169388, abs=2e-6)
    iv = stability_intervals(L, 0.25).intervals
    assert len(iv) == 2 and iv[0].upper == pytest.approx(dm.margin, rel=1e-12)


def test_nearly_double_pair_with_one_partner_missed_by_the_eigenvalues():
    """A design (z = 1.7321, order 2) whose |L| dips ~4e-9 below 1 between 2.265 and 2.267 rad/s.

    The Hamiltonian eigenvalues gave only the upper crossing of the pair, so the count of
    unstable roots went negative at its delay (a SolverError) and, before that fix, the margin
    was read from the other crossovers (0.1641 s).  Exact rational arithmetic shows the dip,
    the grid's parity check finds the partner, and the margin is the pair's first crossing.
    """
    from fractions import Fraction

    from synth.analysis import delay_margin, stability_intervals
    from synth.lti import Rational, as_rational
    from synth.loop import as_loop
    from synth.plants import paper_plant

    P = as_rational(paper_plant(1.7321))
    num = np.polymul(P.num, [2943716.960097849, 17142652.254485026, 29509491.6214739])
    den = np.polymul(P.den, [1.0, 275401.16655818594, 474036.94952697546])

    def excess(w: Fraction) -> Fraction:  # |L(jw)|^2 - 1, exactly
        def absq(c):
            re = im = Fraction(0)
            for a in c:
                re, im = -im * w + Fraction(float(a)), re * w
            return re * re + im * im
        return absq(num) / absq(den) - 1

    assert excess(Fraction(2266)/1000) < 0 < excess(Fraction(2263, 1000)) and excess(Fraction(2268, 1000)) > 0
    ws = as_loop(Rational(num, den)).level_crossings(1.0)
    pair = ws[(ws > 2.26) & (ws < 2.27)]
    assert len(pair) == 2 and excess(Fraction(float(pair[0])) * Fraction(999999, 1000000)) > 0
    L = np.polyval(num, 1j * pair[0]) / np.polyval(den, 1j * pair[0])
    first = np.mod(np.angle(L) + np.pi, 2 * np.pi) / pair[0]
    dm = delay_margin(Rational(num, den)).margin
    assert dm == pytest.approx(first, rel=1e-9) and dm == pytest.approx(0.13003, abs=1e-5)
    assert stability_intervals(Rational(num, den), horizon=0.5).intervals[0].upper == pytest.approx(dm, rel=1e-12)


@pytest.mark.parametrize("alpha, gain", [(100.0, 1.0), (0.01, 1.0), (1.0, 1e6), (0.01, 1e6)])
def test_nearly_double_pair_margin_is_the_same_in_other_time_units_and_gains(alpha, gain):
    """The loop above with time scaled by ``alpha`` and num, den both times ``gain``: same margin."""
    from synth.analysis import delay_margin
    from synth.lti import as_rational
    from synth.plants import paper_plant

    P = as_rational(paper_plant(1.7321))
    num = np.polymul(P.num, [2943716.960097849, 17142652.254485026, 29509491.6214739])
    den = np.polymul(P.den, [1.0, 275401.16655818594, 474036.94952697546])
    n, m = len(den) - 1, len(num) - 1
    nd = [c * alpha ** (n - k) * gain for k, c in enumerate(den)]
    nn = [c * alpha ** (m - k) * gain for k, c in enumerate(num)]
    # L_alpha(s) = L(alpha s): crossovers divided by alpha, delays multiplied by it
    assert delay_margin((nn, nd)).margin / alpha == pytest.approx(0.1300281, rel=2e-4)


def test_closed_loop_magnitudes_take_their_limits_at_a_pole_of_the_loop():
    """At a pole of L on the axis the magnitudes are the limits (S = 0, T = 1, KS = 1/|P|), not NaN."""
    from synth.analysis import _closed_loop_magnitudes
    from synth.lti import as_rational
    from synth.loop import series_loop

    P, C = as_rational(([1.0], [1.0, 1.0])), as_rational(([2.0, 1.0], [1.0, 0.0]))   # C = (2s + 1)/s
    S, T, KS = _closed_loop_magnitudes(series_loop(P, C), P, C)
    w = np.array([0.0, 1e-9, 1.0])
    L = 1.0 / (1j * w[1:] + 1.0) * (2j * w[1:] + 1.0) / (1j * w[1:])
    np.testing.assert_allclose(S(w), np.r_[0.0, np.abs(1 / (1 + L))], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(T(w), np.r_[1.0, np.abs(L / (1 + L))], rtol=1e-12)
    Cw = (2j * w[1:] + 1.0) / (1j * w[1:])
    np.testing.assert_allclose(KS(w), np.r_[1.0, np.abs(Cw / (1 + L))], rtol=1e-9)   # 1/|P(0)| = 1
    assert np.all(np.isfinite(S(w))) and np.all(np.isfinite(KS(w)))
