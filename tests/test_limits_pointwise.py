"""The proof of a pointwise failure (synth.limits.pointwise): where the pointwise test binds a ceiling, its gap is
proven by four certified Pick tests; here each of the four and the gap itself are re-decided in exact rational
arithmetic (Hermitian LDL in fractions) on the same floating-point data, and the pair logic is checked on
intervals with known ends."""

from __future__ import annotations

import math
from fractions import Fraction

import control
import numpy as np
import pytest

from synth.limits import control_sensitivity_floor, delay_margin_ceiling
from synth.limits.factored import blaschke_scaled_values
from synth.limits.pick import PickTest, bounded_real_interval, positive_real_interval
from synth.limits.pointwise import (IntervalSource, control_sensitivity_source, positive_real_source, proven_gap,
                                    sensitivity_source)
from synth.lti import Rational
from synth.plants import paper_plant

EPS = np.finfo(float).eps
WEIGHTS = ((1.0, 0.0), (1.0, 0.5), (2.0, 0.5), (4.0, 0.5))
COMPLEX_PLANT = control.tf([1.0, -4.0], np.real(np.poly([0.5 + 2j, 0.5 - 2j, -1.0])))  # poles 0.5 +- 2j, zero 4
TWO_POLES = Rational(np.array([1.0, -5.0]), np.polymul(np.polymul([1, -1], [1, -2]), [1, 3]))  # 1, 2; zero 5
RESONANT = Rational(np.array([1.0, -3.0]), np.polymul([1, -0.8, 4], [1, 7]))  # 0.4 +- 1.96j; zero 3


# ------------------------------------------------------------------ exact arithmetic (complex fractions)
def _cx(z) -> tuple[Fraction, Fraction]:
    z = complex(z)
    return Fraction(z.real), Fraction(z.imag)


def _mul(a, b):
    return a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]


def _div(a, b):
    d = b[0] * b[0] + b[1] * b[1]
    return (a[0] * b[0] + a[1] * b[1]) / d, (a[1] * b[0] - a[0] * b[1]) / d


def _conj(a):
    return a[0], -a[1]


def _exact_definiteness(A) -> str:
    """Exact LDL^H without pivoting: 'pd', 'not psd' (a negative pivot after positive ones) or 'undecided'."""
    n = len(A)
    L = [[(Fraction(0), Fraction(0))] * n for _ in range(n)]
    d = []
    for k in range(n):
        dk = A[k][k][0]
        for j in range(k):
            dk -= (L[k][j][0] ** 2 + L[k][j][1] ** 2) * d[j]
        if dk < 0:
            return "not psd"
        if dk == 0:
            return "undecided"
        d.append(dk)
        for i in range(k + 1, n):
            acc = A[i][k]
            for j in range(k):
                p = _mul(L[i][j], _conj(L[k][j]))
                acc = (acc[0] - p[0] * d[j], acc[1] - p[1] * d[j])
            L[i][k] = (acc[0] / dk, acc[1] / dk)
    return "pd"


def _positive_real_matrix(points, values):
    s, g = [_cx(x) for x in points], [_cx(x) for x in values]
    return [[_div((gi[0] + gk[0], gi[1] - gk[1]), (si[0] + sk[0], si[1] - sk[1])) for gk, sk in zip(g, s)]
            for gi, si in zip(g, s)]


def _bounded_real_matrix(points, values):
    s, w = [_cx(x) for x in points], [_cx(x) for x in values]
    rows = []
    for wi, si in zip(w, s):
        row = []
        for wk, sk in zip(w, s):
            p = _mul(wi, _conj(wk))
            row.append(_div((1 - p[0], -p[1]), (si[0] + sk[0], si[1] - sk[1])))
        rows.append(row)
    return rows


# ------------------------------------------------------------------ the problems of Lemma 5, built here
def _weight(s, w0, kappa):
    return np.power(1.0 + (np.asarray(s, complex) / w0) ** 2, -kappa) if kappa else np.ones(np.shape(s), complex)


class Case:
    """The interpolation problems of one plant at a failing ``h`` and real point ``sigma``, in the plant's units."""

    def __init__(self, plant, h, sigma, M=None, K=None):
        data = delay_margin_ceiling(plant).data
        self.poles, self.zeros = np.array(data.poles, complex), np.array(data.zeros, complex)
        self.points = np.concatenate([self.poles, self.zeros])
        self.h, self.sigma, self.M, self.K, self.w = h, sigma, M, K, 2.0 / h
        self.g = np.sqrt(np.concatenate([self.w - self.poles, self.w + self.zeros]))
        self.g_err = 4 * EPS * (np.abs(self.g) + (self.w + np.abs(self.points)) / (2 * np.abs(self.g)))
        if K is not None:
            at_p = blaschke_scaled_values(data, self.poles)
            self.v = 1.0 / at_p.values
            self.v_err = (4 * at_p.errors / np.abs(at_p.values) + 8 * EPS) * np.abs(self.v)
            at_s = blaschke_scaled_values(data, np.array([sigma], complex))
            self.pbs, self.pbs_err = float(at_s.values[0].real), float(at_s.errors[0] + abs(at_s.values[0].imag))

    def sources(self) -> list[IntervalSource]:
        sig = np.array([self.sigma])
        out = []
        for f, kappa in WEIGHTS:
            w0 = 2 * math.pi * f / self.h
            W, Ws = _weight(self.points, w0, kappa), float(np.real(_weight(self.sigma, w0, kappa)))
            vals = self.g * W
            lo, hi = positive_real_interval(self.points, vals, sig)
            glo, ghi = max(lo[0] / Ws, 0.0), hi[0] / Ws
            tlo, thi = 0.5 + (self.w - ghi ** 2) / (2 * self.sigma), 0.5 + (self.w - glo ** 2) / (2 * self.sigma)
            out.append(positive_real_source(f"pr {f} {kappa}", self.points, vals,
                                            self.g_err * np.abs(W) + 8 * EPS * np.abs(vals), self.sigma, Ws, self.w,
                                            tlo, thi))
        if self.M is not None:
            y = np.concatenate([np.zeros(len(self.poles)), np.full(len(self.zeros), 1 / self.M)])
            lo, hi = bounded_real_interval(self.points, y, sig)
            out.append(sensitivity_source(self.points, len(self.poles), self.M, self.sigma,
                                          1 - self.M * hi[0], 1 - self.M * lo[0]))
        if self.K is not None:
            lo, hi = bounded_real_interval(self.poles, self.v / self.K, sig)
            a, b = self.pbs * self.K * lo[0], self.pbs * self.K * hi[0]
            out.append(control_sensitivity_source(self.poles, self.v, self.v_err, self.pbs, self.pbs_err, self.K,
                                                  self.sigma, min(a, b), max(a, b)))
        return out

    def exact(self, name: str, t: float) -> str:
        """The augmented problem of source ``name`` at ``T(sigma) = t``, decided in exact arithmetic."""
        if name.startswith("pr"):
            _, f, kappa = name.split()
            arg = self.w - self.sigma * (2 * t - 1)
            if arg < 0:
                return "not psd"  # (far from 0 in every case here)
            w0 = 2 * math.pi * float(f) / self.h
            W = _weight(np.append(self.points, self.sigma), w0, float(kappa))
            vals = np.append(self.g, math.sqrt(arg)) * W
            return _exact_definiteness(_positive_real_matrix(np.append(self.points, self.sigma), vals))
        if name == "sensitivity bound":
            y = np.concatenate([np.zeros(len(self.poles)), np.full(len(self.zeros), 1 / self.M), [(1 - t) / self.M]])
            return _exact_definiteness(_bounded_real_matrix(np.append(self.points, self.sigma), y))
        y = np.append(self.v / self.K, t / (self.pbs * self.K))
        return _exact_definiteness(_bounded_real_matrix(np.append(self.poles, self.sigma), y))


def _pointwise_bound_case(plant, *, M=None, K_floors=None):
    K = None if K_floors is None else K_floors * control_sensitivity_floor(plant).floor
    r = delay_margin_ceiling(plant, max_sensitivity=M, max_control_sensitivity=K)
    return r, Case(plant, r.ceiling, r.sigma, M=M, K=K)


CASES = {
    "paper z=1.281, ||S|| <= 500": dict(plant=paper_plant(1.281), M=500.0),
    "poles 1, 2, zero 5, ||S|| <= 500": dict(plant=TWO_POLES, M=500.0),
    "poles 0.5 +- 2j, zero 4, ||KS|| <= 100 floors": dict(plant=COMPLEX_PLANT, K_floors=100.0),
    "poles 0.4 +- 1.96j, zero 3, ||KS|| <= 100 floors": dict(plant=RESONANT, K_floors=100.0),
}


@pytest.mark.parametrize("name", list(CASES))
def test_binding_pointwise_gap_is_proven_and_exact_arithmetic_agrees(name):
    r, case = _pointwise_bound_case(**CASES[name])
    # the pointwise test binds here (the joint test does not go below it)
    assert r.binding in ("sensitivity bound", "control-sensitivity bound"), r.binding
    assert r.sigma is not None and r.ceiling < r.reweighted_ceiling
    gap = proven_gap(case.sources())
    assert gap is not None
    assert r.binding in (gap.above, gap.below)
    assert gap.t_below < gap.t0 < gap.t_above
    # the four certified claims, decided again in exact arithmetic on the same data
    assert case.exact(gap.above, gap.t0) == "not psd"
    assert case.exact(gap.below, gap.t0) == "not psd"
    assert case.exact(gap.above, gap.t_above) == "pd"
    assert case.exact(gap.below, gap.t_below) == "pd"
    # and the conclusion: no value of T(sigma) on a grid across both intervals is admitted by both problems,
    # while each admits values (so the scan can see them)
    ts = np.linspace(gap.t_below - (gap.t0 - gap.t_below), gap.t_above + (gap.t_above - gap.t0), 25)
    above = [case.exact(gap.above, t) == "pd" for t in ts]
    below = [case.exact(gap.below, t) == "pd" for t in ts]
    assert any(above) and any(below)
    assert not any(a and b for a, b in zip(above, below))
    # the exact intervals lie on their sides of t0
    assert all(t > gap.t0 for t, a in zip(ts, above) if a)
    assert all(t < gap.t0 for t, b in zip(ts, below) if b)


@pytest.mark.parametrize("name", list(CASES))
def test_no_gap_is_proven_where_exact_arithmetic_finds_a_common_value(name):
    """Below the ceiling (0.9 of its bracket's lower end) the intervals meet at this point: a value of T(sigma)
    admitted by every problem, found and decided in exact arithmetic, and no proof of a gap."""
    r, _ = _pointwise_bound_case(**CASES[name])
    kw = CASES[name]
    K = None if "K_floors" not in kw else kw["K_floors"] * control_sensitivity_floor(kw["plant"]).floor
    case = Case(kw["plant"], 0.9 * r.lower, r.sigma, M=kw.get("M"), K=K)
    sources = case.sources()
    lo, hi = max(x.lo for x in sources), min(x.hi for x in sources)
    assert lo < hi
    t = 0.5 * (lo + hi)
    assert all(case.exact(x.name, t) == "pd" for x in sources)
    assert proven_gap(sources) is None


# ------------------------------------------------------------------ the pair logic on intervals with known ends
def _known(name, lo, hi, undecided=()):
    """A source whose exact interval is [lo, hi]: its test fails outside, is definite inside (margin 1e-3)."""

    def test(t):
        if any(abs(t - u) < 1e-12 for u in undecided):
            return PickTest(min_eigenvalue=0.0, tolerance=math.inf, fails=False)
        m = min(t - lo, hi - t)
        return PickTest(min_eigenvalue=m, tolerance=1e-3, fails=m < -1e-3)

    return IntervalSource(name, lo, hi, test)


def test_pair_with_the_largest_lower_and_smallest_upper_end():
    # pairwise the first two meet, all three do not (Helly in one dimension: some pair is disjoint)
    gap = proven_gap([_known("a", 0.0, 5.0), _known("b", 3.0, 10.0), _known("S", 1.0, 2.0)])
    assert gap is not None and (gap.above, gap.below) == ("b", "S")
    assert 2.0 < gap.t0 < 3.0 and gap.t0 == pytest.approx(2.5)


def test_no_proof_when_the_intervals_meet_or_a_test_is_undecided():
    assert proven_gap([_known("a", 0.0, 5.0), _known("S", 4.0, 6.0)]) is None
    assert proven_gap([_known("a", 0.0, 1.0)]) is None
    # a gap narrower than the tests' resolution: the test at t0 is not a proven failure
    assert proven_gap([_known("a", 0.0, 1.0), _known("S", 1.0 + 1e-4, 2.0)]) is None
    # undecided at t0
    assert proven_gap([_known("a", 0.0, 1.0), _known("S", 2.0, 3.0, undecided=(1.5,))]) is None
    assert proven_gap([_known("a", 0.0, 1.0), _known("S", 2.0, 3.0)]) is not None
    # NaN intervals (empty as computed) are not used
    assert proven_gap([_known("a", 0.0, 1.0), _known("S", math.nan, math.nan)]) is None
