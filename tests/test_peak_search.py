"""The golden-section peak polish of synth.core.norms against closed forms."""

import math

import numpy as np
import pytest

from synth.core.norms import golden_section_max, hinf_norm


@pytest.mark.parametrize("zeta", [0.3, 0.05, 1e-3])
def test_golden_section_finds_the_resonance_peak(zeta):
    # |G(jw)| of G = 1 / (s^2 + 2 zeta s + 1): peak 1 / (2 zeta sqrt(1 - zeta^2)) at sqrt(1 - 2 zeta^2)
    mag = lambda w: 1.0 / abs(complex(1.0 - w * w, 2.0 * zeta * w))  # noqa: E731
    w_ref = math.sqrt(1.0 - 2.0 * zeta * zeta)
    peak_ref = 1.0 / (2.0 * zeta * math.sqrt(1.0 - zeta * zeta))
    x, fx = golden_section_max(mag, 0.98 * w_ref, 1.02 * w_ref, 1e-12 * w_ref)
    assert fx == pytest.approx(peak_ref, rel=1e-12)
    assert x == pytest.approx(w_ref, rel=1e-6)  # a flat maximum fixes w to about sqrt(eps)
    assert fx == mag(x)


def test_golden_section_stops_at_a_bracket_of_floating_point_width():
    # xtol far below the spacing of floats near 1: the search must still end, at the maximum
    x, fx = golden_section_max(lambda x: -(x - 1.0) ** 2, 0.5, 1.7, 1e-30)
    assert abs(x - 1.0) <= 1e-8 and fx <= 0.0


def test_hinf_norm_of_lightly_damped_mode_matches_closed_form():
    zeta = 2e-3
    A = np.array([[0.0, 1.0], [-1.0, -2.0 * zeta]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    peak, w = hinf_norm(A, B, C, 0.0)
    assert peak == pytest.approx(1.0 / (2.0 * zeta * math.sqrt(1.0 - zeta * zeta)), rel=1e-10)
    assert w == pytest.approx(math.sqrt(1.0 - 2.0 * zeta * zeta), rel=1e-6)


@pytest.mark.parametrize("zeta", [0.3, 0.05, 1e-3, 1e-6])
def test_nested_grid_search_finds_the_resonance_peak(zeta):
    # the vectorized search (one call per pass) against the same closed form
    from synth.core.norms import refine_max

    calls = []

    def mag(w):
        calls.append(1)
        w = np.asarray(w, dtype=float)
        return 1.0 / np.abs((1.0 - w * w) + 2j * zeta * w)

    w_ref = math.sqrt(1.0 - 2.0 * zeta * zeta)
    peak_ref = 1.0 / (2.0 * zeta * math.sqrt(1.0 - zeta * zeta))
    x, fx = refine_max(mag, 0.98 * w_ref, 1.02 * w_ref, 1e-15 * w_ref)
    assert fx == pytest.approx(peak_ref, rel=1e-12)
    assert fx == float(mag(np.array([x]))[0])
    assert len(calls) <= 20 + 1  # 16x per pass from 4e-2 to 1e-15 (the golden section needs ~75)


def test_nested_grid_search_is_never_below_its_first_grid_on_a_bimodal_function():
    from synth.core.norms import refine_max

    f = lambda x: np.exp(-((np.asarray(x) - 0.3) / 0.01) ** 2) + 2 * np.exp(-((np.asarray(x) - 0.8) / 0.01) ** 2)  # noqa: E731
    x, fx = refine_max(f, 0.0, 1.0, 1e-14, points=101)
    assert x == pytest.approx(0.8, abs=1e-7) and fx == pytest.approx(2.0, rel=1e-12)


@pytest.mark.parametrize("lo, hi", [(1.0, 2.0), (1.5707963, 1.5707964), (0.1, 3.0)])
def test_vectorized_bracketing_finds_the_root_to_rounding(lo, hi):
    from synth.loop import _bisect

    w = _bisect(np.cos, lo, hi, 1e-15 * hi)
    assert abs(w - math.pi / 2) <= 4 * np.finfo(float).eps * 2


def test_local_scan_finds_a_dip_narrower_than_its_grid_spacing():
    # g = 1e-9 - 2e-9 exp(-((w - c)/d)^2) crosses zero at c -+ d sqrt(ln 2); d = 1e-6 is 20x below the
    # local grid's spacing (2e-5 at w0 = 2): the refined extremum of the samples finds the pair
    from synth.loop import Loop

    c, d = 2.0000037, 1e-6

    def g(w):
        v = 1e-9 - 2e-9 * np.exp(-((np.asarray(w, dtype=float) - c) / d) ** 2)
        return float(v) if np.ndim(w) == 0 else v

    roots = sorted(Loop._local_crossings(g, 2.0))
    half = d * math.sqrt(math.log(2.0))
    assert len(roots) == 2
    assert roots[0] == pytest.approx(c - half, rel=1e-12) and roots[1] == pytest.approx(c + half, rel=1e-12)
    # a flat function (no roots) and a non-positive candidate give nothing
    assert Loop._local_crossings(lambda w: np.full(np.shape(w), 1e-9) if np.ndim(w) else 1e-9, 2.0) == []
    assert Loop._local_crossings(np.cos, 0.0) == []
