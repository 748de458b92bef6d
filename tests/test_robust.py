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


import control

from synth.design import design
from synth.errors import InvalidSystemError, NotStronglyStabilizableError
from synth.plantset import uncertain_acrobot

SHORT = dict(order=3, starts=2, max_rounds=4, time_limit=120, start_time_limit=120, seed=3,
             stop_on_convergence=False)


@pytest.mark.slow
def test_robust_design_reports_the_worst_case_and_the_validation_honestly():
    pset = uncertain_acrobot({"lr": [0.525, 0.535]}, lr=0.53)
    res = design(pset, validation_size=6, validation_seed=11, **SHORT)
    assert res.controller is not None and res.worst_margin > 0
    C = res.controller
    # recomputed plant by plant with the exact analysis
    margins = [delay_margin(series(m.plant, C)).margin for m in pset]
    assert res.worst_margin == pytest.approx(min(margins), rel=1e-9)
    assert res.worst_plant == pset.members[int(np.argmin(margins))].label
    assert res.nominal_margin == pytest.approx(margins[0], rel=1e-9)
    if res.status == "verified":
        assert len(res.design.plant_verifications) == len(pset)
        assert res.peak_sensitivity == pytest.approx(max(peak_sensitivity(series(m.plant, C)).peak for m in pset),
                                                     rel=1e-7)
    # the validation sample: drawn afresh with its seed, never a design plant; recompute a few
    val = res.validation
    assert val.available and val.size == 6 and val.seed == 11
    again = uncertain_acrobot({"lr": [0.525, 0.535]}, lr=0.53, sample=6, seed=11, vertices=False).of_kind("sample")
    vm = [delay_margin(series(m.plant, C)).margin for m in again]
    assert list(val.robust.margins) == pytest.approx(vm, rel=1e-9)
    assert val.worst == pytest.approx(min(vm), rel=1e-9)
    d = res.to_dict()
    assert d["worst_margin"] == res.worst_margin and d["validation"]["size"] == 6


def test_a_one_plant_set_is_the_single_plant_design():
    # the two must be equal bit for bit whatever the budget: one start of two rounds
    P = acrobot(0.53)
    kw = dict(SHORT, starts=1, max_rounds=2)
    single = design(P, **kw)
    as_set = design([P], **kw)
    assert as_set.validation.available is False and "no validation sample" in as_set.validation.note
    np.testing.assert_array_equal(single.controller.num[0][0], as_set.controller.num[0][0])
    np.testing.assert_array_equal(single.controller.den[0][0], as_set.controller.den[0][0])
    assert as_set.worst_margin == pytest.approx(single.delay_margin, rel=1e-12)


def test_bad_plant_sets_give_clear_errors():
    with pytest.raises(InvalidSystemError, match="empty"):
        design([])
    # (s - 1) / ((s - 2)(s + 3)): one pole between the real zeros 1 and infinity
    bad = control.tf([1.0, -1.0], [1.0, 1.0, -6.0])
    with pytest.raises(NotStronglyStabilizableError, match="plant 2"):
        design([acrobot(0.53), bad], time_limit=5)
    pset = uncertain_acrobot({"lr": [0.52, 0.54]}, lr=0.53, sample=2, seed=4)
    with pytest.raises(InvalidSystemError, match="seed"):
        design(pset, validation_seed=4, time_limit=5)


@pytest.mark.slow
def test_cli_design_on_a_plant_set_reports_worst_case_and_validation(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    from synth.problems import load

    path = tmp_path / "set.toml"
    path.write_text('name = "narrow"\n[plant]\nfamily = "acrobot"\nlr = 0.53\n'
                    '[plant.uncertain]\nlr = [0.528, 0.532]\n')
    r = subprocess.run([sys.executable, "-m", "synth.cli", "design", str(path), "--starts", "1", "--max-rounds", "3",
                        "--time-limit", "120", "--start-time-limit", "120", "--validation-sample", "4",
                        "--validation-seed", "5", "--json"],
                       capture_output=True, text=True, cwd=str(Path(__file__).resolve().parents[1]))
    assert r.returncode in (0, 1), r.stderr
    out = json.loads(r.stdout)
    assert out["kind"] == "robust design" and out["set_size"] == 3 and out["validation"]["size"] == 4
    num, den = out["design"]["controller"]["num"], out["design"]["controller"]["den"]
    C = control.tf(num, den)
    pset = load(path).plant_set
    margins = [delay_margin(series(m.plant, C)).margin for m in pset]
    assert out["worst_margin"] == pytest.approx(min(margins), rel=1e-7)
    sample = uncertain_acrobot({"lr": [0.528, 0.532]}, lr=0.53, sample=4, seed=5, vertices=False).of_kind("sample")
    assert out["validation"]["worst"] == pytest.approx(min(delay_margin(series(m.plant, C)).margin for m in sample),
                                                       rel=1e-7)


@pytest.mark.slow
def test_pareto_over_a_plant_set_gives_worst_case_margins():
    from synth.pareto import pareto_sweep

    pset = uncertain_acrobot({"lr": [0.528, 0.532]}, lr=0.53)
    res = pareto_sweep(pset, [30.0], order=3, starts=1, max_rounds=3, time_limit=120, start_time_limit=120)
    assert res.plants == 3
    pt = res.points[0]
    assert pt.controller is not None
    margins = [delay_margin(series(m.plant, pt.controller)).margin for m in pset]
    peaks = [peak_sensitivity(series(m.plant, pt.controller)).peak for m in pset]
    assert pt.delay_margin == pytest.approx(min(margins), rel=1e-7)
    assert pt.peak_sensitivity == pytest.approx(max(peaks), rel=1e-7)


@pytest.mark.slow
def test_robust_design_on_the_uncertain_acrobot_box_starts_from_a_set_stabilizing_seed():
    # +-10 % on both masses and lr in [0.50, 0.56]: no paper or nominal seed stabilizes the box,
    # the set-stabilizing seed does, and the set design from it is verified on every vertex
    pset = uncertain_acrobot({"m1": "+-10%", "m2": "+-10%", "lr": [0.50, 0.56]}, lr=0.53)
    res = design(pset, order=3, starts=1, max_rounds=1, time_limit=600, start_time_limit=600,
                 validation_size=5, validation_seed=11)
    assert res.set_seed is not None
    assert res.status == "verified" and res.worst_margin > 0
    C = res.controller
    margins = [delay_margin(series(m.plant, C)).margin for m in pset]
    assert min(margins) > 0
    assert res.worst_margin == pytest.approx(min(margins), rel=1e-9)
    assert res.validation.unstable == 0 and res.validation.worst > 0
    # the nominal design, margin-optimal on lr = 0.53, leaves vertices of the box unstable
    nominal = [delay_margin(series(m.plant, res.nominal_design.controller)) for m in pset]
    assert nominal[0].margin > 0.1
    assert not all(r.stable_at_zero for r in nominal)
    assert res.nominal_margins.worst == 0.0
