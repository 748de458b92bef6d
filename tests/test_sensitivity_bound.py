"""Nevanlinna-Pick bound: SDP against closed form, eigenvalue cross-check, near-optimal controller."""

import math

import control
import numpy as np
import pytest

from synth.analysis import peak_sensitivity
from synth.errors import InvalidSystemError
from synth.lti import series
from synth.plants import paper_plant
from synth.sensitivity_bound import min_sensitivity, pick_closed_form


@pytest.mark.parametrize("z", [1.281, 1.7321, 0.5, 10.0])
def test_one_zero_matches_closed_form(z):
    r = min_sensitivity(paper_plant(z))
    ref = pick_closed_form(z, 2.24, 6.101)
    assert r.bound == pytest.approx(ref, rel=1e-6)
    assert r.bound_eig == pytest.approx(ref, rel=1e-9)


def test_paper_value_and_controller():
    r = min_sensitivity(paper_plant(1.281))
    assert round(r.bound, 4) == 5.6231
    assert r.controller is not None and r.controller_stable
    # the controller is really stable and really reaches the bound to 0.1 %
    assert np.all(np.roots(r.controller.den[0][0]).real < 0)
    pk = peak_sensitivity(series(paper_plant(1.281), r.controller)).peak
    assert pk == pytest.approx(r.controller_peak, rel=1e-9)
    assert r.bound <= pk <= r.bound * 1.001 + 1e-12


def test_two_zeros_sdp_agrees_with_eig_and_dominates_single_zero_bounds():
    # one unstable pole at 3, zeros at 1 and 2 (no stable controller, but the bound exists)
    P = control.tf(np.polymul([1, -1], [1, -2]), np.polymul([1, -3], np.polymul([1, 5], [1, 7])))
    r = min_sensitivity(P, build_controller=False)
    assert r.bound == pytest.approx(r.bound_eig, rel=1e-6)
    single = max(abs((1 + 3) / (1 - 3)), abs((2 + 3) / (2 - 3)))  # each zero alone with the pole
    assert r.bound >= single - 1e-9


def test_complex_pole_pair():
    # unstable complex pair 1 +- 2j and zero at 0.5: SDP (real embedding) vs generalized eigenvalue
    P = control.tf([1, -0.5], np.polymul([1, -2, 5], [1, 4]))
    r = min_sensitivity(P, build_controller=False)
    assert r.bound == pytest.approx(r.bound_eig, rel=1e-6)
    assert r.bound > 1


def test_no_rhp_zero_strictly_proper_floor_is_one():
    r = min_sensitivity(control.tf([1], [1, -1]))
    assert r.status == "trivial" and r.bound == 1.0


def test_imaginary_axis_pole_rejected():
    with pytest.raises(InvalidSystemError):
        min_sensitivity(control.tf([1, -1], [1, 0, 4]))
