"""Budgets that decide results do not depend on the machine's load (issue 13).

IPOPT-iteration budgets are exactly reproducible; CPU budgets are counted per
start in the process that runs it and summed in plan order, so workers = 1 and
workers = 2 spend them alike; the wall-time cap is a last resort.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from synth.analysis import delay_margin
from synth.design import DesignSettings, design
from synth.errors import InvalidSystemError
from synth.lti import series

P = control.tf([1.0], [1.0, -1.0])
BASE = dict(order=2, starts=3, seed=3, max_rounds=40, stop_on_convergence=False,
            time_limit=600.0, start_time_limit=600.0)


def _same(a, b):
    assert [s.seed for s in a.starts] == [s.seed for s in b.starts]
    assert [(s.rounds, s.iterations) for s in a.starts] == [(s.rounds, s.iterations) for s in b.starts]
    assert [s.delay_margin for s in a.starts] == [s.delay_margin for s in b.starts]
    assert a.delay_margin == b.delay_margin
    assert np.array_equal(a.controller.num[0][0], b.controller.num[0][0])


def test_iteration_budget_binds_and_is_reproducible_with_any_workers():
    kw = dict(BASE, start_iteration_limit=30, iteration_limit=10_000)
    a = design(P, **kw)
    b = design(P, workers=2, **kw)
    _same(a, b)
    # the budget binds: a start stops after the round that reached it, before its rounds run out
    cut = [s for s in a.starts if s.status == "ok" and s.rounds < kw["max_rounds"] and not s.kkt]
    assert cut and all(s.iterations >= 30 for s in cut)
    # the result is the exact margin of the returned controller
    assert a.status == "verified"
    assert a.delay_margin == pytest.approx(delay_margin(series(P, a.controller)).margin, rel=1e-9)


def test_design_iteration_budget_stops_in_plan_order():
    kw = dict(BASE, starts=4, start_iteration_limit=30, iteration_limit=45)
    a = design(P, **kw)
    b = design(P, workers=2, **kw)
    _same(a, b)
    assert a.stop_reason == b.stop_reason == "iteration budget"
    assert len(a.starts) < 4
    assert sum(s.iterations for s in a.starts[:-1]) < 45 <= a.stats["ipopt_iterations"]


def test_a_binding_cpu_budget_gives_the_same_result_in_another_run():
    # a start budget below one round's CPU time binds after the first round on any machine and
    # under any load (a round always runs), so two runs and a run in workers agree exactly
    kw = dict(BASE, start_time_limit=1e-9)
    a, b = design(P, **kw), design(P, **kw)
    c = design(P, workers=2, **kw)
    assert all(s.rounds <= 1 for s in a.starts)
    _same(a, b)
    _same(a, c)
    # the design's CPU budget: no start begins once the starts' CPU seconds reach it
    d = design(P, **dict(kw, time_limit=1e-9))
    assert d.stop_reason == "CPU budget" and len(d.starts) == 1
    assert d.stats["cpu_time"] > 0


def test_wall_cap_is_the_last_resort():
    r = design(P, **dict(BASE, wall_time_limit=1e-9))
    assert r.stop_reason == "wall-time cap" and len(r.starts) == 1 and r.starts[0].rounds <= 1
    assert DesignSettings(time_limit=30.0).wall_cap == 120.0
    assert DesignSettings(time_limit=30.0, wall_time_limit=50.0).wall_cap == 50.0


@pytest.mark.parametrize("field, value", [("iteration_limit", 0), ("start_iteration_limit", 2.5),
                                          ("wall_time_limit", -1.0), ("iteration_limit", True)])
def test_bad_budgets_are_refused(field, value):
    with pytest.raises(InvalidSystemError, match=field):
        DesignSettings(**{field: value})
