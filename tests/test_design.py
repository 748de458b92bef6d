"""Design engine: known answers, paper structure, exact re-verification, infeasible bounds."""

import json
import math
import subprocess
import sys

import control
import numpy as np
import pytest

from synth.analysis import delay_margin, peak_sensitivity, stability_intervals
from synth.design import design, make_parameterization, paper_seeds, verify_controller
from synth.errors import InfeasibleError
from synth.lti import series
from synth.plants import paper_plant

P1281 = paper_plant(1.281)


def _reverify(plant, res, M=None):
    """Independent re-check of a verified result with the exact analysis."""
    C = res.controller
    assert np.all(np.roots(C.den[0][0]).real < 0), "controller must be stable"
    L = series(plant, C)
    dm = delay_margin(L)
    assert dm.stable_at_zero
    assert dm.margin == pytest.approx(res.delay_margin, rel=1e-9)
    ivs = stability_intervals(L, 1.5 * dm.margin)
    assert ivs.intervals[0].lower == 0.0
    assert ivs.intervals[0].upper == pytest.approx(dm.margin, rel=1e-9)
    assert ivs.is_stable(0.99 * dm.margin) and not ivs.is_stable(1.01 * dm.margin)
    ps = peak_sensitivity(L)
    assert ps.peak == pytest.approx(res.peak_sensitivity, rel=1e-9)
    if M is not None:
        assert ps.peak <= M * (1 + 1e-9)


def test_parameterizations_reproduce_c3():
    C3 = paper_seeds(P1281)[0][1]
    w = np.logspace(-2, 4, 50)
    ref = C3(1j * w)
    for structure, order in (("general", 3), ("paper", 1)):
        par = make_parameterization(P1281, structure, order)
        x = par.from_controller(C3)
        assert x is not None
        C = par.controller(x)
        assert np.allclose(C(1j * w), ref, rtol=1e-5), structure
        assert par.controller_order == 3


def test_first_order_plant_bracket():
    # P = 1/(s - 1): a constant gain k > 1 gives DM = atan(w)/w, w = sqrt(k^2 - 1) -> 1 as k -> 1;
    # no LTI controller exceeds 2/a = 2 (Middleton and Miller).  A stable first-order controller
    # must land in [0.95, 2).
    P = control.tf([1.0], [1.0, -1.0])
    res = design(P, order=1, structure="general", starts=2, seed=1, time_limit=20)
    assert res.status == "verified"
    assert 0.95 <= res.delay_margin < 2.0
    _reverify(P, res)


def test_paper_structure_reaches_016():
    res = design(P1281, order=1, structure="paper", starts=1, time_limit=20)
    assert res.status == "verified"
    assert res.delay_margin >= 0.16
    _reverify(P1281, res)


def test_general_order3_no_bound_beats_paper():
    res = design(P1281, order=3, structure="general", starts=1, time_limit=20)
    assert res.status == "verified"
    assert res.delay_margin >= 0.20
    _reverify(P1281, res)
    d = json.loads(json.dumps(res.to_dict(), default=float))
    assert d["ko"] == 1.0 and len(d["controller"]["den"]) == 4


def test_bound_13_reaches_target_and_verifies():
    # issue-5 target at ||S|| <= 13 (>= 0.19); one start (the Nevanlinna-Pick controller,
    # ||S|| = 5.68, margin 0.017) must climb along the bound, which must hold exactly
    res = design(P1281, order=3, max_sensitivity=13.0, starts=1, time_limit=40, start_time_limit=40)
    assert res.status == "verified"
    assert res.best_seed == "Nevanlinna-Pick"
    assert res.peak_sensitivity <= 13.0
    assert res.peak_sensitivity > 12.9  # the bound is active at the optimum
    assert res.delay_margin >= 0.19
    _reverify(P1281, res, 13.0)


def test_level_frequencies_and_narrow_peaks():
    # S = den / (den + num) of a loop with a lightly damped resonance: the level crossings must
    # satisfy |S| = level (checked by evaluating S), and the peak finder must find the Hamiltonian
    # peak although the grid is far too coarse to resolve it
    from synth.design.refine import level_frequencies, sensitivity_peaks

    P = control.tf([1.0], [1.0, 0.002, 1.0])  # resonance at 1 rad/s, relative width 1e-3
    C = control.tf([0.05], [1.0])
    L = series(P, C)
    num, den = L.num[0][0], L.den[0][0]  # series returns a control.TransferFunction
    S = lambda w: np.abs(np.polyval(den, 1j * w) / np.polyval(np.polyadd(den, num), 1j * w))
    ps = peak_sensitivity(L)
    level = 0.5 * ps.peak
    wl = level_frequencies(num, den, level)
    assert len(wl) == 2
    assert np.allclose(S(wl), level, rtol=1e-8)
    grid = np.logspace(-2, 2, 41)  # 10 points per decade: misses the resonance
    assert S(grid).max() < 0.5 * ps.peak
    pk = sensitivity_peaks(S, grid, level, list(wl))
    assert len(pk) == 1
    assert pk[0][1] == pytest.approx(ps.peak, rel=1e-8)
    assert pk[0][0] == pytest.approx(ps.frequency, rel=1e-6)


def test_infeasible_bound_raises():
    with pytest.raises(InfeasibleError, match="Nevanlinna-Pick"):
        design(P1281, max_sensitivity=5.5)


def test_verify_controller_flags_violations():
    C3 = paper_seeds(P1281)[0][1]
    v = verify_controller(P1281, C3, max_sensitivity=100.0)
    assert not v.verified and "exceeds" in v.reason
    assert v.delay_margin == pytest.approx(0.1602, abs=5e-5)


def test_cli_infeasible_exit_3(tmp_path):
    r = subprocess.run([sys.executable, "-m", "synth.cli", "design", "problems/design_z1281_M20.toml",
                        "--max-sensitivity", "5"], capture_output=True, text=True,
                       cwd=str(__import__("pathlib").Path(__file__).resolve().parents[1]))
    assert r.returncode == 3  # InfeasibleError: exit status 3 (2 is bad input)
    assert "Nevanlinna-Pick" in r.stderr
