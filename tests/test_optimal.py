"""The exact optimal Q: all-pass optimal error, no RHP poles, consistency with gamma_h."""

import numpy as np
import pytest

from synth import hinf
from synth.errors import SynthError
from synth.optimal import optimal_q, rhp_zero_count
from synth.strong import strong_problem


@pytest.fixture(scope="module")
def opt():
    return optimal_q(1.281)


def test_default_design_delay_and_gamma(opt):
    assert opt.dh == pytest.approx(1e-3)
    assert opt.h == pytest.approx(opt.h_max - 1e-3)
    assert opt.h_max == pytest.approx(0.177269, abs=2e-6)  # docs/theory/gamma_h.md#which-level-the-paper-used: 0.177 at level 1
    # gamma from the Padé-Nehari solver (independent of the Hamiltonian machinery)
    g_pade = hinf.pade_gamma(opt.problem.one_block, opt.h, order=10).gamma
    assert opt.gamma == pytest.approx(g_pade, abs=1e-7)
    assert opt.gamma < 1.0


@pytest.mark.parametrize("z,h", [(1.281, None), (1.281, 0.12), (1.7321, None), (0.8, 0.1)])
def test_optimal_error_is_allpass(z, h):
    o = optimal_q(z, h=h)
    w = np.concatenate([np.logspace(-3, 4, 3000), np.linspace(0.1, 200, 3000)])
    E = o.error(1j * w)
    assert np.max(np.abs(np.abs(E) - o.gamma)) < 1e-6
    assert o.allpass_residual() < 1e-6


def test_optimal_error_equals_definition(opt):
    # E computed from the pieces: R - e^{-hs} N Q with the paper's N (eps included) and Q = Qm / No
    P = opt.problem
    s = 1j * np.logspace(-2, 3, 200)
    N = (s - P.z) / ((s + P.p1) * (s + P.p2) * (P.eps * s + 1))
    E = P.one_block.R(s) - np.exp(-opt.h * s) * N * opt.Q(s)
    assert np.max(np.abs(np.abs(E) - opt.gamma)) < 1e-6
    # and the loop identity 1 + P C e^{-hs} = (1 - E) / (D Wo)
    D = (s - P.p1) * (s - P.p2) / ((s + P.p1) * (s + P.p2))
    lhs = 1 + opt.loop(s) * np.exp(-opt.h * s)
    rhs = (1 - E) / (D * P.weight(s))
    assert np.max(np.abs(lhs - rhs) / np.abs(rhs)) < 1e-9


def test_no_rhp_poles(opt):
    assert opt.rhp_zeros_of_f() == 0
    # second check: Qm is bounded on vertical lines in the right half plane (a pole would blow it up)
    for sigma in (0.01, 0.5, 3.0, 20.0):
        s = sigma + 1j * np.linspace(-300, 300, 20001)
        assert np.max(np.abs(opt.q_inner(s))) < 10.0
    # Qm(inf) = gamma (R(inf) = 0 and |E| = gamma)
    assert abs(opt.q_at_infinity()) == pytest.approx(opt.gamma, rel=1e-9)


def test_zero_counter_on_known_functions(opt):
    f = opt.f
    g = lambda s: (s + 1) * f(s) * (s - 3) / (s + 5) * (s * s - s + 4) / (s * s + s + 4)  # noqa: E731
    assert rhp_zero_count(g, opt.f_limit()) == 3
    assert rhp_zero_count(lambda s: (s + 2) / (s + 7), 1.0) == 0
    assert rhp_zero_count(lambda s: (s - 2) * (s - 0.5) / ((s + 7) * (s + 1)), 1.0) == 2


def test_errors():
    with pytest.raises(SynthError):
        optimal_q(1.281, h=-1.0)
    with pytest.raises(SynthError):
        optimal_q(1.281, dh=5.0)
    with pytest.raises(SynthError):
        optimal_q(strong_problem(1.281), level=1e-9)


def test_argument_principle_count_matches_exact_delay_analysis():
    # A rational delayed loop, where the exact analysis knows the answer: the unstable roots of
    # 1 + L e^{-hs} are the RHP zeros of g = (den + num e^{-hs}) / (s + 1)^n, analytic in the RHP.
    import control
    from synth.analysis import stability_intervals
    from synth.optimal import rhp_zero_count
    from synth.plants import paper_plant

    P = paper_plant(1.281)
    eps = 1e-3
    C = control.tf(1.09 * 0.6258 * np.polymul([1, 14.6], np.polymul([1, 2.24], [1, 6.101])),
                   np.polymul([1, 1.281], np.polymul([eps, 1], [eps, 1])))
    L = P * C
    num, den = L.num[0][0], L.den[0][0]
    n = len(den) - 1
    iv = stability_intervals(L, 0.5)
    for h in (0.0, 0.1, 0.2, 0.4):
        def g(s, h=h):
            return (np.polyval(den, s) + np.polyval(num, s) * np.exp(-h * s)) / (s + 1.0) ** n
        count = rhp_zero_count(g, complex(den[0]))
        assert count == iv.unstable_count(h), h


def test_infinite_dimensional_optimal_loop_is_unstable_at_small_delays():
    # the paper's observation, on the optimal controller itself (rolled off, no reduction)
    from synth.optimal import optimal_q

    opt = optimal_q(1.281)
    assert opt.closed_loop_unstable_count(0.0) == 2
    assert opt.closed_loop_unstable_count(0.05) == 2
    assert opt.closed_loop_unstable_count(0.13) == 0
    assert opt.closed_loop_unstable_count(0.15) == 0
