"""A start that reaches an earlier start's optimum ends there (DesignSettings.stop_join).

The joined start is cut exactly where it would have been cut in a serial run, also when
the starts run in workers (the merge cuts its trajectory in plan order), and without the
rule the same start converges to the same optimum on its own.
"""

import numpy as np
import pytest

from synth.design import design
from synth.plants import paper_plant

# z = 1.7321, order 2, no bound: two random starts (no structured seed has order 2), the
# second reaches the first one's optimum (measured: 0.16411 s, exact crossover count 2)
CASE = dict(order=2, max_sensitivity=None, starts=2, seed=0)


@pytest.fixture(scope="module")
def serial():
    """The serial design, computed once per run (:mod:`shared_memo`: under pytest-xdist the other
    worker loads the pickled result instead of designing it again)."""
    from shared_memo import shared

    return shared(repr(("test_join.serial", 1.7321, sorted(CASE.items()))),
                  lambda: design(paper_plant(1.7321), **CASE))


@pytest.mark.slow
def test_second_start_joins_the_first_optimum(serial):
    first, second = serial.starts
    assert first.joined == "" and second.joined == "start 1"
    assert second.kkt
    # within the rule's tolerance of the optimum it joined, never above it by more
    assert second.delay_margin >= first.delay_margin * (1 - serial.settings.stop_tol)
    assert serial.stop_reason == "converged: 2 starts agree"
    assert serial.delay_margin == pytest.approx(first.delay_margin, rel=1e-12)


@pytest.mark.slow
def test_workers_cut_the_joined_start_where_the_serial_run_did(serial):
    par = design(paper_plant(1.7321), workers=2, **CASE)
    assert [(s.seed, s.delay_margin, s.iterations, s.rounds, s.joined) for s in par.starts] == \
        [(s.seed, s.delay_margin, s.iterations, s.rounds, s.joined) for s in serial.starts]
    assert np.array_equal(np.asarray(par.controller.num[0][0]), np.asarray(serial.controller.num[0][0]))


@pytest.mark.slow
def test_without_the_rule_the_start_converges_to_the_same_optimum(serial):
    full = design(paper_plant(1.7321), stop_join=0.0, **CASE)
    first, second = full.starts
    assert second.joined == ""
    # the joined start stopped early ...
    assert serial.starts[1].iterations < second.iterations
    # ... at the optimum it reaches by itself (same margin within the rule's tolerance)
    assert second.delay_margin == pytest.approx(first.delay_margin, rel=full.settings.stop_tol)
    assert serial.starts[1].delay_margin == pytest.approx(second.delay_margin, rel=full.settings.stop_tol)


def test_stop_join_is_validated():
    from synth.design import DesignSettings
    from synth.errors import SynthError

    with pytest.raises(SynthError, match="stop_join"):
        DesignSettings(stop_join=-1.0)


def test_the_design_margin_against_exact_crossovers(serial):
    """The design's margin (0.16411 s, above the > 0.141 s target) from a second method, with every
    crossover accounted for by an exact Sturm count in rationals."""
    from independent import exact_crossover_count, poly_crossovers, poly_delay_margin

    L = paper_plant(1.7321) * serial.controller
    num, den = np.asarray(L.num[0][0], float), np.asarray(L.den[0][0], float)
    assert exact_crossover_count(num, den) == len(poly_crossovers(num, den))
    assert serial.delay_margin == pytest.approx(poly_delay_margin(num, den), rel=1e-8)
    assert serial.delay_margin > 0.141
