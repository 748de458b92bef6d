"""The paper's construction: factors, weights (eqs. 10-12), R, gamma_0, controllers (eq. 2)."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from synth import strong
from synth.errors import InvalidSystemError, NotStronglyStabilizableError

S = 1j * np.array([0.0, 0.3, 1.7, 9.0, 55.0]) + 0.2


def ev(sys, s):
    return np.polyval(sys.num[0][0], s) / np.polyval(sys.den[0][0], s)


@pytest.mark.parametrize("z", [0.1, 0.7, 1.281, 1.35, 1.7321, 2.05, 6.2, 10.0, 30.0, 70.0])
def test_paper_weight_gives_gamma0_zero(z):
    sp = strong.strong_problem(z)
    assert abs(sp.r_at_z) < 1e-10
    assert sp.gamma0 < 1e-10
    assert strong.gamma_zero(z) < 1e-10


def test_paper_weight_formula():
    z = 1.281
    w = strong.paper_weight(z)
    b = 1 + 20 * math.exp(-1.7 * z)
    a = (z + b) * (z + 2.24) * (z + 6.101) / ((z - 2.24) * (z - 6.101)) - z
    assert w.params["a"] == pytest.approx(a, rel=1e-14) and w.params["b"] == pytest.approx(b, rel=1e-14)
    assert w(2.0) == pytest.approx((2 + a) / (2 + b))


def test_factors_residual_and_controller_identities():
    z, p1, p2, eps, ko = 1.281, 2.24, 6.101, 1e-3, 0.7
    sp = strong.strong_problem(z, p1, p2, ko=ko, eps=eps)
    N, D, Po = sp.N, sp.D, sp.Po
    assert np.allclose(ev(N, S) / ev(D, S), ev(Po, S))
    assert np.allclose(ev(sp.R, S), 1 - sp.weight(S) * ev(D, S))
    Q = control.tf([2.0, 5.0], [1.0, 9.0])
    Co = sp.core_controller(Q)
    assert np.allclose(ev(Co, S), ev(Q, S) / sp.weight(S))
    C = sp.controller(Q)
    P = ko * control.tf([1, 0, -z * z], np.polymul([1, 0, -p1 * p1], [1, 0, -p2 * p2]))
    assert np.allclose(ev(P, S) * ev(C, S), ev(Po, S) * ev(Co, S))  # P C = Po Co


def test_c3_of_the_paper():
    z, p1, p2 = 1.281, 2.24, 6.101
    Co = control.tf([0.6258, 0.6258 * 14.6], [1e-3, 1.0])
    C = strong.controller(Co, z, p1, p2)
    ref_num = 0.6258 * np.polymul([1, 14.6], np.polymul([1, p1], [1, p2]))
    ref_den = np.polymul([1, z], np.polymul([1e-3, 1], [1e-3, 1]))
    assert np.allclose(ev(C, S), np.polyval(ref_num, S) / np.polyval(ref_den, S))


def test_user_weight_changes_rz():
    sp = strong.strong_problem(1.281, weight=([1, 30], [1, 2]))
    Dz = (1.281 - 2.24) * (1.281 - 6.101) / ((1.281 + 2.24) * (1.281 + 6.101))
    assert sp.r_at_z == pytest.approx(1 - (1.281 + 30) / (1.281 + 2) * Dz, rel=1e-12)
    assert sp.gamma0 == pytest.approx(abs(sp.r_at_z), rel=1e-12)


@pytest.mark.parametrize("kwargs, err, text", [
    (dict(z=2.24), InvalidSystemError, "equals the pole p1"),
    (dict(z=6.101), InvalidSystemError, "equals the pole p2"),
    (dict(z=3.0), NotStronglyStabilizableError, "between the poles"),
    (dict(z=0.0), InvalidSystemError, "positive"),
    (dict(z=-1.0), InvalidSystemError, "positive"),
    (dict(z=1.0, p1=3.0, p2=2.0), InvalidSystemError, "0 < p1 < p2"),
    (dict(z=1.281, weight=([1, -1], [1, 2])), InvalidSystemError, "not minimum phase"),
    (dict(z=1.281, weight=([1, 1], [1, -2])), InvalidSystemError, "unstable"),
    (dict(z=1.281, weight=([1], [1, 2])), InvalidSystemError, "strictly proper"),
    (dict(z=1.281, eps=0.0), InvalidSystemError, "eps"),
])
def test_bad_input(kwargs, err, text):
    with pytest.raises(err, match=text):
        strong.strong_problem(**kwargs)
