"""Which candidate a design reports: the largest verified margin among those that could have it.

The engine ranks its candidates by its own exact figures (normalized time);
the verification recomputes them in the plant's time unit.  The two agree
except where ``|L(jw)|`` touches 1 to round-off: then one can count a
crossover pair that the other does not see.  The acrobot with the sensor at
``l_r = 0.53`` under ``||S|| <= 20`` gave such a pair of candidates: the
engine's best (0.2105074 s) verifies at 0.1919790 s (a touch at 9.2757 rad/s
where ``|L|`` comes within 3e-15 of 1), the next (0.2105037 s) verifies at its
engine figure.  The design used to report the first verified candidate.  Since
the analysis decides such touches in exact arithmetic (``synth.core.exact``)
the first one verifies at its engine figure too (in exact arithmetic ``|L|``
stays below 1 there); ``choose_verified`` stays for any other disagreement.
"""

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from synth.design import verify_controller
from synth.design.solver import CHOICE_TOL, choose_verified
from synth.lti import Rational
from synth.problems import load

ROOT = Path(__file__).resolve().parents[1]

# the two candidates of that design (physical controllers, coefficients as the engine produced them)
C_TOUCH = Rational(np.array([-44227127316.765015, -699177428386.559, -3515741647401.0576, -6441124190743.302]),
                   np.array([1.0, 504244.6980857162, 63409460313.84171, 94959583317.30199]))
C_CLEAN = Rational(np.array([-44205505397.74219, -699639497900.2057, -3516573862251.961, -6449400525018.007]),
                   np.array([1.0, 504408.5513360414, 63452823428.58797, 95089536930.12778]))


def _candidates(engine_margins, verified):
    """Fake ``found`` entries (engine margins in s, w0 = 1) and their verifications."""
    found = [(SimpleNamespace(margin=m, i=i), f"start {i + 1}", (0.0, 0.0)) for i, m in enumerate(engine_margins)]
    calls = []

    def verify(ev):
        calls.append(ev.i)
        ok, margin = verified[ev.i]
        return f"C{ev.i}", (SimpleNamespace(verified=ok, delay_margin=margin),)

    return found, verify, (lambda ev: (1.0, ev.margin)), calls


def test_a_lower_verified_margin_does_not_hide_a_better_candidate():
    found, verify, merit, calls = _candidates([0.30, 0.29, 0.20], [(True, 0.25), (True, 0.29), (True, 0.20)])
    C, vers, name, _ = choose_verified(found, verify, merit, 1.0)
    assert (C, name, vers[0].delay_margin) == ("C1", "start 2", 0.29)
    assert calls == [0, 1]  # the third cannot beat 0.29: not verified


def test_agreeing_figures_cost_one_verification():
    found, verify, merit, calls = _candidates([0.30, 0.30 * (1 - 1e-12), 0.2], [(True, 0.30), (True, 0.30), (True, 0.2)])
    C, _, _, _ = choose_verified(found, verify, merit, 1.0)
    assert C == "C0" and calls == [0]


def test_failed_verification_and_none_verified():
    found, verify, merit, calls = _candidates([0.30, 0.28], [(False, 0.31), (True, 0.28)])
    assert choose_verified(found, verify, merit, 1.0)[0] == "C1"
    found, verify, merit, calls = _candidates([0.30, 0.28], [(False, 0.31), (False, 0.28)])
    assert choose_verified(found, verify, merit, 1.0)[0] == "C0"  # the first, reported as unverified
    assert calls == [0, 1]


def test_round_off_differences_do_not_swap_candidates():
    # the second verifies higher than the first by less than CHOICE_TOL: the first stays
    m = 0.25
    found, verify, merit, calls = _candidates([0.30, 0.29], [(True, m), (True, m * (1 + CHOICE_TOL / 2))])
    assert choose_verified(found, verify, merit, 1.0)[0] == "C0"


def test_engine_units_are_divided_by_w0():
    # engine margins in units of 1/w0 (w0 = 2): 0.58 / 2 = 0.29 s beats the verified 0.25 s
    found, verify, merit, calls = _candidates([0.60, 0.58], [(True, 0.25), (True, 0.29)])
    assert choose_verified(found, verify, merit, 2.0)[0] == "C1"
    found, verify, merit, calls = _candidates([0.60, 0.48], [(True, 0.25), (True, 0.24)])
    assert choose_verified(found, verify, merit, 2.0)[0] == "C0" and calls == [0]


def _grid_margin(P, C, points=2_000_001):
    """Independent: gain crossovers from sign changes of log|L| on a log grid, then the
    smallest delay that turns one onto -1 (the loop is stable at zero delay)."""
    num = np.polymul(P.num, C.num)
    den = np.polymul(P.den, C.den)
    w = np.logspace(-3, 7, points)
    g = np.log(np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w)))
    taus = []
    for i in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:])):
        wc = w[i] * (w[i + 1] / w[i]) ** (g[i] / (g[i] - g[i + 1]))
        ph = np.angle(np.polyval(num, 1j * wc) / np.polyval(den, 1j * wc))
        taus.append(np.mod(ph + np.pi, 2 * np.pi) / wc)
    return min(taus)


@pytest.fixture(scope="module")
def lr053():
    from synth.lti import as_rational
    return as_rational(load(ROOT / "problems" / "acrobot_lr053.toml").plant)


def test_the_acrobot_pair(lr053):
    touch = verify_controller(lr053, C_TOUCH, 20.0)
    clean = verify_controller(lr053, C_CLEAN, 20.0)
    assert touch.verified and clean.verified
    # the touch is decided exactly (no crossover there): one stability interval up to the engine's figure
    assert touch.delay_margin == pytest.approx(0.2105074, abs=1e-6)
    assert len(touch.intervals) == 1
    # the clean candidate's margin by a second method
    assert clean.delay_margin == pytest.approx(_grid_margin(lr053, C_CLEAN), rel=1e-7)
    assert clean.delay_margin == pytest.approx(0.2105037, abs=1e-6)
    # the engine ranked the touching one first (its figure 0.2105074 s), and it verifies at it
    found = [(SimpleNamespace(C=C_TOUCH, margin=0.21050742949), "homotopy", (0.0, 0.0)),
             (SimpleNamespace(C=C_CLEAN, margin=0.21050374499), "reduction order 2", (0.0, 0.0))]
    calls = []

    def verify(ev):
        calls.append(ev)
        return ev.C, (verify_controller(lr053, ev.C, 20.0),)

    C, vers, name, _ = choose_verified(found, verify, lambda ev: (1.0, ev.margin), 1.0)
    assert name == "homotopy" and vers[0].delay_margin == touch.delay_margin
    assert len(calls) == 1  # the second could not beat the first's verified margin


@pytest.mark.parametrize("alpha", [1.0, 100.0, 0.01, 3.0])
def test_the_touch_reads_the_same_in_every_time_unit(lr053, alpha):
    """The float evaluation splits the touch at 9.2757 rad/s into a crossover pair 1.4e-5 rad/s
    apart; the exact decision removes it at every time unit (it used to count at scale 1 only)."""
    from synth.design.scaling import loop_of, time_scaled
    from synth.loop import as_loop

    P, C = time_scaled(lr053, 1.0 / alpha), time_scaled(C_TOUCH, 1.0 / alpha)
    found = as_loop(loop_of(P, C)).level_crossings() * alpha
    assert np.sum(np.abs(found - 9.27574) < 1e-3) in (0, 2)        # what the floats see, unit by unit
    if alpha == 1.0:
        assert np.sum(np.abs(found - 9.27574) < 1e-3) == 2         # the split pair the exact test removes
    v = verify_controller(P, C, 20.0)
    assert v.verified and len(v.intervals) == 1
    assert v.delay_margin * alpha == pytest.approx(0.21050743, rel=1e-7)
