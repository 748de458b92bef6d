"""The numerics core: H-infinity norm, realizations, balanced truncation, scaling; h_max options."""

import math

import control
import numpy as np
import pytest

from synth import hinf
from synth.analysis import peak_sensitivity
from synth.core.balance import balanced_truncation
from synth.core.norms import hinf_norm
from synth.core.realization import balance_diagonal, companion
from synth.core.scaling import characteristic_frequency
from synth.errors import SynthError
from synth.strong import strong_problem


def _realize(num, den):
    A, B, C, d = companion(num, den)
    return balance_diagonal(A, B, C) + (d,)


def _grid_peak(num, den, w_lo, w_hi, points=400001):
    w = np.logspace(math.log10(w_lo), math.log10(w_hi), points)
    return float(np.max(np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w))))


@pytest.mark.parametrize("w0", [1e-3, 1.0, 1e3])
@pytest.mark.parametrize("zeta", [0.01, 0.2, 0.6])
def test_norm_of_a_resonance_matches_the_closed_form_at_every_scale(w0, zeta):
    # k w0^2 / (s^2 + 2 zeta w0 s + w0^2): peak k / (2 zeta sqrt(1 - zeta^2)) at w0 sqrt(1 - 2 zeta^2)
    k = 3.0
    num, den = [k * w0 * w0], [1.0, 2 * zeta * w0, w0 * w0]
    peak, w = hinf_norm(*_realize(num, den))
    assert peak == pytest.approx(k / (2 * zeta * math.sqrt(1 - zeta * zeta)), rel=1e-11)
    assert w == pytest.approx(w0 * math.sqrt(1 - 2 * zeta * zeta), rel=1e-5)


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])
def test_norm_equals_python_control_and_a_dense_grid(scale):
    rng = np.random.default_rng(7)
    for _ in range(4):
        poles = np.concatenate([-scale * (0.1 + rng.random(3)),
                                scale * (-0.05 + 1j * np.array([0.7])), scale * (-0.05 - 1j * np.array([0.7]))])
        den = np.real(np.poly(poles))
        num = np.real(np.poly(scale * rng.standard_normal(3))) * scale ** 2 * rng.uniform(0.5, 2)
        num = np.concatenate([[rng.standard_normal()], num])  # proper, nonzero feedthrough
        peak, _ = hinf_norm(*_realize(num, den))
        ref, _ = control.linfnorm(control.tf(num, den))
        assert peak == pytest.approx(float(ref), rel=1e-9)
        grid = _grid_peak(num, den, 1e-4 * scale, 1e4 * scale)
        assert grid <= peak * (1 + 1e-12) and peak == pytest.approx(grid, rel=1e-6)


def test_norm_is_invariant_under_time_scaling():
    num, den = np.array([0.3, 2.0, 1.0]), np.real(np.poly([-0.5, -0.02 + 1.1j, -0.02 - 1.1j]))
    base, w_base = hinf_norm(*_realize(num, den))
    for a in (1e-4, 1e4):  # G(s / a): same peak, frequency times a
        sc_num = num * a ** (np.arange(len(num)) + len(den) - len(num))  # times a^deg(den)
        sc_den = den * a ** np.arange(len(den))
        peak, w = hinf_norm(*_realize(sc_num, sc_den))
        assert peak == pytest.approx(base, rel=1e-11)
        assert w == pytest.approx(a * w_base, rel=1e-6)


def test_peak_sensitivity_above_the_high_frequency_limit():
    # |S(inf)| = 1 but the peak 1.142 is at w = 1.37 (a level right at |D| starts the iteration)
    num = [-0.04362421, 0.56545285, 0.23300528]
    den = [1.0, 1.96994214, 0.98966078, 0.01917546]
    ps = peak_sensitivity((num, den))
    cl = np.polyadd(den, num)
    assert ps.peak == pytest.approx(_grid_peak(den, cl, 1e-3, 1e3), rel=1e-8)
    assert ps.peak == pytest.approx(float(control.linfnorm(control.tf(den, cl))[0]), rel=1e-9)
    assert ps.frequency == pytest.approx(1.3698, rel=1e-3)


def test_companion_and_truncation_keep_the_transfer_function():
    num, den = [2.0, 3.0, 40.0], [1.0, 3.0, 12.0, 10.0]
    A, B, C, d = companion(num, den)
    As, Bs, Cs = balance_diagonal(A, B, C)
    Ab, Bb, Cb, hsv = balanced_truncation(As, Bs, Cs)
    s = 1j * np.array([0.1, 1.0, 7.0])
    ref = np.polyval(num, s) / np.polyval(den, s)
    for (a, b, c) in ((A, B, C), (As, Bs, Cs), (Ab, Bb, Cb)):
        g = np.array([d + (c @ np.linalg.solve(x * np.eye(a.shape[0]) - a, b))[0, 0] for x in s])
        assert np.allclose(g, ref, rtol=1e-12)
    assert np.all(np.diff(hsv) <= 0) and Ab.shape == (3, 3)
    # the Hankel singular values are those of python-control (Slycot)
    assert np.allclose(hsv, control.hsvd(control.ss(A, B, C, d)), rtol=1e-9)


def test_characteristic_frequency_is_the_geometric_mean_of_pole_and_zero_magnitudes():
    G = control.tf([1.0, -4.0], np.polymul([1.0, 1.0], [1.0, 0.0, 4.0]))
    assert characteristic_frequency(G) == pytest.approx((4.0 * 1.0 * 2.0 * 2.0) ** 0.25, rel=1e-12)


def test_h_max_rejects_unknown_options_and_max_steps_alone_changes_nothing():
    P = strong_problem(1.281).one_block
    with pytest.raises(SynthError, match="h_capp"):
        hinf.h_max(P, level=1.0, h_capp=1.0)
    with pytest.raises(SynthError, match="order"):
        hinf.h_max(P, level=1.0, order=8)  # a Padé option given to the exact method
    with pytest.raises(SynthError, match="basis"):
        hinf.gamma_h(P, 0.1, basis=10)  # the exact gamma_h takes no options
    plain = hinf.h_max(P, level=1.0)
    budget = hinf.h_max(P, level=1.0, max_steps=10_000)
    assert budget.status == plain.status == "ok" and budget.h_max == plain.h_max
    # a budget too small to reach the root: capped at the delay actually scanned, a true lower bound
    short = hinf.h_max(P, level=1.0, max_steps=3)
    assert short.status == "capped" and 0 < short.h_max < plain.h_max
