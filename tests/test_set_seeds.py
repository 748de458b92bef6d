"""Seeds that stabilize every plant of a set (synth.design.set_seeds)."""

import control
import numpy as np
import pytest

from synth.analysis import closed_loop_poles, delay_margin
from synth.design.seeds import paper_seeds
from synth.design.set_seeds import set_stability_score, set_stabilizing_seed
from synth.lti import as_rational, series
from synth.plantset import uncertain_acrobot

BOX = {"m1": "+-10%", "m2": "+-10%", "lr": [0.50, 0.56]}


def _candidates(pset):
    return [(f"{n} for {m.label}", C) for m in pset.members for n, C in paper_seeds(m.plant)]


def _stable_on_all(pset, C):
    return all(np.max(closed_loop_poles(series(m.plant, C)).real) < 0 for m in pset)


@pytest.fixture(scope="module")
def box():
    return uncertain_acrobot(BOX, lr=0.53)


@pytest.fixture(scope="module")
def box_seed(box):
    return set_stabilizing_seed(box.plants, _candidates(box))


def test_no_paper_controller_stabilizes_the_whole_box(box):
    # the premise of the search: every candidate leaves some plant of the set unstable
    assert not any(_stable_on_all(box, C) for _, C in _candidates(box))


def test_the_seed_stabilizes_every_plant_of_the_box(box, box_seed):
    assert box_seed is not None
    C = box_seed.controller
    # a stable controller: its poles by python-control, independently of the search's roots
    Ct = control.tf(C.num, C.den)
    assert np.max(control.poles(Ct).real) < 0
    # every closed loop stable at zero delay (closed-loop poles of the realized loop), and so a
    # positive exact delay margin on every plant
    for m in box:
        L = series(m.plant, Ct)
        assert np.max(control.poles(control.feedback(L, 1)).real) < 0
        dm = delay_margin(L)
        assert dm.stable_at_zero and dm.margin > 0
    # the reported degree is the worst -max Re of those poles (in the nominal plant's unit)
    assert box_seed.degree > 0
    assert box_seed.evaluations > 0


def test_the_seed_is_time_scale_covariant(box, box_seed):
    # the set with time scaled by a (P(s) -> P(s / a)): the seed is the scaled seed C(s / a)
    a = 7.0

    def scaled(G):
        r = as_rational(G, "G")
        n = len(r.den) - 1
        num = np.concatenate([np.zeros(len(r.den) - len(r.num)), r.num]) * a ** np.arange(n, -1, -1.0) / a ** n
        den = r.den * a ** np.arange(n, -1, -1.0) / a ** n
        return control.tf(num, den)

    plants = [scaled(m.plant) for m in box]
    seed = set_stabilizing_seed(plants, [(n, scaled(C)) for n, C in _candidates(box)])
    assert seed is not None and seed.name == box_seed.name
    assert seed.degree == pytest.approx(box_seed.degree, rel=1e-6)
    ref = scaled(box_seed.controller)
    w = np.array([0.3, 3.0, 30.0]) * a
    got = np.array([complex(control.evalfr(control.tf(seed.controller.num, seed.controller.den), 1j * x)) for x in w])
    want = np.array([complex(control.evalfr(ref, 1j * x)) for x in w])
    assert got == pytest.approx(want, rel=1e-5)


def test_stability_score_matches_closed_loop_poles(box):
    _, C = paper_seeds(box.plants[0])[1]
    r = as_rational(C, "C")
    got = set_stability_score([as_rational(p, "P") for p in box.plants], r)
    want = [-np.max(closed_loop_poles(series(p, C)).real) for p in box.plants]
    assert got == pytest.approx(want, rel=1e-6, abs=1e-9)


def test_no_usable_candidate_gives_none(box):
    assert set_stabilizing_seed(box.plants, []) is None
    unstable = control.tf([1.0], [1.0, -1.0])  # an unstable controller is skipped
    assert set_stabilizing_seed(box.plants, [("unstable", unstable)]) is None
