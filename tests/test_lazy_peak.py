"""The design engine's lazily computed ||S||_inf (synth.design.local.LazyPeak): computed once, only where read,
and a design with it equals, bit for bit, the design that computes every candidate's peak at once."""

from __future__ import annotations

import pickle

import pytest

import synth.analysis
import synth.design.local as local
from synth.design import design
from synth.plants import paper_plant


def test_computed_once_on_first_read_and_pickled_as_its_value():
    calls = []

    def compute():
        calls.append(1)
        return 12.5, 3.0

    lp = local.LazyPeak(compute)
    assert calls == []
    assert lp.value() == (12.5, 3.0) and lp.value() == (12.5, 3.0)
    assert calls == [1]
    back = pickle.loads(pickle.dumps(local.LazyPeak(compute)))
    assert back.value() == (12.5, 3.0) and len(calls) == 2  # computed for the pickle, not again after
    assert back == lp and hash(back) == hash(lp)
    with pytest.raises(ValueError):
        local.LazyPeak()
    with pytest.raises(ValueError):
        local.LazyPeak(compute, (1.0, 2.0))


def _counting(monkeypatch):
    count = [0]
    real = synth.analysis.peak_sensitivity

    def counted(*a, **k):
        count[0] += 1
        return real(*a, **k)

    monkeypatch.setattr(local, "peak_sensitivity", counted)
    return count


def _eager(monkeypatch):
    """LazyPeak computing at construction: every candidate's peak, as before the laziness."""
    real_init = local.LazyPeak.__init__

    def eager_init(self, compute=None, value=None):
        real_init(self, compute, value)
        self.value()

    monkeypatch.setattr(local.LazyPeak, "__init__", eager_init)


@pytest.mark.parametrize("bound", [None, 13.0])
def test_design_equals_the_eager_design(monkeypatch, bound):
    kw = dict(order=3, max_sensitivity=bound, starts=2, start_iteration_limit=100, iteration_limit=200)
    with monkeypatch.context() as m:
        count = _counting(m)
        lazy = design(paper_plant(1.281), **kw)
        lazy_peaks = count[0]
    with monkeypatch.context() as m:
        _eager(m)
        count = _counting(m)
        eager = design(paper_plant(1.281), **kw)
        eager_peaks = count[0]
    assert repr(lazy.delay_margin) == repr(eager.delay_margin)
    assert repr(lazy.peak_sensitivity) == repr(eager.peak_sensitivity)
    assert [(s.delay_margin, s.peak_sensitivity, s.iterations) for s in lazy.starts] == \
           [(s.delay_margin, s.peak_sensitivity, s.iterations) for s in eager.starts]
    assert lazy.status == eager.status == "verified"
    if bound is None:
        # unbounded: only the peaks somebody reads (each start's best) are computed
        assert lazy_peaks < eager_peaks / 3
    else:
        assert lazy_peaks <= eager_peaks
