"""Closed-loop pole goals (MinDecayRate, MinDamping): exact verifier, NLP rows, a design meeting them."""

from __future__ import annotations

import math

import casadi as ca
import control
import numpy as np
import pytest

from synth.design import design
from synth.design.goals import (
    LoopFigures,
    MinDamping,
    MinDecayRate,
    closed_loop_roots,
    damping,
    decay_rate,
    goals_from_table,
    goals_to_table,
)
from synth.design.nlp import pole_goal_rows
from synth.design.scaling import time_scaled
from synth.design.verify import loop_figures
from synth.errors import InvalidSystemError
from synth.lti import Rational
from synth.plants import paper_plant

# unstable plant (s + 4) / ((s^2 - s + 2)(s + 5)) with a lag controller 30 (s + 1) / (s + 10): two
# stable complex closed-loop pairs (-6.23 +- 1.96j, -0.77 +- 2.14j)
P = Rational(np.array([1.0, 4.0]), np.polymul([1.0, -1.0, 2.0], [1.0, 5.0]))
C = Rational(np.array([30.0, 30.0]), np.array([1.0, 10.0]))


def control_poles(P, C):
    """Closed-loop poles by python-control (independent of synth's roots)."""
    L = control.tf(P.num, P.den) * control.tf(C.num, C.den)
    return np.asarray(control.poles(control.feedback(L, 1)), complex)


def reference_figures(P, C):
    r = control_poles(P, C)
    cplx = r[np.abs(r.imag) > 1e-9 * np.abs(r)]
    return -np.max(r.real), (np.min(-cplx.real / np.abs(cplx)) if cplx.size else 1.0), r


def test_roots_match_python_control():
    rate, zeta, r = reference_figures(P, C)
    assert np.iscomplexobj(r) and np.any(np.abs(r.imag) > 1e-3)  # the case has a complex pair
    assert rate > 0  # stable
    ours = np.sort_complex(closed_loop_roots(P, C))
    assert np.allclose(ours, np.sort_complex(r), rtol=1e-10, atol=1e-12)
    f = LoopFigures(P, C)
    assert MinDecayRate(1.0).value(f) == pytest.approx(rate, rel=1e-10)
    assert MinDamping(0.1).value(f) == pytest.approx(zeta, rel=1e-10)
    assert MinDecayRate(rate * (1 - 1e-6)).check(f).met and not MinDecayRate(rate * (1 + 1e-6)).check(f).met
    assert MinDamping(zeta * (1 - 1e-6)).check(f).met and not MinDamping(zeta * (1 + 1e-6)).check(f).met
    lf = loop_figures(P, C)
    assert lf.closed_loop_decay_rate == pytest.approx(rate, rel=1e-10)
    assert lf.closed_loop_damping == pytest.approx(zeta, rel=1e-10)


@pytest.mark.parametrize("k", [1e-5, 1e6])
def test_time_scaled_copy_same_verdict(k):
    """P(s / k), C(s / k): roots times k, the rate goal times k gives the same verdict, damping unchanged."""
    rate, zeta, _ = reference_figures(P, C)
    Pk, Ck = time_scaled(P, 1.0 / k), time_scaled(C, 1.0 / k)
    f = LoopFigures(Pk, Ck)
    assert decay_rate(f.closed_loop_roots()) == pytest.approx(rate * k, rel=1e-9)
    assert damping(f.closed_loop_roots()) == pytest.approx(zeta, rel=1e-9)
    for factor, met in ((1 - 1e-6, True), (1 + 1e-6, False)):
        assert MinDecayRate(rate * k * factor).check(f).met is met
        assert MinDamping(zeta * factor).check(f).met is met
    # normalized goals on the normalized loop: same verdicts
    assert MinDecayRate(rate * k * 0.99).normalized(k).check(LoopFigures(P, C)).met


def test_unstable_loop_fails_both():
    Cw = Rational(np.array([10.0, 10.0]), np.array([1.0, 20.0]))  # an unstable complex pair
    _, _, r = reference_figures(P, Cw)
    assert np.max(r.real) > 0
    f = LoopFigures(P, Cw)
    assert MinDecayRate(1e-3).value(f) == pytest.approx(-np.max(r.real), rel=1e-10)
    assert not MinDecayRate(1e-3).check(f).met
    assert not MinDamping(0.01).check(f).met


def _rows_hold(kind, level, y, nq, nr):
    ys = ca.MX.sym("y", len(y))
    g, lo = pole_goal_rows(ys, nq, nr, kind, level)
    vals = np.asarray(ca.Function("g", [ys], [ca.vertcat(*g)])(y), float).ravel()
    return bool(np.all(vals >= np.concatenate(lo) - 1e-12))


def test_nlp_rows_equal_the_root_conditions():
    """The rows on y hold exactly when the roots of the factors meet the goal (complex and real pairs)."""
    rng = np.random.default_rng(7)
    a = 0.7
    for _ in range(400):
        if rng.random() < 0.5:   # complex pair
            re, im = -math.exp(rng.uniform(-2, 1)), math.exp(rng.uniform(-2, 1))
            A, B = -2 * re, re * re + im * im
            roots = np.array([re + 1j * im, re - 1j * im])
        else:                     # two real roots
            r1, r2 = -np.exp(rng.uniform(-2, 1, 2))
            A, B = -(r1 + r2), r1 * r2
            roots = np.array([r1, r2], complex)
        c = -math.exp(rng.uniform(-2, 1))
        y = np.array([math.log(A), math.log(B), math.log(-c)])
        allr = np.concatenate([roots, [c]])
        assert _rows_hold("decay", a, y, 1, 1) == bool(np.max(allr.real) <= -a), (roots, c)
        zeta = 0.4
        assert _rows_hold("damping", zeta, y, 1, 1) == bool(damping(roots) >= zeta), roots


def test_table_round_trip_and_validation():
    goals = goals_from_table({"min_decay_rate": 2.0, "min_damping": 0.3})
    assert goals == (MinDecayRate(2.0), MinDamping(0.3))
    assert goals_to_table(goals) == {"min_decay_rate": 2.0, "min_damping": 0.3}
    with pytest.raises(InvalidSystemError, match="goal MinDecayRate: 'rate'"):
        MinDecayRate(0.0)
    with pytest.raises(InvalidSystemError, match="goal MinDamping: 'zeta'"):
        MinDamping(1.2)


def test_design_meets_decay_rate_and_damping():
    """A design with both goals (physical units, w0 = 2.6 rad/s): python-control's poles meet them."""
    rate, zeta = 0.5, 0.3
    res = design(paper_plant(1.281), order=2, starts=1, time_limit=60,
                 goals=(MinDecayRate(rate), MinDamping(zeta)))
    assert res.status == "verified" and res.delay_margin > 0
    L = control.series(paper_plant(1.281), res.controller)
    r = np.asarray(control.poles(control.feedback(L, 1)), complex)
    assert -np.max(r.real) >= rate * (1 - 1e-7)
    cplx = r[np.abs(r.imag) > 1e-9 * np.abs(r)]
    assert cplx.size == 0 or np.min(-cplx.real / np.abs(cplx)) >= zeta * (1 - 1e-7)
    assert all(g.met for g in res.figures.goals)
