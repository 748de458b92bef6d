"""Finite-order controllers from the exact optimal controller."""

import json

import numpy as np
import pytest

from synth.analysis import delay_margin
from synth.lti import series
from synth.optimal import optimal_q
from synth.plants import paper_plant
from synth import reduce as rd
from synth.errors import SynthError


@pytest.fixture(scope="module")
def opt():
    return optimal_q(1.281)


def test_vector_fit_recovers_a_rational_function():
    import control

    G = control.tf([2.0, 3.0, 40.0], [1.0, 3.0, 12.0, 10.0])
    w = np.logspace(-2, 2, 300)
    fit = rd.vector_fit(1j * w, G(1j * w), 3)
    assert fit.max_rel_error < 1e-8
    Gf = fit.tf()
    assert np.max(np.abs(Gf(1j * w) - G(1j * w)) / np.abs(G(1j * w))) < 1e-8
    assert np.allclose(Gf.den[0][0] / Gf.den[0][0][0], G.den[0][0], rtol=1e-6)


def test_reductions_converge_to_the_exact_response(opt):
    errs = []
    for n in (3, 5, 7, 9):
        Cr = rd.reduce_controller(opt, n, "fit").controller
        w = rd.band_grid(rd.DEFAULT_BAND, 400)
        target = rd.target_response(opt, w)
        errs.append(float(np.max(np.abs(Cr(1j * w) - target) / np.abs(target))))
    assert errs[-1] < 1e-6
    assert errs[-1] < errs[1] < errs[0]


def test_fit_beats_balanced_truncation(opt):
    a = rd.reduce_optimal(1.281, [4, 8], "fit", tune=False, opt=opt)
    b = rd.reduce_optimal(1.281, [4, 8], "balred", tune=False, opt=opt)
    for ea, eb in zip(a.entries, b.entries):
        assert ea.fit_error < eb.fit_error


def test_low_order_controller_with_delay_margin(opt):
    res = rd.reduce_optimal(1.281, [3, 4, 5], "fit", opt=opt)
    best = res.best(5)
    assert best is not None and best.order <= 5 and best.stable
    # verified again from the returned coefficients, independently of the result object
    C = best.controller
    assert np.max(np.roots(C.den[0][0]).real) < 0
    dm = delay_margin(series(paper_plant(1.281), C)).margin
    assert dm >= 0.15
    assert dm == pytest.approx(best.delay_margin, rel=1e-9)
    # the raw (untuned) reductions reproduce the paper's observation: stable only on a window below h_max
    e3 = res.entries[0]
    assert not e3.stable_at_zero and e3.intervals and e3.intervals[0][0] > 0.05


def test_seeds_and_json(opt):
    seeds = rd.seeds_for_design(1.281, orders=[3, 4], opt=opt)
    assert seeds and all(len(s.den[0][0]) - 1 <= 4 for s in seeds)
    d = rd.reduce_optimal(1.281, [3], opt=opt).to_dict()
    from synth.cli._common import to_jsonable

    text = json.dumps(to_jsonable(d))
    e = json.loads(text)["entries"][0]
    assert {"order", "controller", "delay_margin", "peak_sensitivity", "stable", "controller_stable",
            "intervals"} <= set(e)
    assert set(e["controller"]) == {"num", "den", "ko"}
    assert (e["peak_sensitivity"] is None) == (not e["stable"])  # null norm exactly when unstable


def test_cli_json(capsys):
    from synth.cli import main

    assert main(["reduce", "--orders", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    e = out["entries"][0]
    assert e["order"] == 3 and len(e["controller"]["den"]) == 4 and e["controller"]["ko"] == out["ko"]
    assert out["allpass_residual"] < 1e-6
    assert main(["reduce", "--orders", "0:2"]) == 2


def test_reduce_controller_returns_a_frozen_result(opt):
    import dataclasses

    r = rd.reduce_controller(opt, 4, "fit")
    assert r.status == "ok" and r.order == 4 and r.requested_order == 4
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.method = "pade"
    # no Padé controller has as few as 2 states: unavailable, with the reason (the Padé-1 order)
    u = rd.reduce_controller(opt, 2, "pade")
    full = rd.pade_controller(opt, 1).nstates
    assert u.controller is None and u.status == "unavailable" and f"{full} states" in u.reason and full > 2
    with pytest.raises(SynthError):
        rd.reduce_controller(opt, 4, "fit", structure="eq3")
