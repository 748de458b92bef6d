"""``DesignSettings.ipopt_warm_start``: the IPOPT options of the trust-region rounds.

The measured effect on whole designs is in ``benchmarks/bench_warm_start.py``; here: the
options reach the rounds' NLPs (and only those), the caller's ``ipopt_options`` win, and warm
rounds reach verified points like cold ones.
"""

import pytest

from synth.design import DesignSettings, MultiStartSolver, verify_controller
from synth.design.local import LocalProblem
from synth.design.settings import WARM_START_IPOPT
from synth.errors import SynthError
from synth.design.scaling import time_scaled
from synth.plants import paper_plant


def test_options_only_when_asked_and_only_for_rounds():
    cold = DesignSettings()
    assert not any(k.removeprefix("ipopt.") in WARM_START_IPOPT for k in cold.ipopt(warm=True))
    warm = DesignSettings(ipopt_warm_start=True)
    opts = warm.ipopt(warm=True)
    assert {k: opts[f"ipopt.{k}"] for k in WARM_START_IPOPT} == WARM_START_IPOPT
    assert not any(k.removeprefix("ipopt.") in WARM_START_IPOPT for k in warm.ipopt())  # phase one: cold
    # the caller's pass-through options override the warm start's
    mine = DesignSettings(ipopt_warm_start=True, ipopt_options={"mu_init": 1e-3}).ipopt(warm=True)
    assert mine["ipopt.mu_init"] == 1e-3 and mine["ipopt.bound_push"] == 1e-4
    with pytest.raises(SynthError, match="ipopt_warm_start"):
        DesignSettings(ipopt_warm_start="yes")


def test_warm_rounds_reach_verified_points():
    P = paper_plant(1.281)
    st = DesignSettings(order=3, max_sensitivity=20.0)
    solver = MultiStartSolver(P, st)
    name, x0 = solver.base[0]
    seed_margin = solver.problem.evaluate(x0).margin
    for warm in (False, True):
        prob = LocalProblem(solver.Pn, solver.par, st.replace(ipopt_warm_start=warm), solver.w0)
        assert (prob.ipopt_round.get("ipopt.mu_strategy") == "monotone") is warm
        run = prob.run(x0, 20.0, max_rounds=3, time_limit=60)
        assert run.best.meets(20.0) and run.best.margin > seed_margin
        # the engine's figures (normalized time) against the verification in seconds
        C = time_scaled(solver.par.controller_rational(run.best.x), 1.0 / solver.w0)
        v = verify_controller(P, C, 20.0)
        assert v.verified
        assert v.delay_margin == pytest.approx(run.best.margin / solver.w0, rel=1e-9)
