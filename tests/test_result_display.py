"""Readable results of the analysis, time-domain, plant-set and batch modules (the Display mixin)."""

import numpy as np
import pytest

from paper_cases import c3, plant
from synth.analysis import delay_margin, loop_norms, margins, peak_sensitivity, stability_intervals
from synth.batch.runner import BatchSummary
from synth.core.status import SweepStatus
from synth.lti import series
from synth.plantset import plant_set, set_delay_margins
from synth.timedomain import step_response


@pytest.fixture(scope="module")
def loop():
    return series(plant(), c3())


def one_line(obj, limit=200):
    text = repr(obj)
    assert "\n" not in text and len(text) <= limit, text
    html = obj._repr_html_()
    assert html.startswith("<table") and type(obj).__name__ in html
    return text


def test_delay_margin_repr_shows_the_margin_and_its_frequency(loop):
    r = delay_margin(loop)
    text = one_line(r)
    assert f"margin={r.margin:.6g} s" in text and f"critical_frequency={r.critical_frequency:.6g} rad/s" in text
    assert abs(r.margin - 0.1602) < 5e-5  # the paper's C3
    c = r.crossings[-1]
    assert f"delay={c.delay:.6g} s" in one_line(c)


def test_intervals_repr_lists_the_spans(loop):
    iv = stability_intervals(loop, 1.0)
    text = one_line(iv)
    (lo, hi), = iv.spans
    assert lo == 0.0 and hi == pytest.approx(delay_margin(loop).margin, rel=1e-12)
    assert f"spans=[[0, {hi:.6g}]]" in text
    assert f"upper={hi:.6g} s" in one_line(iv.intervals[0])


def test_peak_margins_and_norms_reprs(loop):
    ps = peak_sensitivity(loop)
    assert f"peak={ps.peak:.6g}" in one_line(ps)
    m = margins(loop)
    text = one_line(m)
    assert f"delay_margin={m.delay_margin:.6g} s" in text and "deg" in text
    n = loop_norms(plant(), c3())
    assert n.sensitivity == pytest.approx(ps.peak, rel=1e-9)
    assert f"sensitivity={n.sensitivity:.6g}" in one_line(n)


def test_time_response_and_plant_set_reprs(loop):
    st = step_response(loop, 0.05, 5.0, samples=101)
    assert f"final_value={st.final_value:.6g}" in one_line(st)
    L0 = float(np.real(loop(0.0)))
    assert st.final_value == pytest.approx(L0 / (1 + L0), rel=1e-12)
    ps = plant_set([plant(), plant()])
    sm = set_delay_margins(ps, c3())
    assert sm.worst == pytest.approx(delay_margin(loop).margin, rel=1e-12)
    assert f"worst={sm.worst:.6g} s" in one_line(sm)
    assert "members=<2 items>" in one_line(ps)
    assert "plant=tf(order 4)" in one_line(ps.nominal)


def test_batch_summary_repr():
    b = BatchSummary(suite="s", store="x.sqlite", executor="serial", total=3, skipped=1, ran=2, ok=2, errors=0,
                     wall_time=0.25, status=SweepStatus.COMPLETE)
    text = one_line(b)
    assert "status=complete" in text and "wall_time=0.25 s" in text
    assert b.to_dict()["status"] == "complete" and "_headline" not in b.to_dict()
