"""Robust design over plant sets: the multi-plant NLP, worst-case margins, the validation sample."""

import numpy as np
import pytest

from synth.analysis import delay_margin, peak_sensitivity
from synth.design import DesignSettings, make_parameterization
from synth.design.local import LocalProblem
from synth.design.parameterize import characteristic_frequency
from synth.design.scaling import structural_rational, time_scaled
from synth.lti import as_rational, series
from synth.plants import acrobot


def _normalized(P, w0):
    r = as_rational(P, "plant")
    return time_scaled(structural_rational(r.num, r.den), w0)


def test_multi_plant_local_run_raises_the_worst_case_margin():
    # one NLP over two acrobot sensor positions: shared x and tau, a block per plant
    plants = [acrobot(0.53), acrobot(0.50), acrobot(0.56)]
    w0 = characteristic_frequency(plants[0])
    Pn = [_normalized(P, w0) for P in plants]
    st = DesignSettings(order=3, max_sensitivity=30.0)
    par = make_parameterization(Pn[0], st.structure, st.order, st.strictly_proper, st.eps * w0)
    prob = LocalProblem(Pn, par, st)
    # the paper's controllers stabilize one sensor position only: a phase-one start for all three
    x0, _, _ = prob.phase_one(np.random.default_rng(0))
    assert x0 is not None
    start = prob.evaluate(x0)
    assert start.stable and len(start.plants) == 3
    run = prob.run(x0, 30.0, max_rounds=4, time_limit=120.0)
    best = run.best
    assert best.stable and run.nlp_solves >= 1
    assert best.merit(30.0, st.penalty) >= start.merit(30.0, st.penalty)
    # the worst case, recomputed plant by plant in physical units with the exact analysis
    Cp = time_scaled(par.controller_rational(best.x), 1.0 / w0)
    margins = [delay_margin(series(P, Cp)).margin for P in plants]
    peaks = [peak_sensitivity(series(P, Cp)).peak for P in plants]
    assert best.margin / w0 == pytest.approx(min(margins), rel=1e-7)
    assert best.peak == pytest.approx(max(peaks), rel=1e-7)
    assert [p.margin / w0 for p in best.plants] == pytest.approx(margins, rel=1e-7)
    # a one-plant problem given as a sequence is the single-plant problem
    one = LocalProblem([Pn[0]], par, st).run(x0, 30.0, max_rounds=3, time_limit=120.0)
    ref = LocalProblem(Pn[0], par, st).run(x0, 30.0, max_rounds=3, time_limit=120.0)
    assert np.array_equal(one.best.x, ref.best.x) and one.iterations == ref.iterations
