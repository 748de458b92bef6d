"""h_max against z (Figs. 4-5), the best zero, and the best sensor position through the acrobot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth import placement, strong
from synth.plants import acrobot_zero, sensor_positions_for_zero


def test_curve_matches_pointwise_and_statuses():
    zs = [0.5, 1.281, 2.24, 3.0, 10.0]
    c = placement.hmax_curve(zs, level=0.95, refine=False)
    assert c.h_max[1] == pytest.approx(strong.strong_problem(1.281).h_max(0.95).h_max, rel=1e-12)
    assert math.isnan(c.h_max[2]) and "equals the pole" in c.status[2]
    assert math.isnan(c.h_max[3]) and "between the poles" in c.status[3]
    assert c.status[4] == "ok"


def test_best_zero_in_0_p1_is_about_1_35():
    for level, h_ref in ((0.95, 0.17275), (1.0, 0.1777)):
        b = placement.best_zero(1.0, 1.7, level=level, points=15)
        assert 1.33 < b.z < 1.38
        assert abs(b.h_max - h_ref) <= 0.002 * h_ref
        # it is a maximum: both sides are lower
        assert placement.hmax_at_zero(b.z - 0.1, level=level).h_max < b.h_max
        assert placement.hmax_at_zero(b.z + 0.1, level=level).h_max < b.h_max


def test_fig4_increasing_and_limit_at_infinity():
    zs = [8.0, 10.0, 20.0, 50.0, 97.8, 1e3, 1e5]
    h = placement.hmax_curve(zs, level=0.95, refine=False).h_max
    assert np.all(np.diff(h) > 0)
    h_inf = placement.hmax_at_zero(math.inf, level=0.95).h_max
    assert h[-1] < h_inf < h[-1] + 1e-4


def test_sensor_best_position_on_first_run():
    sc = placement.sensor_curve(level=1.0, points=61)
    assert 0.50 < sc.best_lr < 0.56
    assert sc.best_z == pytest.approx(acrobot_zero(sc.best_lr), rel=1e-12)
    assert 1.33 < sc.best_z < 1.38
    assert sc.best_h_max == pytest.approx(placement.hmax_at_zero(sc.best_z, sc.p1, sc.p2, 1.0).h_max, rel=1e-9)
    assert not sc.best_is_supremum


def test_sensor_whole_link_supremum_where_the_zero_goes_to_infinity():
    sc = placement.sensor_curve(level=0.95, lr_range=(0.0, 2.0), points=81)
    lr_inf = sensor_positions_for_zero(math.inf)[0]
    assert sc.best_lr == pytest.approx(lr_inf, abs=1e-12)
    assert sc.best_is_supremum and math.isinf(sc.best_z)
    assert sc.best_h_max > 0.2
    st = set(sc.status)
    assert {"ok", "imaginary zeros", "parity interlacing fails"} <= st
