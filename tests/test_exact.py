"""Exact decisions of ``|L(jw)|`` against a level (``synth.core.exact``) and the analysis that uses them.

Independent references: closed forms (``|L|^2 = k^2 / (w^2 + 1)``, a loop built so
that ``|den|^2 - |num|^2 = (w^2 - 4)^2`` exactly), python-control's ``ss2tf``,
float evaluation away from the level, the Hamiltonian crossover finder on
random loops, and the invariance of the answer under time scaling (the float
reading of a touch to 1e-15 used to change with the time unit).
"""

from __future__ import annotations

import math
from fractions import Fraction

import control
import numpy as np
import pytest

from synth.analysis import delay_margin, stability_intervals
from synth.core.exact import LevelExcess, magnitude_squared
from synth.design.scaling import time_scaled
from synth.lti import as_rational, series, zpk
from synth.loop import as_loop, series_loop


def _value(poly, w):
    x = Fraction(w) ** 2
    return float(sum(c * x ** k for k, c in enumerate(poly)))


def test_first_order_crossing_closed_form():
    for k in (1.5, 3.0, 40.0):
        E = LevelExcess([("coefficients", [k], [1.0, 1.0])], 1.0)
        wc = math.sqrt(k * k - 1)
        assert E.roots_between(0.0, math.inf) == 1
        assert E.roots_between(0.0, wc * (1 - 1e-12)) == 0
        assert E.roots_between(0.0, wc * (1 + 1e-12)) == 1
        assert E.sign(wc * (1 - 1e-12)) == 1 and E.sign(wc * (1 + 1e-12)) == -1
        roots, signs = E.level_points(0.0, 10 * k)
        assert len(roots) == 1 and roots[0] == pytest.approx(wc, rel=1e-15) and signs == [1, -1]
    assert LevelExcess([("coefficients", [0.9], [1.0, 1.0])], 1.0).roots_between(0.0, math.inf) == 0


@pytest.mark.parametrize("seed", range(6))
def test_magnitudes_of_every_factor_form_against_floats(seed):
    rng = np.random.default_rng(seed)
    num, den = rng.normal(size=3), np.r_[1.0, rng.normal(size=4)]
    sys = control.ss(control.tf(num, den))
    z = np.array([-1 + 2j, -1 - 2j, 0.5])
    p = np.array([-0.5, 1.0, -3 + 1j, -3 - 1j])
    for factors, L in (([("coefficients", num, den)], lambda s: np.polyval(num, s) / np.polyval(den, s)),
                       ([("ss", sys.A, sys.B, sys.C, sys.D)], lambda s: np.polyval(num, s) / np.polyval(den, s)),
                       ([("zpk", z, p, 2.5)], lambda s: 2.5 * np.prod(s - z) / np.prod(s - p)),
                       ([("coefficients", num, den), ("zpk", z, p, 2.5)],
                        lambda s: np.polyval(num, s) / np.polyval(den, s) * 2.5 * np.prod(s - z) / np.prod(s - p))):
        N, D = magnitude_squared(factors)
        for w in rng.uniform(0.05, 20.0, 5):
            assert _value(N, w) / _value(D, w) == pytest.approx(abs(L(1j * w)) ** 2, rel=1e-10)


@pytest.mark.parametrize("seed", range(10))
def test_crossing_count_against_the_hamiltonian_finder(seed):
    """Random loops of orders 1-8: the exact count of crossovers equals the crossovers found in floats."""
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(1, 9))
    p = -np.abs(rng.normal(size=n)) * 10.0 ** rng.uniform(-1, 1, n)
    m = int(rng.integers(0, n))
    z = rng.normal(size=m) * 10.0 ** rng.uniform(-1, 1, m)
    k = float(np.prod(np.abs(p)) / max(np.prod(np.abs(z)), 1e-300) * 10.0 ** rng.uniform(0.2, 1.5))
    L = as_loop(zpk(z, p, k))
    found = L.level_crossings()
    E = L.level_excess()
    assert E.roots_between(0.0, math.inf) == len(found)
    roots, signs = E.level_points(0.0, E.root_bound())
    np.testing.assert_allclose(roots, found, rtol=1e-12)
    assert all(a == -b for a, b in zip(signs[:-1], signs[1:]))  # simple crossings alternate


# L0 = (0.5 s + 3) / (s^2 + 1.5 s + 5): |den(jw)|^2 - |num(jw)|^2 = (w^2 - 4)^2, so |L0| touches 1 at
# w = 2 exactly; all-pass factors (s - a)/(s + a) leave |L| alone but make the float reading noisy
N0, D0 = np.array([0.5, 3.0]), np.array([1.0, 1.5, 5.0])
ALL_PASS = [([1.0, -a], [1.0, a]) for a in (0.3, 1.7, 7.0, 40.0, 0.05, 2.1, 0.9)]


def test_touch_family_is_an_exact_touch():
    E = LevelExcess([("coefficients", N0, D0)], 1.0)
    assert E.poly == [Fraction(-16), Fraction(8), Fraction(-1)]       # -(x - 4)^2
    assert E.roots_between(0.0, math.inf) == 1 and E.sign(2.0) == 0 and E.sign(1.9) == -1 == E.sign(2.1)


def _touch_loop(k: float, alpha: float):
    factors = [time_scaled(as_rational(f), 1.0 / alpha) for f in [(N0, D0)] + ALL_PASS]
    return series_loop(*factors, ([k], [1.0]))


@pytest.mark.parametrize("e", [50, 48, 44])
def test_touch_decided_the_same_at_every_time_unit(e):
    """``|L|`` below 1 by 2^-e everywhere: no crossing; above by 2^-e near w = 2: a real pair.

    The float readings of these loops disagreed between time units (a finite margin
    for the one below at one unit, an infinite one for the one above at another)."""
    w = 2.0
    Lw = np.polyval(N0, 1j * w) / np.polyval(D0, 1j * w) * np.prod([(1j * w + b[1]) / (1j * w + a[1])
                                                                    for b, a in ALL_PASS])
    h_touch = float(np.mod(np.angle(Lw) + np.pi, 2 * np.pi) / w)   # the delay that puts L(2j) on -1
    for alpha in (1.0, 3.0, 100.0, 0.01):
        below = delay_margin(_touch_loop(1 - 2.0 ** -e, alpha))
        above = delay_margin(_touch_loop(1 + 2.0 ** -e, alpha))
        assert below.stable_at_zero and below.margin == math.inf
        assert above.stable_at_zero
        # the pair sits within sqrt(2^-e) of w = 2, so the margin is the touch's delay to ~1e-6
        assert above.margin * alpha == pytest.approx(h_touch, rel=2e-6)
        assert above.critical_frequency / alpha == pytest.approx(2.0, rel=1e-6)


def test_stability_intervals_use_the_same_decision():
    L = _touch_loop(1 + 2.0 ** -48, 1.0)
    ivs = stability_intervals(L, 10.0)
    assert ivs.intervals[0].upper == pytest.approx(delay_margin(L).margin, rel=1e-12)
    assert math.isinf(delay_margin(_touch_loop(1 - 2.0 ** -48, 1.0)).margin)
    assert stability_intervals(_touch_loop(1 - 2.0 ** -48, 1.0), 10.0).is_stable(9.9)


def test_series_keeps_its_factors_for_the_exact_decision():
    """``series`` returns a python-control object; the loop built from it still reads the factors."""
    G = series((N0, D0), *ALL_PASS, ([1 - 2.0 ** -48], [1.0]))
    r = as_rational(G)
    assert len(r.factors) == 2 + len(ALL_PASS)
    assert math.isinf(delay_margin(G).margin)
    # a gain applied by Rational.scaled is one more exact factor
    assert len(as_rational((N0, D0)).scaled(0.3).factors) == 2


def test_state_space_factors_are_read_exactly():
    """A state-space plant keeps its matrices as the exact data (two characteristic polynomials by Berkowitz, in integers)."""
    P = control.ss(control.tf(N0, D0))
    below = series(P, *ALL_PASS, ([1 - 2.0 ** -48], [1.0]))
    above = series(P, *ALL_PASS, ([1 + 2.0 ** -48], [1.0]))
    assert math.isinf(delay_margin(below).margin)
    ref = delay_margin(_touch_loop(1 + 2.0 ** -48, 1.0)).margin
    assert delay_margin(above).margin == pytest.approx(ref, rel=1e-6)


def test_crossovers_that_do_not_add_up_are_all_taken_exactly():
    """When the exact count on the whole axis disagrees with the float crossovers, all are exact.

    ``(2.25 s + 2.5) / (s^3 + 1.5 s^2 + 5.25 s + 1.5)`` has ``|den|^2 - |num|^2 =
    (x - 4)^2 (x - 1/4)`` (``x = w^2``): a crossover at 0.5 rad/s and a touch at 2 rad/s,
    which a gain ``1 + 2^-48`` turns into a pair.  The float finder is made to lose the
    crossover at 0.5 rad/s: the exact count (3) disagrees with what is left, and every
    crossover is taken exactly."""
    N, D = np.array([2.25, 2.5]), np.array([1.0, 1.5, 5.25, 1.5])
    assert LevelExcess([("coefficients", N, D)], 1.0).poly == [Fraction(4), Fraction(-18), Fraction(33, 4),
                                                               Fraction(-1)]
    L = series_loop((N, D), ([1 + 2.0 ** -48], [1.0]))
    true = L.level_crossings()
    assert len(true) == 3 and true[0] == pytest.approx(0.5, rel=1e-12)
    reference = delay_margin(L)
    assert reference.stable_at_zero
    lossy = as_loop(L.rational)
    lossy._cache[("level_crossings", 1.0)] = true[1:]
    crossings = delay_margin(lossy).crossings
    assert [c.direction for c in crossings] == [c.direction for c in reference.crossings] == [1, -1, 1]
    np.testing.assert_allclose([c.frequency for c in crossings], true, rtol=1e-6)
    assert delay_margin(lossy).margin == pytest.approx(reference.margin, rel=1e-9)


@pytest.mark.parametrize("n", [1, 3, 6, 12])
def test_state_space_transfer_function_is_exact(n):
    """The companion realization of a polynomial pair with dyadic coefficients (exact in floats):
    the exact transfer function of its matrices is that pair, coefficient for coefficient."""
    from synth.core.exact import _ss_coefficients
    from synth.core.realization import companion

    rng = np.random.default_rng(n)
    den = np.r_[1.0, rng.integers(-64, 64, n) / 8.0]
    num = rng.integers(-64, 64, n + 1) / 16.0
    A, B, C, d = companion(num, den)
    N, D = _ss_coefficients(A, B, C, np.array([[d]]))
    assert D == [Fraction(x) for x in den[::-1]]
    assert _trimmed(N) == _trimmed([Fraction(x) for x in num[::-1]])


def _trimmed(p):
    p = list(p)
    while len(p) > 1 and p[-1] == 0:
        p.pop()
    return p


def _all_pass_touch(n_all_pass: int, k: float, alpha: float):
    rng = np.random.default_rng(n_all_pass)
    aps = [([1.0, -a], [1.0, a]) for a in 10 ** rng.uniform(-1.5, 1.5, n_all_pass)]
    factors = [time_scaled(as_rational(f), 1.0 / alpha) for f in [(N0, D0)] + aps]
    return series_loop(*factors, ([k], [1.0]))


def test_touch_decided_exactly_at_order_22():
    """Twenty all-pass factors (order 22): the same decision at every time unit.  (Analysed through the
    expanded product's roots, at unit 0.01 the float crossovers sat 2e-4 from the pair and log|L| read
    -1.3e-7 between them: within NEAR_LEVEL, so decided exactly; the factors' own roots read it right.)"""
    ref = None
    for alpha in (1.0, 3.0, 100.0, 0.01):
        below = delay_margin(_all_pass_touch(20, 1 - 2.0 ** -48, alpha))
        above = delay_margin(_all_pass_touch(20, 1 + 2.0 ** -48, alpha))
        assert below.margin == math.inf
        assert above.critical_frequency / alpha == pytest.approx(2.0, rel=1e-7)
        # the time scaling rounds the data (the exact pair moves by ~3e-10 relative at unit 0.01), and the
        # chain's group delay (hundreds of seconds) turns that into ~3e-6 of the margin
        ref = ref if ref is not None else above.margin * alpha
        assert above.margin * alpha == pytest.approx(ref, rel=1e-5)


def _exact_magnitude(factors, w: float) -> float:
    """|L(jw)| from the factors' data in exact rational arithmetic (rounded once at the end)."""
    N, D = magnitude_squared(factors)
    x = Fraction(w) ** 2
    value = lambda p: sum(c * x ** k for k, c in enumerate(p))
    return math.sqrt(value(N) / value(D))


@pytest.mark.parametrize("alpha", [1.0, 0.01])
def test_product_of_coefficient_factors_read_from_its_factors(alpha):
    """A product of 21 coefficient factors (order 22) is evaluated from every factor's own roots:
    |L(jw)| to 1e-12 of the exact value from the same data (the expanded product's roots were
    1e-7 off at unit 0.01), and its crossovers are those of the exact polynomial."""
    L = _all_pass_touch(20, 1 + 2.0 ** -20, alpha)
    factors = L.rational.exact_factors()
    for w in np.geomspace(0.05, 50.0, 23) * alpha:
        assert abs(L.freqresp(np.array([w]))[0]) == pytest.approx(_exact_magnitude(factors, w), rel=1e-12)
    roots, _ = L.level_excess().level_points(1.0 * alpha, 4.0 * alpha)
    np.testing.assert_allclose(L.level_crossings(), roots, rtol=1e-9)


def test_order_47_product_keeps_the_pair_at_every_time_unit():
    """Forty-five all-pass factors over three decades (order 47), gain 1 + 2^-48: the pair near
    2 rad/s is found at every time unit, the margin the same to the rounding of the scaled data, and
    no crossing with gain 1 - 2^-48.  The companion realization of the expanded product lost the pair
    (its Hamiltonian eigenvalues left the axis by up to 14 %: infinite margins at units 3 and 100,
    "unstable" at 0.01); the cascade of the factors' own roots does not."""
    ref = None
    for alpha in (1.0, 3.0, 100.0, 0.01):
        above = delay_margin(_all_pass_touch(45, 1 + 2.0 ** -48, alpha))
        below = delay_margin(_all_pass_touch(45, 1 - 2.0 ** -48, alpha))
        assert below.stable_at_zero and below.margin == math.inf
        assert above.critical_frequency / alpha == pytest.approx(2.0, rel=1e-7)
        ref = ref if ref is not None else above.margin * alpha
        assert above.margin * alpha == pytest.approx(ref, rel=1e-7)


def test_exact_isolation_at_order_47_where_floats_lose_the_pair():
    """Forty-five all-pass factors over three decades (order 47): the exact isolation finds the pair,
    and nothing below 1, at every time unit (where the float finder on the expanded polynomial,
    handed over as one coefficient pair without factors, loses it in some units: the known limit)."""
    for alpha in (1.0, 3.0, 100.0, 0.01):
        above = _all_pass_touch(45, 1 + 2.0 ** -48, alpha).level_excess()
        below = _all_pass_touch(45, 1 - 2.0 ** -48, alpha).level_excess()
        roots, signs = above.level_points(1.0 * alpha, 4.0 * alpha)
        np.testing.assert_allclose(np.array(roots) / alpha, [2.0, 2.0], rtol=1e-7)
        assert signs == [-1, 1, -1]
        assert below.level_points(1.0 * alpha, 4.0 * alpha) == ([], [-1])


@pytest.mark.parametrize("seed", range(8))
def test_descartes_bound_against_the_sturm_count(seed):
    """On random loops and intervals: Descartes' bound is at least the exact count, of the same parity,
    and exact when 0 or 1."""
    rng = np.random.default_rng(500 + seed)
    n = int(rng.integers(2, 9))
    p = -np.abs(rng.normal(size=n)) * 10.0 ** rng.uniform(-1, 1, n)
    z = rng.normal(size=n - 1) * 10.0 ** rng.uniform(-1, 1, n - 1)
    k = float(np.prod(np.abs(p)) / np.prod(np.abs(z)) * 10.0 ** rng.uniform(0.0, 1.0))
    E = as_loop(zpk(z, p, k)).level_excess()
    for _ in range(20):
        a, b = np.sort(10.0 ** rng.uniform(-2, 2, 2))
        exact = E.roots_between(a, b) - (1 if E.sign(b) == 0 else 0)
        bound = E.descartes_bound(a, b)
        assert bound >= exact and (bound - exact) % 2 == 0
        if bound <= 1:
            assert bound == exact


@pytest.mark.parametrize("seed", range(6))
def test_routh_count_against_the_roots(seed):
    """The exact Routh count of right-half-plane roots equals the count of computed roots on random
    real polynomials (real roots and complex pairs over two decades, any sign of the leading
    coefficient), skipping those with a root near the imaginary axis."""
    from synth.core.exact import right_half_plane_roots

    rng = np.random.default_rng(900 + seed)
    checked = 0
    for _ in range(150):
        roots = list(rng.normal(size=int(rng.integers(1, 9))) * 10.0 ** rng.uniform(-1, 1))
        for _ in range(int(rng.integers(0, 4))):
            q = complex(rng.normal(), rng.normal()) * 10.0 ** rng.uniform(-1, 1)
            roots += [q, q.conjugate()]
        p = np.real(np.poly(roots)) * rng.uniform(-3, 3)
        computed = np.roots(p)
        if np.min(np.abs(computed.real) / np.abs(computed)) < 1e-6:
            continue
        assert right_half_plane_roots([Fraction(float(c)) for c in p[::-1]]) == int(np.sum(computed.real > 0))
        checked += 1
    assert checked > 100


def test_routh_count_refuses_roots_on_or_mirrored_about_the_axis():
    """``s^2 + 1`` (on the axis), ``s (s + 1)`` (at 0), ``s^2 - 1`` (mirrored): the array is singular, so
    no count; ``s - 1`` and ``(s + 1)(s + 2)`` are counted."""
    from synth.core.exact import right_half_plane_roots

    count = lambda low: right_half_plane_roots([Fraction(c) for c in low])
    assert [count(p) for p in ([1, 0, 1], [0, 1, 1], [-1, 0, 1])] == [None, None, None]
    assert [count(p) for p in ([-1, 1], [2, 3, 1], [-2, -3, -1])] == [1, 0, 0]


# integer factors (highest power first) with their (right half-plane, imaginary axis) root counts;
# several place roots on the axis or mirror them about it, which makes the Routh array singular
SINGULAR_BLOCKS = [
    ([1, 1], (0, 0)), ([1, -2], (1, 0)), ([1, 0], (0, 1)), ([1, 0, 4], (0, 2)), ([1, 0, -9], (1, 0)),
    ([1, 2, 5], (0, 0)), ([1, -2, 5], (2, 0)), ([1, 0, 1], (0, 2)), ([2, 3], (0, 0)), ([1, -1], (1, 0)),
    ([1, 0, 6, 0, 25], (2, 0)),  # (s^2 - 2s + 5)(s^2 + 2s + 5): roots +-1 +-2j
]


@pytest.mark.parametrize("seed", range(4))
def test_root_counts_where_the_routh_array_is_singular(seed):
    """Products of 1 to 6 integer factors drawn with repetition (double axis pairs, a root at 0,
    mirrored real pairs and quadruples, times stable and unstable factors): the exact counts of
    right-half-plane and imaginary-axis roots, with multiplicity, are those the factors were drawn
    with; ``s^4 + s^3 + 2 s^2 + 2 s + 3`` (a zero in the first column with no root on the axis) has
    two right-half-plane roots."""
    from synth.core.exact import root_counts

    rng = np.random.default_rng(40 + seed)
    for _ in range(150):
        p, expected = np.array([1]), np.zeros(2, int)
        for i in rng.integers(0, len(SINGULAR_BLOCKS), int(rng.integers(1, 7))):
            factor, counts = SINGULAR_BLOCKS[i]
            p, expected = np.polymul(p, factor), expected + counts
        scale = int(rng.choice([-3, 1, 7]))
        assert root_counts([Fraction(int(c) * scale) for c in p[::-1]]) == tuple(expected)
    assert root_counts([Fraction(c) for c in (3, 2, 2, 1, 1)]) == (2, 0)


@pytest.mark.parametrize("seed", range(3))
def test_root_counts_agree_with_the_routh_count(seed):
    """On random real polynomials (roots over two decades) the general count equals the Routh
    array's wherever the array is regular, and finds no axis root."""
    from synth.core.exact import right_half_plane_roots, root_counts

    rng = np.random.default_rng(700 + seed)
    for _ in range(60):
        roots = list(rng.normal(size=int(rng.integers(1, 8))) * 10.0 ** rng.uniform(-1, 1))
        q = complex(rng.normal(), rng.normal())
        p = np.real(np.poly(roots + [q, q.conjugate()])) * rng.uniform(-3, 3)
        low = [Fraction(float(c)) for c in p[::-1]]
        assert root_counts(low) == (right_half_plane_roots(low), 0)


@pytest.mark.parametrize("k", [-7, 0, 7])
def test_zero_delay_count_with_repeated_axis_roots(k):
    """A loop closed to ``(s^2 + 1)^2 (s + 2)(s + 3)``, and one to ``(s^2 + 4)^3 (s + 1)``: every
    closed-loop root on the axis counts as unstable, with its multiplicity (4 and 6). The
    eigenvalues of the closed-loop matrix split a double pair by ~1e-8 to either side of the axis,
    so their tolerance counted half of them (2 and 4). Time in units of ``2^k`` (exact scalings)."""
    cases = [
        (np.polymul(np.polymul([1, 0, 1], [1, 0, 1]), np.polymul([1, 2], [1, 3])),
         np.polymul(np.polymul([1, -1], [1, 4]), np.polymul(np.polymul([1, 5], [1, 6]), [1, 2, 2])), 4),
        (np.polymul(np.polymul(np.polymul([1, 0, 4], [1, 0, 4]), [1, 0, 4]), [1, 1]),
         np.polymul(np.polymul([1, -1], [1, -2]), np.polymul(np.polymul([1, 5], [1, 6]), [1, 2, 2, 1])), 6),
    ]
    for char, den, unstable in cases:
        num = np.polysub(char, den)
        a = 2.0 ** k  # L(a s): coefficients of s^i times a^i, exact
        scale = lambda c: np.asarray(c, float) * a ** np.arange(len(c) - 1, -1, -1)
        L = as_loop((scale(num), scale(den)))
        assert L.unstable_count() == unstable
        assert not delay_margin(L).stable_at_zero


@pytest.mark.parametrize("zeta, unstable", [(1e-12, 0), (-1e-12, 2), (1e-6, 0), (-1e-6, 2)])
def test_zero_delay_stability_exact_where_floats_guess(zeta, unstable):
    """A loop closed to ``(s^2 + 2 zeta s + 1)(s + 1)^4`` (open loop ``num / (s + 2)^6``): with
    ``|zeta| = 1e-12`` the Nyquist curve passes within round-off of -1, and the eigenvalues of the
    closed-loop matrix cannot tell the pair's side of the axis (a 1e-10 tolerance called it
    unstable for either sign). The exact count gives the sign of ``zeta``, as the roots of the
    characteristic polynomial computed in exact arithmetic do (a Hurwitz pair iff ``zeta > 0``)."""
    char = np.polymul([1.0, 2 * zeta, 1.0], np.poly([-1.0] * 4))
    den = np.poly([-2.0] * 6)
    L = as_loop((np.polysub(char, den)[1:], den))
    assert L.unstable_count() == unstable
    assert delay_margin(L).stable_at_zero is (unstable == 0)


def test_hurwitz_decided_on_the_data_where_computed_roots_guess():
    """``(s^2 + 2e-16 s + 1)(s + c)``: a pair 1e-16 left of the axis, which ``np.roots`` puts on
    the wrong side for some ``c``; the exact test reads the data (a Hurwitz pair iff the
    quadratic's middle coefficient is positive, the product's coefficients exact here). With
    ``2e-18`` the rounded product *is* ``(s + 7)(s^2 + 1)`` (the coefficients are equal in
    floats), a pair on the axis: not Hurwitz. Time scaled by powers of two (exact in floats),
    the decisions stay the same: no magnitude threshold is involved."""
    from synth.core.exact import hurwitz_polynomial

    wrong = 0
    for c in (1.0, 3.0, 0.5, 7.0):
        d = np.polymul([1.0, 2e-16, 1.0], [1.0, c])
        wrong += int(np.max(np.roots(d).real) >= 0)
        for a in (1.0, 2.0 ** 7, 2.0 ** -7):
            assert hurwitz_polynomial(d * a ** np.arange(len(d)))  # roots times a
            assert not hurwitz_polynomial(np.polymul([1.0, -2e-16, 1.0], [1.0, c]) * a ** np.arange(len(d)))
    assert wrong > 0  # the computed roots were no way to decide it
    d = np.polymul([1.0, 2e-18, 1.0], [1.0, 7.0])
    assert np.array_equal(d, np.polymul([1.0, 0.0, 1.0], [1.0, 7.0]))
    assert not hurwitz_polynomial(d)
    assert hurwitz_polynomial([3.0]) and not hurwitz_polynomial([1.0, 0.0])


def test_hurwitz_against_the_roots_it_was_built_from():
    """300 polynomials expanded from random roots at least 5 % of their modulus off the axis
    (real and complex, degrees 1 to 12, scales 1e-3 to 1e3): Hurwitz iff every built root is."""
    from synth.core.exact import hurwitz_polynomial

    rng = np.random.default_rng(7)
    seen = {True: 0, False: 0}
    for _ in range(300):
        roots = []
        for _ in range(int(rng.integers(1, 7))):
            mod = 10.0 ** rng.uniform(-3, 3)
            re = -mod * rng.uniform(0.05, 1.0) * (1 if rng.random() < 0.85 else -1)
            if rng.random() < 0.5:
                roots.append(re)
            else:
                im = math.sqrt(max(mod * mod - re * re, (0.05 * mod) ** 2))
                roots += [complex(re, im), complex(re, -im)]
        truth = all(complex(r).real < 0 for r in roots)
        assert hurwitz_polynomial(np.real(np.poly(roots))) is truth
        seen[truth] += 1
    assert min(seen.values()) > 30


def test_controller_stability_from_its_factors():
    """A controller formed as a product (three lightly damped quadratics and ``1/(s + 1)``): the
    expanded denominator's computed roots put the triple pair on both sides of the axis (to
    4e-6), each factor's data is Hurwitz, so the controller is stable, and the verification
    says so (it used the computed poles)."""
    from synth.design import verify_controller
    from synth.loop import is_stable

    q = control.tf([1.0], [1.0, 2e-9, 1.0])
    C = series(q, q, q, control.tf([0.05], [1.0, 1.0]))
    assert np.max(as_rational(C).poles().real) > 0  # what the float path saw
    assert is_stable(C)
    assert verify_controller(control.tf([1.0], [1.0, 2.0]), C).controller_stable
    qn = control.tf([1.0], [1.0, -2e-9, 1.0])
    assert not is_stable(series(q, qn, q, control.tf([0.05], [1.0, 1.0])))


def test_weighted_bound_accepts_a_weight_by_its_data():
    """A weight whose denominator is Hurwitz by its data but not by its computed roots is
    accepted; the mirrored one and one with a pole on the axis are refused, naming ``den``."""
    from synth.design.goals import WeightedBound
    from synth.errors import SynthError

    dens = [np.polymul([1.0, 2e-16, 1.0], [1.0, c]) for c in (1.0, 3.0, 0.5, 7.0)]
    fooled = [d for d in dens if np.max(np.roots(d).real) >= 0]
    assert fooled
    for d in fooled:
        assert WeightedBound("S", (1.0,), tuple(d)).den == tuple(d)
    for bad in (np.polymul([1.0, -2e-16, 1.0], [1.0, 3.0]), [1.0, 0.0, 1.0], [1.0, 0.0]):
        with pytest.raises(SynthError, match="den"):
            WeightedBound("S", (1.0,), tuple(bad))


def test_one_block_problem_takes_a_stable_r_by_its_factors():
    """``R`` a product of three lightly damped quadratics (stable by each factor's data, its
    expanded roots to +4e-6): accepted as stable; one mirrored quadratic is refused, naming R."""
    from synth.errors import InvalidSystemError
    from synth.hinf.problem import one_block_problem

    q = control.tf([1.0], [1.0, 2e-9, 1.0])
    R = series(q, q, q, control.tf([1.0], [1.0, 1.0]))
    assert np.max(as_rational(R).poles().real) > 0  # what the float check saw
    assert one_block_problem(R, zeros=[1.281]).zeros.tolist() == [1.281]
    with pytest.raises(InvalidSystemError, match="R must be stable"):
        one_block_problem(series(q, control.tf([1.0], [1.0, -2e-9, 1.0])), zeros=[1.281])
