"""Exact gamma_h / h_max against the paper, Padé-Nehari, the convex bound and the optimal-Q data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth import hinf
from synth.errors import InvalidSystemError, SynthError

P1, P2 = 2.24, 6.101


def paper_R(z, a=None, b=None):
    """R = 1 - Wo D with the paper's weight (or (s+a)/(s+b)), built independently of synth.strong."""
    if b is None:
        b = 1 + 20 * math.exp(-1.7 * z)
        a = (z + b) * (z + P1) * (z + P2) / ((z - P1) * (z - P2)) - z
    plus = np.polymul([1, P1], [1, P2])
    minus = np.polymul([1, -P1], [1, -P2])
    den = np.polymul([1, b], plus)
    return np.polysub(den, np.polymul([1, a], minus)), den


def paper_N(z, eps=1e-3):
    return [1.0, -z], np.polymul(np.polymul([1, P1], [1, P2]), [eps, 1])


# (z, the paper's h_max) -- Section 4 and Figs. 4-5; they match level 0.95 (docs/theory/gamma_h.md#which-level-the-paper-used)
PAPER = [(1.281, 0.172), (1.35, 0.17275), (1.7321, 0.127), (10, 0.035), (20, 0.103), (30, 0.135),
         (50, 0.163), (70, 0.174)]


@pytest.mark.parametrize("z, h_paper", PAPER)
def test_paper_hmax_at_level_095(z, h_paper):
    r = hinf.h_max(paper_R(z), N=paper_N(z), level=0.95)
    assert r.status == "ok"
    assert abs(r.h_max - h_paper) <= 0.01 * h_paper


def test_paper_hmax_at_level_1():
    r = hinf.h_max(paper_R(1.281), N=paper_N(1.281), level=1.0)
    assert abs(r.h_max - 0.177) <= 0.0005


Rg = ([0.5, 2.0, 3.0], [1.0, 3.0, 2.5])  # feedthrough 0.5
CASES = {
    "paper weight, R(z)=0": (paper_R(1.281), dict(zeros=[1.281])),
    "(s+30)/(s+2), R(z)!=0": (paper_R(1.281, 30.0, 2.0), dict(zeros=[1.281])),
    "(s+60)/(s+3) at z=1.7321": (paper_R(1.7321, 60.0, 3.0), dict(zeros=[1.7321])),
    "feedthrough, zeros 1 and 3": (Rg, dict(N=([1, -4, 3], [1, 6, 11, 6]))),
    "feedthrough, zeros 1+-2j": (Rg, dict(N=([1, -2, 5], [1, 6, 11, 6]))),
    "feedthrough, no RHP zero": (Rg, dict(N=([1, 1], [1, 6, 11, 6]))),
}


@pytest.mark.parametrize("name", list(CASES))
def test_exact_matches_pade_nehari(name):
    R, kw = CASES[name]
    P = hinf.one_block_problem(R, **kw)
    for h in (0.05, 0.2):
        ge = hinf.gamma_h(P, h=h).gamma
        for order in (8, 10):
            gp = hinf.gamma_h(P, h=h, method="pade", order=order).gamma
            assert abs(ge - gp) <= 1e-6 * max(1.0, ge), (h, order, ge, gp)


def test_pade_order_6_within_1e6_for_the_paper_weight():
    P = hinf.one_block_problem(paper_R(1.281), zeros=[1.281])
    for h in (0.05, 0.1, 0.172):
        assert abs(hinf.pade_gamma(P, h, order=6).gamma - hinf.gamma_h(P, h=h).gamma) <= 1e-6


def test_hmax_exact_matches_pade_with_nonzero_rz():
    R = paper_R(1.7321, 60.0, 3.0)
    e = hinf.h_max(R, zeros=[1.7321], level=1.0)
    p = hinf.h_max(R, zeros=[1.7321], level=1.0, method="pade", order=10)
    assert e.gamma0 > 0.05  # R(z) != 0
    assert abs(e.h_max - p.h_max) <= 1e-6


def test_gamma_at_hmax_is_the_level():
    P = hinf.one_block_problem(paper_R(1.35), zeros=[1.35])
    for level in (0.95, 1.0):
        h = hinf.h_max(P, level=level).h_max
        assert abs(hinf.gamma_h(P, h=h).gamma - level) <= 1e-9
        assert hinf.gamma_h(P, h=0.98 * h).gamma < level < hinf.gamma_h(P, h=1.02 * h).gamma


@pytest.mark.parametrize("name", ["paper weight, R(z)=0", "(s+30)/(s+2), R(z)!=0", "feedthrough, zeros 1 and 3"])
def test_gamma_increasing_in_h(name):
    R, kw = CASES[name]
    P = hinf.one_block_problem(R, **kw)
    hs = np.linspace(0.0, 0.4, 9)
    g = [hinf.gamma_h(P, h=h).gamma for h in hs]
    assert np.all(np.diff(g) > 0)
    assert g[0] == pytest.approx(P.gamma0, abs=1e-14)
    assert g[-1] < P.r_norm


def test_gamma0_is_abs_r_at_z_and_compression_for_two_zeros():
    P = hinf.one_block_problem(paper_R(1.281, 30.0, 2.0), zeros=[1.281])
    num, den = paper_R(1.281, 30.0, 2.0)
    assert P.gamma0 == pytest.approx(abs(np.polyval(num, 1.281) / np.polyval(den, 1.281)), rel=1e-12)
    # two zeros: gamma_0 is the Nehari value, = Padé-Nehari at h = 0 (no delay factor)
    P2z = hinf.one_block_problem(Rg, N=([1, -4, 3], [1, 6, 11, 6]))
    assert P2z.gamma0 == pytest.approx(hinf.pade_gamma(P2z, 0.0).gamma, rel=1e-10)


def test_convex_upper_bound():
    for name, h, basis in (("paper weight, R(z)=0", 0.172, 20), ("(s+30)/(s+2), R(z)!=0", 0.1, 20)):
        R, kw = CASES[name]
        P = hinf.one_block_problem(R, **kw)
        ge = hinf.gamma_h(P, h=h).gamma
        gc = hinf.convex_gamma(P, h, basis=basis, grid=800)
        assert gc.status == "upper_bound"
        assert gc.gamma >= ge - 1e-9
    # a rich basis closes the gap to 1e-3
    R, kw = CASES["feedthrough, zeros 1 and 3"]
    P = hinf.one_block_problem(R, **kw)
    ge = hinf.gamma_h(P, h=0.2).gamma
    gc = hinf.gamma_h(P, h=0.2, method="convex", basis=40, grid=2000).gamma
    assert ge <= gc <= ge + 1e-3


def test_boundary_data_kernel_and_optimal_q_is_allpass():
    """docs/theory/optimal_controller.md Q_opt built from the exposed eigen-data gives |R - m Q_opt| = gamma_h."""
    z, h = 1.281, 0.15
    P = hinf.one_block_problem(paper_R(z), zeros=[z])
    bd = hinf.boundary_data(P, h=h)
    assert bd.residual < 1e-10
    assert np.linalg.norm(bd.M @ bd.p0) < 1e-9 * np.linalg.norm(bd.M)
    g = bd.sigma
    A, B, C, D = bd.A, bd.B, bd.C, bd.D
    sz = bd.single_zero
    n = A.shape[0]
    v0 = np.concatenate([np.zeros(n), bd.p0])
    w = np.array([0.3, 1.0, 4.0, 17.0, 60.0])
    err = []
    for wi in w:
        s = 1j * wi
        I2 = np.eye(2 * n)
        fs = (np.hstack([D * C, g * B.T]) @ np.linalg.solve(s * I2 - bd.H, (I2 - np.exp(-s * h) * bd.Phi) @ v0))[0] / bd.g2
        fs += sz["c"] * np.exp(-h * s) / (s + z)
        Rs = P.R(s)
        qs = ((s + z) * (C @ np.linalg.solve(s * np.eye(n) - A, bd.xh))[0] + Rs * sz["c"] - sz["c_prime"]) / (s - z)
        m = np.exp(-h * s) * (s - z) / (s + z)
        err.append(abs(Rs - m * qs / fs))
    assert np.allclose(err, g, rtol=1e-8)


def test_infeasible_and_unbounded_statuses():
    # |R(z)| >= level: no h > 0 works -> h_max = 0, never inf
    R = paper_R(1.281, 30.0, 2.0)
    r = hinf.h_max(R, zeros=[1.281], level=0.6)
    assert r.status == "infeasible" and r.h_max == 0.0 and "R(z)" in r.reason
    # level above ||R||_inf: Q = 0 works for every delay
    P = hinf.one_block_problem(R, zeros=[1.281])
    u = hinf.h_max(P, level=1.01 * P.r_norm)
    assert u.status == "unbounded" and math.isinf(u.h_max)
    # feedthrough above the level: gamma_h >= |D| for every h > 0
    f = hinf.h_max(Rg, N=([1, 1], [1, 6, 11, 6]), level=0.4)
    assert f.status == "infeasible" and f.h_max == 0.0


def test_bad_input():
    R = paper_R(1.281)
    with pytest.raises(SynthError, match="level"):
        hinf.h_max(R, zeros=[1.281], level=0.0)
    with pytest.raises(SynthError, match="level"):
        hinf.h_max(R, zeros=[1.281], level=-1)
    with pytest.raises(SynthError, match="delay h"):
        hinf.gamma_h(R, zeros=[1.281], h=-0.1)
    with pytest.raises(InvalidSystemError, match="R must be stable"):
        hinf.h_max(([1.0], [1.0, -1.0]), zeros=[1.0])
    with pytest.raises(InvalidSystemError, match="imaginary axis"):
        hinf.h_max(R, N=([1.0, 0.0, 4.0], [1.0, 3.0, 2.0, 1.0]))
    with pytest.raises(SynthError, match="method"):
        hinf.h_max(R, zeros=[1.281], method="bisection")
