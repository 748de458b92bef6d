"""Weight optimization: at least the exploratory gains, order 2 >= order 1, degenerate weights."""

from __future__ import annotations

import numpy as np
import pytest

from synth import strong, weights


def test_first_order_beats_paper_weight_at_1281_and_17321():
    o = weights.optimize_weight(1.281, level=1.0, order=1)
    assert o.paper_h_max == pytest.approx(0.177, abs=5e-4)
    assert o.h_max >= 0.181
    # the reported optimum is reproducible from its weight
    assert weights.weight_hmax(1.281, o.weight, level=1.0).h_max == pytest.approx(o.h_max, rel=1e-12)
    o2 = weights.optimize_weight(1.7321, level=1.0, order=1)
    assert o2.paper_h_max == pytest.approx(0.1326, abs=5e-4)
    assert o2.h_max >= 0.199
    assert o2.gain_s > 0.06


def test_second_order_not_worse_than_first_at_level_095():
    o1 = weights.optimize_weight(1.281, level=0.95, order=1)
    o2 = weights.optimize_weight(1.281, level=0.95, order=2, maxfev=150)
    assert o2.h_max >= o1.h_max - 1e-12
    p = o2.weight.params
    for num, den in ((p["a1"], p["a0"]), (p["b1"], p["b0"])):
        assert num / (2 * np.sqrt(den)) >= 0.2 - 1e-9  # damping floor respected


def test_degenerate_weight_is_infeasible_not_infinite():
    # Wo(z) ~ 0.013 makes R(z) ~ 0.996 > 0.95: no h > 0 works
    w = strong.first_order_weight(0.01, 100.0)
    r = weights.weight_hmax(1.281, w, level=0.95)
    assert r.status == "infeasible" and r.h_max == 0.0
    assert "R(z)" in r.reason


def test_weight_from_params_validates():
    with pytest.raises(Exception, match="parameters"):
        weights.weight_from_params([1.0], order=1)
    with pytest.raises(Exception, match="order"):
        weights.weight_from_params([1.0, 2.0], order=3)
