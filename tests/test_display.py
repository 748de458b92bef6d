"""Readable results: one-line repr, the HTML table, to_pandas()."""

import dataclasses
import math
import sys
from dataclasses import dataclass
from html.parser import HTMLParser

import control
import numpy as np
import pytest

from synth.core.display import Display, data_frame, format_value, headline_items
from synth.core.status import SolveStatus
from synth.errors import SynthError
from synth.hinf import GammaResult, HmaxResult
from synth.limits import limits
from synth.limits.ceiling import CeilingResult
from synth.limits.floors import FloorResult
from synth.limits.pick import PickTest
from synth.limits.points import InterpolationData
from synth.limits.summary import LimitsResult
from synth.optimal import OptimalQ
from synth.placement import BestZero, HmaxCurve, SensorCurve, hmax_at_zero, hmax_curve, sensor_curve
from synth.plants import paper_plant
from synth.plots import NyquistResponseData
from synth.reduce import ReductionResult, reduce_optimal
from synth.reduce.analyse import ReducedController
from synth.reduce.fit import VectorFit
from synth.reduce.methods import Reduction
from synth.sensitivity_bound import SensitivityBound
from synth.strong import StrongProblem, Weight
from synth.weights import WeightCurve, WeightOptimum

RESULT_CLASSES = [HmaxResult, GammaResult, ReducedController, VectorFit, Reduction, ReductionResult, CeilingResult,
                  FloorResult, PickTest, InterpolationData, LimitsResult, SensitivityBound, Weight, StrongProblem,
                  WeightOptimum, WeightCurve, BestZero, HmaxCurve, SensorCurve, OptimalQ, NyquistResponseData]


class _Table(HTMLParser):
    """Rows of the first table: (header, cell) text pairs, plus the caption."""

    def __init__(self):
        super().__init__()
        self.rows, self.caption, self._tag, self._row = [], "", None, []

    def handle_starttag(self, tag, attrs):
        self._tag = tag
        if tag == "tr":
            self._row = []

    def handle_endtag(self, tag):
        if tag == "tr":
            self.rows.append(tuple(self._row))
        self._tag = None

    def handle_data(self, data):
        if self._tag in ("th", "td"):
            self._row.append(data)
        elif self._tag == "b":
            self.caption += data


def parse_table(text):
    p = _Table()
    p.feed(text)
    return p


@pytest.mark.parametrize("cls", RESULT_CLASSES, ids=lambda c: c.__name__)
def test_every_result_class_displays_its_headline(cls):
    assert issubclass(cls, Display)
    assert cls.__repr__ is not object.__repr__ and "_display_repr" in cls.__repr__.__qualname__
    field_names = {f.name for f in dataclasses.fields(cls)}
    assert cls._headline, "no headline fields"
    for entry in cls._headline:
        name = entry if isinstance(entry, str) else entry[0]
        assert name in field_names or isinstance(getattr(cls, name, None), property), name


def test_hmax_repr_and_html_carry_the_computed_figures():
    r = hmax_at_zero(1.281)
    assert r.h_max == pytest.approx(0.1773, abs=5e-4)  # the paper's h_max at z = 1.281
    text = repr(r)
    assert text == f"HmaxResult(h_max={r.h_max:.6g} s, status=ok, level=1, method={r.method})"
    assert "\n" not in text and len(text) < 100
    table = parse_table(r._repr_html_())
    assert table.caption == "HmaxResult"
    assert table.rows == [("h_max", f"{r.h_max:.6g} s"), ("status", "ok"), ("level", "1"), ("method", r.method)]


def test_nested_and_property_headlines():
    res = limits(paper_plant(z=1.281))
    text = repr(res)
    assert text.startswith("LimitsResult(sensitivity_floor=")
    assert f"sensitivity_floor={res.sensitivity.floor:.6g}," in text
    assert f"ceiling_value={res.ceiling.ceiling:.6g} s" in text
    assert "bounded_ceiling_value=None," in text  # no unit on a missing value
    assert res.sensitivity_floor == pytest.approx(5.6231, abs=1e-3)  # the paper's Co1 reaches the floor
    curve = hmax_curve(np.array([1.0, 1.281, 1.5]))
    assert repr(curve).startswith("HmaxCurve(z=[1, 1.281, 1.5], level=1, best=BestZero(z=")
    assert repr(hmax_curve(np.linspace(1.0, 1.5, 6))).startswith("HmaxCurve(z=<6 values>, level=1, best=BestZero(z=")


def test_html_escapes_every_value():
    g = GammaResult(gamma=0.5, gamma0=0.4, h=0.1, method="<script>alert('x')</script>&")
    html = g._repr_html_()
    assert "<script>" not in html and "&lt;script&gt;" in html and "&amp;" in html
    assert parse_table(html).rows[-1] == ("method", "<script>alert('x')</script>&")


def test_mixin_keeps_dataclass_fields_and_custom_reprs():
    @dataclass(frozen=True)
    class Plain(Display):
        _headline = (("t", "s"), "status")
        t: float
        status: SolveStatus = SolveStatus.CAPPED
        extra: dict = dataclasses.field(default_factory=dict)

    class Custom(Display):
        _headline = ("x",)
        x = 1.0

        def __repr__(self):
            return "custom"

    @dataclass
    class Empty(Display):
        pass

    assert repr(Plain(t=math.inf)) == "Plain(t=inf s, status=capped)"
    assert Plain(t=1.0) == Plain(t=1.0) and dataclasses.asdict(Plain(t=2.0))["t"] == 2.0
    assert repr(Custom()) == "custom" and "x" in Custom()._repr_html_()
    assert repr(Empty()) == "Empty()"


def test_format_value():
    assert format_value(0.1772691234) == "0.177269"
    assert format_value(-math.inf) == "-inf" and format_value(math.nan) == "nan"
    assert format_value(np.float64(2.5)) == "2.5" and format_value(np.int64(3)) == "3"
    assert format_value(True) == "True" and format_value(None) == "None"
    assert format_value(SolveStatus.UPPER_BOUND) == "upper_bound"
    assert format_value(1 - 2j) == "1-2j"
    long = "x" * 200
    assert len(format_value(long)) == 48 and format_value(long).endswith("\u2026")
    assert format_value(np.zeros(7)) == "<7 values>" and format_value(np.zeros((2, 3))) == "<array 2x3>"
    assert format_value((0.1, 0.2)) == "[0.1, 0.2]" and format_value(((0.0, 0.16),)) == "[[0, 0.16]]"
    assert format_value(list(range(9))) == "<9 items>" and format_value({"a": 1}) == "<1 entry>"
    assert format_value(control.tf([1, 2], [1, 3, 2, 1])) == "tf(order 3)"


def test_headline_items_units():
    r = HmaxResult(h_max=0.25, level=1.0, status=SolveStatus.OK, reason="", method="exact", feedthrough=0.0,
                   gamma0=0.5)
    assert headline_items(r) == [("h_max", "0.25", "s"), ("status", "ok", ""), ("level", "1", ""),
                                 ("method", "exact", "")]


# ------------------------------------------------------------------ to_pandas


def test_hmax_curve_to_pandas():
    z = np.array([0.5, 1.281, 1.9, 3.0])  # 3.0 lies between the poles: no strong stabilization
    curve = hmax_curve(z)
    frame = curve.to_pandas()
    assert list(frame.index) == list(z) and frame.index.name == "z"
    for zi in (0.5, 1.281, 1.9):
        assert frame.loc[zi, "h_max"] == pytest.approx(hmax_at_zero(zi).h_max, rel=1e-12)
        assert frame.loc[zi, "status"] == "ok"
    assert math.isnan(frame.loc[3.0, "h_max"]) and frame.loc[3.0, "status"] != "ok"


def test_sensor_curve_to_pandas():
    sc = sensor_curve(points=5)
    frame = sc.to_pandas()
    assert frame.index.name == "lr" and list(frame.columns) == ["z", "h_max", "status"]
    np.testing.assert_array_equal(frame.index.to_numpy(), sc.lr)
    np.testing.assert_array_equal(frame["h_max"].to_numpy(), sc.h_max)
    assert list(frame["status"]) == list(sc.status)


def test_reduction_table_to_pandas():
    res = reduce_optimal(1.281, [3, 4], "fit")
    frame = res.to_pandas()
    rows = [e2 for e in res.entries for e2 in ((e, e.tuned) if e.tuned is not None else (e,))]
    assert len(frame) == len(rows)
    for (_, row), e in zip(frame.iterrows(), rows):
        assert row["order"] == e.order and row["method"] == e.method and row["status"] == e.status.value
        assert row["delay_margin"] == e.delay_margin and row["peak_sensitivity"] == e.peak_sensitivity
        assert row["tuned"] == (e.method.endswith("+gain"))
    assert repr(res).startswith("ReductionResult(method=fit, tau=")


def test_weight_curve_to_pandas():
    w = Weight(num=np.array([1.0, 3.0]), den=np.array([1.0, 2.0]))
    opt = {1: np.array([0.17, 0.18])}
    curve = WeightCurve(z=np.array([1.0, 1.281]), paper=np.array([0.16, 0.177]), optimized=opt,
                        optima={1: ()}, level=1.0)
    frame = curve.to_pandas()
    assert list(frame.columns) == ["paper", "order_1"] and list(frame.index) == [1.0, 1.281]
    assert frame.loc[1.281, "order_1"] == 0.18
    assert repr(w) == "Weight(label=user, order=1, params=<0 entries>)"


def test_to_pandas_without_pandas_is_a_clear_synth_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now raises ImportError
    with pytest.raises(SynthError, match=r"synth\[pandas\]"):
        hmax_curve(np.array([1.281])).to_pandas()
    with pytest.raises(SynthError, match="pandas"):
        data_frame({"a": [1]})
