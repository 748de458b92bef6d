"""Pareto sweep: bounds parsing, dominance filtering, and a small verified sweep."""

import math

import numpy as np
import pytest

from synth.analysis import delay_margin, peak_sensitivity
from synth.errors import InvalidSystemError, SynthError
from synth.design import design
from synth.lti import series
from synth.pareto import ParetoPoint, dominance_filter, parse_bounds, pareto_sweep


def pt(s, dm, status="verified"):
    return ParetoPoint(bound=s, controller=None, delay_margin=dm, peak_sensitivity=s, status=status, reason="",
                       wall_time=0.0)


def test_parse_bounds_geometric_and_list():
    b = parse_bounds("6:40:3")
    assert b[0] == pytest.approx(6) and b[-1] == pytest.approx(40) and b[1] == pytest.approx(math.sqrt(240))
    assert parse_bounds("20, 8,13") == [8.0, 13.0, 20.0]
    for bad in ("6:40", "a:b:c", "0.5:3:2", "40:6:3", "x", "nan"):
        with pytest.raises(SynthError):
            parse_bounds(bad)


def test_dominance_filter_keeps_only_non_dominated_verified_points():
    pts = [pt(6, 0.01), pt(8, 0.05), pt(9, 0.04), pt(10, 0.05), pt(12, 0.12), pt(7, 0.2, "unverified")]
    front = dominance_filter(pts)
    assert [(p.peak_sensitivity, p.delay_margin) for p in front] == [(6, 0.01), (8, 0.05), (12, 0.12)]
    # brute-force definition check
    for p in pts:
        if not p.verified:
            continue
        dominated = any(q.verified and q.peak_sensitivity <= p.peak_sensitivity and q.delay_margin >= p.delay_margin
                        and (q.peak_sensitivity < p.peak_sensitivity or q.delay_margin > p.delay_margin)
                        for q in pts)
        assert (p in front) == (not dominated)


@pytest.mark.slow
def test_small_sweep_is_verified_monotone_and_reports_infeasible():
    # P = (s - 3)/((s - 1)(s + 2)): one RHP pole and zero, Nevanlinna-Pick floor (3 + 1)/(3 - 1) = 2
    P = ([1.0, -3.0], np.polymul([1.0, -1.0], [1.0, 2.0]))
    # an iteration budget per start (exactly reproducible; the CPU caps stay far away): two
    # verified points for the monotonicity check, each from the homotopy and the plain start
    # (150 iterations: 0.48364 s at 4, 0.62898 s at 8; with 300, 0.48364 s and 0.64135 s)
    res = pareto_sweep(P, [1.5, 4.0, 8.0], order=1, structure="general", starts=2, start_iteration_limit=150)
    assert res.points[0].status == "infeasible" and "Nevanlinna-Pick" in res.points[0].reason
    verified = [p for p in res.points if p.verified]
    assert verified, [p.reason for p in res.points]
    for p in verified:
        L = series(P, p.controller)
        assert delay_margin(L).margin == pytest.approx(p.delay_margin, rel=1e-9)
        assert peak_sensitivity(L).peak <= p.bound * (1 + 1e-6)
        assert np.all(np.real(np.roots(p.controller.den[0][0])) < 0)
    dms = [p.delay_margin for p in verified]
    assert dms == sorted(dms)  # warm starts: looser bounds never lose margin
    # the ceiling: one pole p = 1 and one zero z = 3 give the closed form 2/p - 2/z = 4/3 without a bound
    assert res.ceiling.ceiling == pytest.approx(4.0 / 3.0, rel=1e-6)
    assert res.points[0].ceiling.status == "infeasible" and math.isnan(res.points[0].ceiling_ratio)
    for p in verified:
        assert p.ceiling.max_sensitivity == p.bound
        assert p.delay_margin <= p.ceiling.ceiling <= res.ceiling.ceiling * (1 + 1e-9)
        assert p.ceiling_ratio == pytest.approx(p.delay_margin / p.ceiling.ceiling, rel=1e-12)
        d = p.to_dict()
        assert d["ceiling"]["ceiling"] == p.ceiling.ceiling and d["ceiling_ratio"] == p.ceiling_ratio
    # the plot shades the unreachable region right of the ceiling curve; no verified point lies in it
    from synth.pareto import ceiling_curve, pareto_plot

    fig = pareto_plot(res, P, ceiling_points=2)  # the curve from certified ceilings at 2 bounds (default 16)
    labels = [c.get_label() for c in fig.axes[0].collections]
    assert any("no LTI controller" in lab for lab in labels)
    ms, cs = ceiling_curve(P, [p.bound for p in verified])
    assert np.all(cs >= np.array([p.delay_margin for p in verified]))


def test_pareto_bound_count_is_capped():
    from synth.pareto import MAX_BOUNDS

    assert len(parse_bounds(f"6:40:{MAX_BOUNDS}")) == MAX_BOUNDS
    with pytest.raises(SynthError, match=f"at most {MAX_BOUNDS}"):
        parse_bounds("6:40:1000000000")


def test_sweep_result_reads_as_a_table_and_a_repr():
    """ParetoResult.to_pandas: one row per bound with the exact figures of each point."""
    pytest.importorskip("pandas")
    from synth.pareto import pareto_sweep
    from synth.plants import paper_plant

    res = pareto_sweep(paper_plant(1.281), [20.0], order=2, starts=1, max_rounds=2)
    df = res.to_pandas()
    assert list(df.index) == [20.0]
    p = res.points[0]
    assert df.loc[20.0, "delay_margin"] == p.delay_margin
    assert df.loc[20.0, "peak_sensitivity"] == p.peak_sensitivity
    assert bool(df.loc[20.0, "on_front"]) == (p in res.front)
    assert "ParetoResult(" in repr(res) and "<table" in res._repr_html_()


@pytest.mark.slow
def test_sweep_in_chains_is_each_chain_swept_alone():
    # chains = 2 cuts the ascending bounds into two warm-started chains run in two processes:
    # each chain is exactly the serial sweep of its bounds with the seeds of its points' indices
    # (here the later chain's point beats the tighter bounds, so nothing is designed again)
    P = ([1.0, -3.0], np.polymul([1.0, -1.0], [1.0, 2.0]))
    kw = dict(order=1, structure="general", starts=1, max_rounds=2, homotopy_levels=2, homotopy_rounds=1)
    lines = []
    both = pareto_sweep(P, [1.5, 3.0, 8.0], chains=2, progress=lines.append, **kw)
    low = pareto_sweep(P, [1.5, 3.0], **kw)
    high = pareto_sweep(P, [8.0], seed=2, **kw)
    assert [p.bound for p in both.points] == [1.5, 3.0, 8.0]
    assert both.points[0].status == "infeasible"
    for p, q in zip(both.points, low.points + high.points):
        assert p.status == q.status and p.delay_margin == q.delay_margin
    assert all(p.verified for p in both.points[1:])
    assert sum("M = " in line for line in lines) == 3  # the chains' progress reaches the caller
    assert [p.bound for p in both.front] == [p.bound for p in dominance_filter(list(both.points))]
    with pytest.raises(InvalidSystemError, match="chains"):
        pareto_sweep(P, [3.0], chains=0, **kw)


def test_point_settings_and_a_continuation_seed_meeting_the_bound():
    # a caller's seed that is the best seed and already meets the bound: with
    # continuation_homotopy=False its own start is the first and no homotopy runs; the sweep
    # applies point_settings to its bound only
    P = ([1.0, -3.0], np.polymul([1.0, -1.0], [1.0, 2.0]))
    kw = dict(order=1, structure="general", starts=1, max_rounds=2, homotopy_levels=2, homotopy_rounds=1)
    alone = pareto_sweep(P, [3.0], **kw)
    C = alone.points[0].controller
    plain = design(P, max_sensitivity=8.0, extra_seeds=[("warm", C)], continuation_homotopy=False, **kw)
    homotopy = design(P, max_sensitivity=8.0, extra_seeds=[("warm", C)], **kw)
    assert [s.seed for s in plain.starts] == ["warm"]
    assert [s.seed for s in homotopy.starts] == ["warm + homotopy in M"]
    sweep = pareto_sweep(P, [3.0, 8.0], point_settings={8.0: {"continuation_homotopy": False}}, **kw)
    assert sweep.points[1].delay_margin == plain.delay_margin
    assert sweep.points[0].delay_margin == alone.points[0].delay_margin
    with pytest.raises(InvalidSystemError, match="no_such"):
        pareto_sweep(P, [3.0], point_settings={3.0: {"no_such": 1}}, **kw)


def test_points_a_tighter_bound_beat_are_designed_again_from_it(monkeypatch):
    # the walk after the chains: a point below a tighter bound's verified margin is designed again
    # from that bound's controller, and so is the point after a mended one; a new design that is
    # not better is not taken
    import synth.pareto as pareto
    from synth.design import DesignSettings

    C = {M: f"C{M:g}" for M in (2.0, 4.0, 8.0, 16.0)}
    first = {2.0: 0.10, 4.0: 0.05, 8.0: 0.11, 16.0: 0.20}
    again = {4.0: 0.12, 8.0: 0.115, 16.0: 0.19}
    calls = []

    class Res:
        def __init__(self, M):
            self.status, self.reason, self.ceiling = "verified", "", None
            self.delay_margin, self.peak_sensitivity, self.controller = again[M], M, C[M] + "'"

    def fake_design(P, st, extra_seeds=()):
        calls.append((st.max_sensitivity, [n for n, _ in extra_seeds], st.continuation_homotopy))
        return Res(st.max_sensitivity)

    monkeypatch.setattr(pareto, "design", fake_design)
    pts = [pareto.ParetoPoint(bound=M, controller=C[M], delay_margin=m, peak_sensitivity=M, status="verified",
                              reason="", wall_time=0.0) for M, m in first.items()]
    job = (None, [None], False, None, DesignSettings(), (), {})
    out = pareto._mend_across_chains(job, pts, lambda msg: None)
    # 4 is below 2 (0.05 < 0.10): designed again from 2 -> 0.12; 8 follows a mended point: from 4 -> 0.115;
    # 16 follows a mended point too, but its new design (0.19) is worse than its own (0.20): kept
    assert [c[0] for c in calls] == [4.0, 8.0, 16.0]
    assert calls[0][1] == ["sweep M=2", "sweep M=4"] and calls[0][2] is False
    assert calls[1][1] == ["sweep M=4", "sweep M=8"]
    assert [p.delay_margin for p in out] == [0.10, 0.12, 0.115, 0.20]
    assert [p.controller for p in out] == ["C2", "C4'", "C8'", "C16"]
