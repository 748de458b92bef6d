"""Plants: the acrobot against a numerical linearization of its nonlinear model; PIP."""


import math

import control
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from synth.design.scaling import time_scaled
from synth.errors import InvalidSystemError
from synth.lti import as_rational
from synth.plants import (AcrobotParams, acrobot, acrobot_poles, acrobot_zero, paper_plant,
                          parity_interlacing, sensor_positions_for_zero)
# Spong's equations of motion: the simulator's own (one implementation), linearized here numerically
from synth.simulate import acrobot_acceleration as nonlinear_acrobot


def linearized_by_finite_differences(lr, p=AcrobotParams(), eps=1e-6):
    def f(x, u):
        return np.concatenate([x[2:], nonlinear_acrobot(x[:2], x[2:], u, p)])

    x0 = np.zeros(4)
    A = np.column_stack([(f(x0 + eps * e, 0.0) - f(x0 - eps * e, 0.0)) / (2 * eps) for e in np.eye(4)])
    B = ((f(x0, eps) - f(x0, -eps)) / (2 * eps)).reshape(4, 1)
    # y = l1 sin q1 + lr sin(q1 + q2), linearized
    C = np.array([[p.l1 + lr, lr, 0.0, 0.0]])
    return control.ss(A, B, C, 0.0)


@pytest.mark.parametrize("lr", [0.0, 0.2, 0.53, 0.66, 1.0, 1.03, 1.5, 2.0])
def test_acrobot_matches_numerical_linearization(lr):
    ref = linearized_by_finite_differences(lr)
    P = acrobot(lr)
    w = np.array([0.3, 1.0, 3.0, 10.0])
    np.testing.assert_allclose(P(1j * w), ref(1j * w), rtol=1e-6)


def test_poles_match_paper():
    p1, p2 = acrobot_poles()
    assert p1 == pytest.approx(2.24, abs=5e-4)
    assert p2 == pytest.approx(6.101, abs=5e-4)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 2.0))
def test_acrobot_poles_do_not_depend_on_lr(lr):
    ref = np.sort(np.abs(np.linalg.eigvals(linearized_by_finite_differences(lr).A).real))
    poles = np.sort(np.abs(control.poles(acrobot(lr)).real))
    np.testing.assert_allclose(poles, ref, rtol=1e-6)
    np.testing.assert_allclose(poles, np.sort(np.repeat(acrobot_poles(), 2)), rtol=1e-9)


def test_zero_follows_fig3():
    assert acrobot_zero(0.0) == pytest.approx(2.052, abs=1e-3)
    assert acrobot_zero(2.0 / 3.0) == pytest.approx(0.0, abs=1e-6)
    assert acrobot_zero(0.8) is None  # imaginary zeros on (0.6667, 0.99871)
    assert acrobot_zero(0.53) == pytest.approx(1.35, abs=0.01)
    assert acrobot_zero(1.0664) == pytest.approx(6.101, abs=0.01)
    # zeros of the numerically linearized plant agree
    for lr in (0.1, 0.4, 1.01, 1.05):
        zs = control.zeros(linearized_by_finite_differences(lr))
        assert max(abs(zs.real)) == pytest.approx(acrobot_zero(lr), rel=1e-5)


@pytest.mark.parametrize("z", [0.2, 1.281, 1.35, 1.7321, 2.0, 6.2, 10.0, 50.0])
def test_sensor_position_round_trip(z):
    (lr,) = sensor_positions_for_zero(z)
    assert acrobot_zero(lr) == pytest.approx(z, rel=1e-10)


def test_no_sensor_position_for_unreachable_zero():
    # z falls from 2.052 (lr = 0) to 0 and, beyond lr = 0.99871, from infinity to 2.898 (lr = 2):
    # no position on the link gives z = 2.5
    assert sensor_positions_for_zero(2.5) == ()
    assert acrobot_zero(sensor_positions_for_zero(3.0)[0]) == pytest.approx(3.0)


@pytest.mark.parametrize("lr", [-0.1, 2.5, float("nan"), float("inf")])
def test_lr_outside_link(lr):
    with pytest.raises(InvalidSystemError, match="lr"):
        acrobot(lr)


def test_paper_plant_rejects_zero_on_pole():
    with pytest.raises(InvalidSystemError, match="p1"):
        paper_plant(2.24)
    with pytest.raises(InvalidSystemError, match="p2"):
        paper_plant(6.101)
    with pytest.raises(InvalidSystemError, match="finite"):
        paper_plant(float("nan"))


@pytest.mark.parametrize("z,holds", [(0.5, True), (1.281, True), (2.0, True), (3.0, False),
                                     (6.0, False), (6.2, True), (70.0, True)])
def test_pip_for_the_paper_family(z, holds):
    r = parity_interlacing(paper_plant(z))
    assert r.holds == holds
    assert r.holds == (0 < z < 2.24 or z > 6.101)
    if not holds:
        assert "6.101" in r.reason or "2.24" in r.reason


def test_pip_general_cases():
    # (s - 1)/((s - 2)(s + 1)): zeros 1 and inf with one pole (2) between: not strongly stabilizable
    assert not parity_interlacing(([1, -1], np.poly([2, -1]))).holds
    # (s - 3)/((s - 1)(s - 2)(s + 5)): zeros 3, inf; no pole in (3, inf)
    assert parity_interlacing(([1, -3], np.poly([1, 2, -5]))).holds
    # s/(s - 1): zero at the origin and at ... proper, so infinity is no zero: zeros {0}: holds
    assert parity_interlacing(([1, 0], [1, -1])).holds
    # 1/(s - 1): zero at infinity only: holds (nothing to interlace)
    assert parity_interlacing(([1], [1, -1])).holds


@pytest.mark.parametrize("pole, holds", [(-1e-11, False), (1e-11, True)])
def test_pip_a_slow_pole_beside_a_zero_at_the_origin(pole, holds):
    """``s (s - 2) / ((s - pole)(s - 1)(s + 3)(s + 4))``: zeros 0, 2 and infinity. Between 0 and 2
    lie the pole at 1 and, when ``pole > 0``, the slow one: odd (not strongly stabilizable) for
    the stable slow pole, even for the unstable one. The previous test read the zero and the
    pole 1e-11 apart as "a zero on a pole" (an absolute 1e-8 tolerance); the exact test decides."""
    r = parity_interlacing((np.poly([0.0, 2.0]), np.poly([pole, 1.0, -3.0, -4.0])))
    assert r.holds is holds
    assert r.real_rhp_zeros == (0.0, 2.0, math.inf)
    assert [(a, b) for a, b, _ in r.violations] == ([] if holds else [(0.0, 2.0)])


@pytest.mark.parametrize("z", [0.5, 1.281, 1.7321, 3.0, 6.2])
@pytest.mark.parametrize("unit", [1e-9, 2.0 ** -30, 1e9])
def test_pip_is_the_same_in_every_time_unit(z, unit):
    """The paper plant with time scaled (roots times ``1/unit``): the same answer, the zeros and
    poles scaled, at units where the previous absolute tolerances called the zero a pole."""
    P = as_rational(paper_plant(z))
    ref, r = parity_interlacing(P), parity_interlacing(time_scaled(P, unit))
    assert r.holds is ref.holds is (0 < z < 2.24 or z > 6.101)
    assert np.allclose(np.array(r.real_rhp_zeros[:-1]) * unit, ref.real_rhp_zeros[:-1], rtol=1e-12)
    assert np.allclose(np.array(r.real_rhp_poles) * unit, ref.real_rhp_poles, rtol=1e-12)


def test_pip_against_the_roots_the_plant_was_built_from():
    """200 plants expanded from random real zeros in the right half-plane and random poles
    (real of both signs, with multiplicities, and complex pairs), roots at least 2 % apart: the
    test holds iff every pair of consecutive real zeros (infinity included when strictly
    proper) has an even number of real unstable poles between them, counted with multiplicity."""
    rng = np.random.default_rng(11)
    seen = {True: 0, False: 0}
    for _ in range(200):
        while True:
            zeros = list(np.round(10.0 ** rng.uniform(-1, 1, rng.integers(0, 3)), 3))
            poles = []
            for _ in range(int(rng.integers(1, 5))):
                x = float(np.round(10.0 ** rng.uniform(-1, 1), 3)) * (1 if rng.random() < 0.6 else -1)
                poles += [x] * int(rng.integers(1, 3))
            if rng.random() < 0.4:
                re, im = rng.uniform(-2, 2), rng.uniform(0.2, 2)
                poles += [complex(re, im), complex(re, -im)]
            reals = sorted(set(zeros + [p for p in poles if not isinstance(p, complex)]))
            if len(poles) > len(zeros) and all(b > 1.02 * a for a, b in zip(reals, reals[1:]) if a > 0):
                break
        zs = sorted(zeros) + [math.inf]
        truth = all(sum(1 for p in poles if not isinstance(p, complex) and a < p < b) % 2 == 0
                    for a, b in zip(zs, zs[1:]))
        r = parity_interlacing((np.poly(zeros) if zeros else np.ones(1), np.real(np.poly(poles))))
        assert r.holds is truth, (zeros, poles)
        seen[truth] += 1
    assert min(seen.values()) > 40


def test_pip_zero_on_pole_is_an_error():
    with pytest.raises(InvalidSystemError, match="zero on a pole"):
        parity_interlacing(([1, -1], np.poly([1, -2])))
