"""The report's practical section: every effort-bounded design meets its bound, checked independently."""

from __future__ import annotations

import numpy as np
import pytest

from synth.lti import Rational, as_rational
from synth.plants import paper_plant


@pytest.mark.slow
def test_effort_bounded_designs_meet_their_bounds():
    from design_memo import paper_order3

    from synth.analysis import delay_margin
    from synth.report.practical_section import M, effort_bounded_designs

    plant = paper_plant(1.281)
    # a cheap seed (one start, 500 IPOPT iterations: 0.1934 s) stands in for the report's sweep point
    # (design_memo: the design test_limits.py::test_designed_controller_below_the_ceiling[13.0] checks,
    # computed once per run)
    seed = paper_order3(M)
    assert seed.controller is not None and seed.peak_sensitivity <= M * (1 + 1e-9)
    KS_BOUNDS = (1e4, 1000.0)
    loops = effort_bounded_designs(plant, seed.controller, KS_BOUNDS)
    bounded = [{"verified": ver.verified, "controller": {"num": as_rational(C).num, "den": as_rational(C).den},
                "control_sensitivity": ver.figures.control_sensitivity, "sensitivity": ver.figures.sensitivity,
                "controller_high_frequency_gain": ver.figures.controller_high_frequency_gain,
                "delay_margin": ver.figures.delay_margin} for _, C, ver in loops]
    assert len(bounded) == len(KS_BOUNDS)
    from limits_memo import ceiling as joint_ceiling  # (13, 1000) is test_limits.py's too: computed once per run

    P = as_rational(paper_plant(1.281))
    w = np.logspace(-3, 7, 200_001)
    for lp, K in zip(bounded, KS_BOUNDS):
        assert lp["verified"]
        C = Rational(np.array(lp["controller"]["num"]), np.array(lp["controller"]["den"]))
        L = P.freqresp(w) * C.freqresp(w)
        # dense grid: |KS| and |S| never above the exact norms, which meet the bounds
        assert np.max(np.abs(C.freqresp(w) / (1 + L))) <= lp["control_sensitivity"] * (1 + 1e-9) <= K * (1 + 1e-9)
        assert np.max(np.abs(1 / (1 + L))) <= lp["sensitivity"] * (1 + 1e-9) <= M * (1 + 1e-9)
        # |C(inf)| from the coefficients, and the margin by the analysis module from the coefficients
        assert abs(C.num[0] / C.den[0]) == pytest.approx(lp["controller_high_frequency_gain"], rel=1e-9)
        dm = delay_margin(Rational(np.polymul(P.num, C.num), np.polymul(P.den, C.den))).margin
        assert dm == pytest.approx(lp["delay_margin"], rel=1e-9)
        # no controller meeting both bounds does better than the certified joint ceiling under
        # them (the seed is a truncated design, so a continuation may end above it)
        ceiling = joint_ceiling(paper_plant(1.281), max_sensitivity=M, max_control_sensitivity=K).ceiling
        assert 0 < dm <= ceiling
    # tighter effort, smaller margin (each design is a short continuation of the same seed)
    margins = [lp["delay_margin"] for lp in bounded]
    assert margins == sorted(margins, reverse=True)
