"""Tuning goals: exact verifiers against closed forms and dense grids, parsing, floors, designs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synth.cli import main
from synth.design import DesignSettings
from synth.design.feasibility import check_goal_floors
from synth.design.goals import (GOAL_KEYS, LoopFigures, MaxComplementarySensitivity, MaxControllerBandwidth,
                                MaxControllerGain, MaxControlSensitivity, MaxSensitivity, MinGainMargin,
                                MinPhaseMargin, RollOff, WeightedBound, goals_from_table, goals_to_table,
                                quadratic_in_disk, sup_magnitude)
from synth.errors import InfeasibleError, InvalidSystemError
from synth.lti import Rational, as_rational

# P = 1/(s - 1), C = 2: L = 2/(s - 1), closed loop s + 1.  Closed forms:
# S = (s - 1)/(s + 1) (all-pass: |S| = 1), T = 2/(s + 1) (||T|| = 2 at w = 0),
# KS = 2 (s - 1)/(s + 1) (||KS|| = 2), ||C|| = 2, |L(jw)| = 2 / sqrt(1 + w^2),
# gain crossover at w = sqrt(3) with phase margin 60 degrees (minus w h in radians with a delay h),
# phase crossover at w = 0 with L(0) = -2: stable for every gain in (1/2, inf), so the gain margin is 2.
P1 = Rational(np.array([1.0]), np.array([1.0, -1.0]))
C1 = Rational(np.array([2.0]), np.array([1.0]))


def figs(C=C1, P=P1):
    return LoopFigures(P, C)


def test_norm_goals_closed_form():
    f = figs()
    assert MaxSensitivity(1.5).value(f) == pytest.approx(1.0, rel=1e-9)
    assert MaxComplementarySensitivity(3).value(f) == pytest.approx(2.0, rel=1e-9)
    assert MaxControlSensitivity(3).value(f) == pytest.approx(2.0, rel=1e-9)
    assert MaxControllerGain(3).value(f) == pytest.approx(2.0, rel=1e-12)
    chk = MaxControlSensitivity(2.0).check(f)
    assert chk.met and chk.active
    assert not MaxControlSensitivity(1.99).check(f).met


def test_margin_goals_closed_form():
    f = figs()
    assert MinPhaseMargin(30).value(f) == pytest.approx(60.0, abs=1e-7)
    h = 0.1
    assert MinPhaseMargin(10, delay=h).value(f) == pytest.approx(60.0 - math.degrees(math.sqrt(3) * h), abs=1e-6)
    assert MinGainMargin(1.5).value(f) == pytest.approx(2.0, rel=1e-9)
    assert MinGainMargin(1.5).check(f).met and not MinGainMargin(2.5).check(f).met


def test_rolloff_closed_form_and_resonance():
    f = figs()
    assert RollOff(3.0, 0.7).value(f) == pytest.approx(2 / math.sqrt(10), rel=1e-12)
    assert RollOff(3.0, 0.7).check(f).met and not RollOff(3.0, 0.6).check(f).met
    # a resonance far above the band edge: |G| peak 1 / (2 zeta wn^2 sqrt(1 - zeta^2))
    zeta, wn = 5e-4, 10.0
    G = Rational(np.array([1.0]), np.array([1.0, 2 * zeta * wn, wn * wn]))
    peak = 1 / (2 * zeta * wn * wn * math.sqrt(1 - zeta * zeta))
    assert sup_magnitude(G, 5.0)[0] == pytest.approx(peak, rel=1e-9)
    assert sup_magnitude(G, 20.0)[0] == pytest.approx(abs(1 / complex(wn * wn - 400, 2 * zeta * wn * 20)), rel=1e-12)


def test_weighted_closed_form_and_dense_grid():
    f = figs()
    # W T with W = 1/(s + 1): 2/(s + 1)^2, peak 2 at w = 0
    assert WeightedBound("T", (1.0,), (1.0, 1.0)).value(f) == pytest.approx(2.0, rel=1e-9)
    # 0.5 L = 1/(s - 1): peak 1 at w = 0, exactly on the bound: met and active
    chk = WeightedBound("L", (0.5,), (1.0,)).check(f)
    assert chk.value == pytest.approx(1.0, rel=1e-12) and chk.met and chk.active
    # the paper's C3 at z = 1.281 with a high-pass weight on S: against a dense grid
    from synth.problems import load

    prob = load("problems/c3.toml")
    P, C = as_rational(prob.plant), as_rational(prob.controller)
    g = WeightedBound("KS", (1.0, 0.0), (1.0, 50.0))
    v = g.value(LoopFigures(P, C))
    w = np.logspace(-3, 7, 200_001)
    L = P.freqresp(w) * C.freqresp(w)
    grid = np.max(np.abs(1j * w / (1j * w + 50) * C.freqresp(w) / (1 + L)))
    assert grid <= v * (1 + 1e-9) and v <= grid * (1 + 1e-4)
    # S of C3 against loop_norms (a second method: a realization of the interconnection)
    assert WeightedBound("S").value(LoopFigures(P, C)) == pytest.approx(
        MaxSensitivity(1000).value(LoopFigures(P, C)), rel=1e-8)


def test_bandwidth_goal_and_disk_test():
    C = Rational(np.array([1.0, 3.0]), np.polymul([1.0, 40.0], [1.0, 2.0, 400.0]))  # poles 40 and |.| = 20
    f = figs(C=C)
    assert MaxControllerBandwidth(40.0).value(f) == pytest.approx(40.0, rel=1e-12)
    assert MaxControllerBandwidth(40.0).check(f).met and not MaxControllerBandwidth(39.0).check(f).met
    rng = np.random.default_rng(3)
    for _ in range(2000):
        a, b, R = np.exp(rng.uniform(-3, 3, 3))
        roots = np.roots([1.0, a, b])
        assert quadratic_in_disk(a, b, R) == bool(np.max(np.abs(roots)) <= R * (1 + 1e-12)) or \
            abs(np.max(np.abs(roots)) - R) < 1e-9 * R


def test_table_round_trip_and_validation():
    table = {"max_sensitivity": 13, "max_control_sensitivity": 1e3, "rolloff": {"frequency": 100, "gain": 0.5},
             "min_phase_margin": 30, "nominal_delay": 0.05,
             "weighted": [{"signal": "T", "num": [1, 0], "den": [1, 100]}]}
    goals = goals_from_table(table)
    assert goals_from_table(goals_to_table(goals)) == goals
    st = DesignSettings.from_mapping({"goals": table})
    assert st.sensitivity_bound == 13
    assert DesignSettings.from_mapping(st.to_dict()).goals == st.goals
    assert DesignSettings(max_sensitivity=20, goals=(MaxSensitivity(13),)).sensitivity_bound == 13
    assert set(goals_to_table(goals)) <= set(GOAL_KEYS)
    for bad, frag in [({"colour": 1}, "unknown goal"), ({"max_control_sensitivity": -1}, "MaxControlSensitivity"),
                      ({"rolloff": {"frequency": 1}}, "RollOff"), ({"min_gain_margin": 1.0}, "MinGainMargin"),
                      ({"weighted": [{"signal": "S", "den": [1, -2]}]}, "Hurwitz"),
                      ({"nominal_delay": 1.0}, "nominal_delay")]:
        with pytest.raises(InvalidSystemError, match=frag):
            goals_from_table(bad)
    with pytest.raises(InvalidSystemError, match="goal RollOff: 'gain'"):
        RollOff(1.0, math.nan)


def test_floors_refuse_before_work():
    # Glover's floor of 1/(s - 1) is 2 (the K S of C = 2 reaches it), T's floor is 1
    with pytest.raises(InfeasibleError, match="floor 2"):
        check_goal_floors(P1, (MaxControlSensitivity(1.9),))
    check_goal_floors(P1, (MaxControlSensitivity(2.1),))
    with pytest.raises(InfeasibleError, match="MaxComplementarySensitivity|max_complementary"):
        check_goal_floors(P1, (MaxComplementarySensitivity(0.99),))
    with pytest.raises(InfeasibleError):
        check_goal_floors(P1, (WeightedBound("KS", (1.0,), (1.0,)),))  # ||KS|| <= 1 < 2


def test_cli_infeasible_goal_exits_3(capsys):
    code = main(["design", "problems/design_z1281_M20.toml", "--max-control-sensitivity", "100"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3 and len(err) == 1 and "Glover" in err[0] and "503.5" in err[0]


@pytest.mark.slow
def test_short_design_meets_a_control_sensitivity_bound():
    from synth.design import design, verify_controller
    from synth.plants import paper_plant

    P = paper_plant(1.281)
    # short: 150 IPOPT iterations per start (exactly reproducible), for the design without the
    # effort goal and for the one with it
    res = design(P, order=2, max_sensitivity=20, goals=(MaxControlSensitivity(5e4),), starts=1,
                 max_rounds=25, start_iteration_limit=150)
    assert res.status == "verified", res.reason
    ks = res.figures.control_sensitivity
    assert ks <= 5e4 * (1 + 1e-9)
    # re-verified independently on a dense grid
    Pr, Cr = as_rational(P), as_rational(res.controller)
    w = np.logspace(-3, 8, 100_001)
    grid = np.max(np.abs(Cr.freqresp(w) / (1 + Pr.freqresp(w) * Cr.freqresp(w))))
    assert grid <= ks * (1 + 1e-9)
    ver = verify_controller(P, res.controller, 20, goals=(MaxControlSensitivity(5e4),))
    assert ver.verified and ver.figures.goals[0].met


@pytest.mark.slow
def test_front_with_two_varied_goals_every_point_reverified():
    from synth.design import verify_controller
    from synth.pareto_vary import dominates, vary_sweep
    from synth.plants import paper_plant

    P = paper_plant(1.281)
    # 150 IPOPT iterations per start (exactly reproducible; the CPU caps do not bind)
    st = DesignSettings(order=2, starts=1, max_rounds=6, start_iteration_limit=150)
    res = vary_sweep(P, [("max_sensitivity", [15.0, 30.0]), ("max_control_sensitivity", [3e4, 1e5])], st)
    assert len(res.points) == 4
    assert any(p.verified for p in res.points)
    for p in res.points:
        if not p.verified:
            continue
        goals = (MaxControlSensitivity(p.levels["max_control_sensitivity"]),)
        ctrl = (p.controller["num"], p.controller["den"])
        ver = verify_controller(P, ctrl, p.levels["max_sensitivity"], goals=goals)
        assert ver.verified, ver.reason
        assert ver.delay_margin == pytest.approx(p.delay_margin, rel=1e-9)
        assert p.values["max_sensitivity"] <= p.levels["max_sensitivity"] * (1 + 1e-9)
        assert p.values["max_control_sensitivity"] == pytest.approx(ver.figures.control_sensitivity, rel=1e-9)
    keys = res.keys
    for p in res.front:
        assert p.verified and not any(dominates(q, p, keys) for q in res.points if q.verified and q is not p)
    for p in res.points:
        if p.verified and p not in res.front:
            assert any(dominates(q, p, keys) for q in res.front)


@pytest.mark.slow
def test_minimize_control_sensitivity_subject_to_a_margin():
    from synth.design import design, verify_controller
    from synth.limits import control_sensitivity_floor
    from synth.plants import paper_plant

    P = paper_plant(1.281)
    # 5 rounds of 300 IPOPT iterations per step (exactly reproducible): ||KS|| 7.9e6 -> 62431 -> 3364.5
    # (10 rounds: 3791.2; the steps' results need not be monotone in the budget, each is re-verified)
    res = design(P, order=2, objective="ks", min_delay_margin=0.05, objective_steps=2, starts=1,
                 max_rounds=5, start_iteration_limit=300)
    tried = res.stats["objective"]
    assert tried[0]["bound"] is None and len(tried) >= 2
    assert res.status == "verified", res.reason
    ks = res.figures.control_sensitivity
    assert res.delay_margin >= 0.05
    assert control_sensitivity_floor(P).floor <= ks <= tried[0]["value"] * (1 + 1e-9)
    assert min(t["value"] for t in tried if t["meets"]) == pytest.approx(ks, rel=1e-12)
    ver = verify_controller(P, res.controller, goals=(MaxControlSensitivity(ks * (1 + 1e-9)),))
    assert ver.verified and ver.delay_margin == pytest.approx(res.delay_margin, rel=1e-9)


@pytest.mark.slow
def test_gain_margin_rows_make_a_design_meet_the_margin_exactly():
    # P = 1/(s - 1), order 1: without the goal the optimum has L(0) = -1.0003 (gain margin about 1);
    # with min_gain_margin = 2 the NLP's rows at the phase crossover w = 0 must raise |L(0)| to 2
    from synth.design import design

    free = design(P1, order=1, starts=3, time_limit=30, start_time_limit=10, max_rounds=30)
    assert min(max(g, 1 / g) for g in free.figures.gain_margins) < 1.01
    res = design(P1, order=1, goals=(MinGainMargin(2.0),), starts=3, time_limit=30, start_time_limit=10,
                 max_rounds=30)
    assert res.status == "verified", res.reason
    chk = res.figures.goals[0]
    assert chk.met and chk.active and 2.0 <= chk.value <= 2.0 * (1 + 1e-3)
    # independently: the closed loop den + k num is Hurwitz for k just above 1/2 and not just below
    C = as_rational(res.controller)
    gm = chk.value

    def hurwitz(k):
        phi = np.polyadd(np.polymul(P1.den, C.den), k * np.polymul(P1.num, C.num))
        return bool(np.all(np.roots(phi).real < 0))

    assert hurwitz(1 / gm * (1 + 1e-6)) and hurwitz(1.0) and not hurwitz(1 / gm * (1 - 1e-6))
    assert res.delay_margin < free.delay_margin


@pytest.mark.slow
def test_gain_margin_rows_track_a_phase_crossover_above_zero():
    # order 2 on the paper plant: the margins of the M = 13 design are about 1.08 at w = 0 and at
    # 1.6 rad/s; the rows of both crossovers (one tracked frequency) must lift both to 1.2
    from synth.design import design, verify_controller
    from synth.plants import paper_plant

    P = paper_plant(1.281)
    goal = MinGainMargin(1.2)
    res = design(P, order=2, max_sensitivity=13, goals=(goal,), starts=2, time_limit=40, start_time_limit=20,
                 max_rounds=25)
    assert res.status == "verified", res.reason
    assert min(max(g, 1 / g) for g in res.figures.gain_margins) >= 1.2
    from synth.analysis import margins

    m = margins(
        Rational(np.polymul(as_rational(P).num, as_rational(res.controller).num),
                 np.polymul(as_rational(P).den, as_rational(res.controller).den)))
    assert any(w > 0 for w in m.phase_crossover_frequencies) and min(max(g, 1 / g) for g in m.gain_margins) >= 1.2
    ver = verify_controller(P, res.controller, 13, goals=(goal,))
    assert ver.verified and ver.figures.goals[0].met


def test_moved_pole_controllers_keep_low_frequencies_and_divide_the_high_frequency_gain():
    from synth.design.goal_seeds import moved_pole_controllers

    # C = 1e6 (s + 1)(s + 3) / ((s + 2)(s + 1e3)(s + 1e4)): |C(inf)| is 0 (strictly proper), so add a zero
    num = 1e6 * np.poly([-1.0, -3.0, -5.0])
    den = np.poly([-2.0, -1e3, -1e4])
    C = Rational(num, den)
    cands = moved_pole_controllers(C)
    assert {k for k, _, _ in cands} == {1, 2}
    for k, q, Cq in cands:
        moved = [1e4, 1e3][:k]
        factor = np.prod([q / p for p in moved])
        assert Cq.num[0] / Cq.den[0] == pytest.approx(1e6 * factor, rel=1e-12)  # |C(inf)| times the factor
        poles = np.sort(np.abs(np.roots(Cq.den)))
        kept = np.sort(np.array([2.0, 1e3, 1e4][: 3 - k]))
        assert np.allclose(poles[: 3 - k], kept, rtol=1e-9) and np.allclose(poles[3 - k:], q, rtol=1e-6)
        # below the cut the response is the same: |C_q / C - 1| <= a few (w / q)
        w = np.array([1e-2, 1e-1]) * min(q, 2.0)
        ratio = Cq.freqresp(w) / C.freqresp(w)
        assert np.all(np.abs(ratio - 1) <= 3 * k * w / q)


def test_one_norm_alone_equals_the_full_computation():
    from synth.analysis import loop_norms
    from synth.plants import paper_plant
    from synth.problems import load

    P, C = paper_plant(1.281), load("problems/c3.toml").controller
    full = loop_norms(P, C)
    for name in ("sensitivity", "complementary_sensitivity", "control_sensitivity", "controller"):
        alone = loop_norms(P, C, only=(name,))
        assert getattr(alone, name) == getattr(full, name)
        assert all(math.isnan(getattr(alone, o)) for o in ("sensitivity", "complementary_sensitivity",
                                                           "control_sensitivity", "controller") if o != name)
    # the goals' figure is the same number, whether every norm is known or not
    f = LoopFigures(as_rational(P), as_rational(C))
    assert MaxControlSensitivity(1e9).value(f) == full.control_sensitivity
    f.norms()
    assert MaxComplementarySensitivity(1e9).value(f) == full.complementary_sensitivity
