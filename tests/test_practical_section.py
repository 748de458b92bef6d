"""The report's practical section: every effort-bounded design meets its bound, checked independently."""

from __future__ import annotations

import numpy as np
import pytest

from synth.lti import Rational, as_rational
from synth.plants import paper_plant


@pytest.mark.slow
def test_practical_section_designs_meet_their_bounds(tmp_path):
    from synth.analysis import delay_margin
    from synth.report.base import ReportContext
    from synth.report.practical_section import KS_BOUNDS, M, build

    res = build(ReportContext(out_dir=tmp_path))
    assert (tmp_path / res.figures[0]).stat().st_size > 0
    loops = res.numbers["loops"]
    assert loops[0]["label"] == "paper C3" and loops[0]["delay_margin"] == pytest.approx(0.1602, abs=1e-4)
    bounded = [lp for lp in loops if "KS" in lp["label"]]
    assert len(bounded) == len(KS_BOUNDS)
    P = as_rational(paper_plant(1.281))
    w = np.logspace(-3, 7, 200_001)
    unbounded = loops[1]["delay_margin"]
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
        assert 0 < dm < unbounded
    # tighter effort, smaller margin (each design is a short continuation of the same seed)
    margins = [lp["delay_margin"] for lp in bounded]
    assert margins == sorted(margins, reverse=True)
