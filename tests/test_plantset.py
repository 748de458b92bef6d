"""Plant sets: vertex and sample expansion of an uncertain acrobot, [[plants]], validation."""

import itertools
from dataclasses import replace

import control
import numpy as np
import pytest

import paper_cases as pc
from synth.errors import InvalidSystemError, ProblemFileError
from synth.plants import AcrobotParams, acrobot
from synth.plantset import parse_range, plant_set, uncertain_acrobot
from synth.problems import loads

UNCERTAIN = """
name = "robust acrobot"
[plant]
family = "acrobot"
lr = 0.53

[plant.uncertain]
m1 = "+-10%"
m2 = [0.9, 1.1]
lr = [0.50, 0.56]
sample = 25
seed = 7
"""


def freq(P, w=(0.5, 2.0, 7.0)):
    return P(1j * np.asarray(w))


def test_vertex_and_sample_counts():
    s = loads(UNCERTAIN, "robust.toml").plant_set
    assert len(s) == 1 + 2**3 + 25
    assert [len(s.of_kind(k)) for k in ("nominal", "vertex", "sample")] == [1, 8, 25]
    no_vertices = uncertain_acrobot({"m1": "+-10%", "I2": [0.3, 0.36]}, lr=0.53, sample=4, vertices=False)
    assert len(no_vertices) == 1 + 4
    all_nine = uncertain_acrobot({k: "+-5%" for k in ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2")}
                                 | {"lr": [0.52, 0.54]}, lr=0.53)
    assert len(all_nine) == 1 + 2**9


def test_vertices_are_the_corners_and_plants_are_the_acrobot_there():
    s = uncertain_acrobot({"m1": "+-10%", "m2": [0.9, 1.1], "lr": [0.5, 0.56]}, lr=0.53)
    corners = {(m.params.m1, m.params.m2, m.lr) for m in s.of_kind("vertex")}
    expect = set(itertools.product((0.9, 1.1), (0.9, 1.1), (0.5, 0.56)))
    assert {tuple(round(v, 12) for v in c) for c in corners} == {tuple(round(v, 12) for v in c) for c in expect}
    for m in s:
        np.testing.assert_allclose(freq(m.plant), freq(acrobot(m.lr, m.params)), rtol=1e-12)
    nominal = s.nominal
    assert nominal.kind == "nominal" and nominal.params == AcrobotParams() and nominal.lr == 0.53
    np.testing.assert_allclose(freq(nominal.plant), freq(acrobot(0.53)), rtol=1e-12)
    # the plants differ: the masses move the poles, lr the zeros
    assert len({tuple(np.round(np.abs(freq(m.plant)), 9)) for m in s}) == len(s)


def test_seeded_sample_is_reproducible_and_within_the_ranges():
    a = loads(UNCERTAIN, "a.toml").plant_set.of_kind("sample")
    b = loads(UNCERTAIN, "b.toml").plant_set.of_kind("sample")
    c = loads(UNCERTAIN.replace("seed = 7", "seed = 8"), "c.toml").plant_set.of_kind("sample")
    assert [(m.params, m.lr) for m in a] == [(m.params, m.lr) for m in b]
    assert [(m.params, m.lr) for m in a] != [(m.params, m.lr) for m in c]
    m1 = np.array([m.params.m1 for m in a])
    m2 = np.array([m.params.m2 for m in a])
    lr = np.array([m.lr for m in a])
    for x, lo, hi in ((m1, 0.9, 1.1), (m2, 0.9, 1.1), (lr, 0.5, 0.56)):
        assert np.all((x >= lo) & (x <= hi))
        assert np.ptp(x) > 0.5 * (hi - lo)  # spread over the box, not stuck at a point
    # parameters not ranged stay nominal
    assert all(replace(m.params, m1=1.0, m2=1.0) == AcrobotParams() for m in a)


def test_relative_ranges_follow_the_nominal_parameters():
    text = UNCERTAIN.replace('lr = 0.53\n', 'lr = 0.53\n[plant.params]\nm1 = 2.0\n', 1)
    s = loads(text, "p.toml").plant_set
    assert s.ranges["m1"] == pytest.approx((1.8, 2.2))
    assert parse_range("+-10%", 0.53, "lr") == pytest.approx((0.477, 0.583))
    assert parse_range("± 5 %", 1.0, "m1") == pytest.approx((0.95, 1.05))
    assert parse_range([0.1, 0.2], 1.0, "m1") == (0.1, 0.2)


@pytest.mark.parametrize("line,match", [
    ('m1 = [1.2, 1.1]', "plant.uncertain.m1.*lo < hi"),
    ('m1 = "10%"', "plant.uncertain.m1"),
    ('m1 = "+-150%"', "plant.uncertain.m1.*100"),
    ('m1 = [1, "a"]', "plant.uncertain.m1"),
    ('mass = [1, 2]', "unknown key 'plant.uncertain.mass'"),
    ('g = [9, 10]', "unknown key 'plant.uncertain.g'"),
    ('sample = -3', "plant.uncertain.sample"),
    ('seed = 1.5', "plant.uncertain.seed"),
    ('vertices = 1', "plant.uncertain.vertices"),
    ('lr = [0.5, 2.5]', "lr = 2.5 is outside link 2"),
    ('m1 = [-1.0, 1.0]', "m1 must be a positive"),
])
def test_bad_ranges_are_rejected_naming_file_and_key(line, match):
    text = '[plant]\nfamily = "acrobot"\nlr = 0.53\n[plant.uncertain]\n' + line + "\n"
    with pytest.raises(ProblemFileError, match=match) as err:
        loads(text, "bad.toml")
    assert str(err.value).startswith("bad.toml")


def test_empty_uncertain_table_and_uncertain_on_other_families():
    with pytest.raises(ProblemFileError, match="no range"):
        loads('[plant]\nfamily = "acrobot"\nlr = 0.53\n[plant.uncertain]\nsample = 3\n', "e.toml")
    with pytest.raises(ProblemFileError, match="unknown key 'plant.uncertain'"):
        loads('[plant]\nfamily = "paper"\nz = 1.281\n[plant.uncertain]\nz = [1, 2]\n', "p.toml")


def test_plants_array_in_a_problem_file():
    text = """
[[plants]]
family = "paper"
z = 1.281
[[plants]]
family = "paper"
z = 1.35
[[plants]]
family = "acrobot"
lr = 0.5
[controller]
num = [1.0]
den = [1.0, 1.0]
"""
    prob = loads(text, "set.toml")
    assert len(prob.plants) == 3
    np.testing.assert_allclose(freq(prob.plants[0]), freq(pc.plant(1.281)), rtol=1e-12)
    np.testing.assert_allclose(freq(prob.plants[1]), freq(pc.plant(1.35)), rtol=1e-12)
    np.testing.assert_allclose(freq(prob.plants[2]), freq(acrobot(0.5)), rtol=1e-12)
    assert prob.plant is not None and prob.z == pytest.approx(1.281)  # the nominal (first) plant
    assert prob.plant_set.members[2].lr == 0.5 and prob.plant_set.members[0].lr is None
    # one plant only: the set is that plant
    single = loads('[plant]\nfamily = "paper"\nz = 1.281\n', "one.toml")
    assert single.plant_set is None and single.plants == (single.plant,)


@pytest.mark.parametrize("text,match", [
    ('[plant]\nfamily = "paper"\nz = 1.281\n[[plants]]\nfamily = "paper"\nz = 1.3\n', "plants"),
    ('plants = 3\n', "plants"),
    ('[[plants]]\nfamily = "paper"\nz = -1\n', r"\[\[plants\]\] #1.*plant.z"),
    ('[[plants]]\nfamily = "paper"\nz = 1.2\n[[plants]]\nfamily = "kite"\n', r"#2.*plant.family"),
])
def test_bad_plants_arrays(text, match):
    with pytest.raises(ProblemFileError, match=match):
        loads(text, "bad.toml")


def test_python_api():
    s = plant_set([pc.plant(1.281), (np.array([1.0]), np.array([1.0, -1.0]))], labels=["paper", "unstable"])
    assert [m.label for m in s] == ["paper", "unstable"] and s.nominal.label == "paper"
    assert isinstance(s.plants[1], control.TransferFunction)
    assert s.to_dict()["members"][1]["plant"]["den"] == [1.0, -1.0]
    with pytest.raises(InvalidSystemError, match="at least one"):
        plant_set([])
    with pytest.raises(InvalidSystemError, match="labels"):
        plant_set([pc.plant()], labels=["a", "b"])
    with pytest.raises(InvalidSystemError, match="sample"):
        uncertain_acrobot({"m1": "+-10%"}, lr=0.53, sample=-1)
    with pytest.raises(InvalidSystemError, match="unknown"):
        uncertain_acrobot({"mass": "+-10%"}, lr=0.53)


SET_WITH_C3 = """
name = "acrobot-C3 set"
[plant]
family = "acrobot"
lr = 0.5499
[plant.uncertain]
m1 = "+-2%"
lr = [0.545, 0.555]
sample = 3
seed = 1
[controller]
gain = -0.461925581
num_factors = [[1, 14.6], [1, 2.2399970], [1, 6.1011029]]
den_factors = [[1, 1.2809995], [0.001, 1], [0.001, 1]]
"""


def test_set_margins_are_the_plant_by_plant_margins(tmp_path, capsys):
    from independent import poly_delay_margin
    from synth.analysis import closed_loop_poles
    from synth.cli import main
    from synth.lti import series
    from synth.plantset import set_delay_margins

    prob = loads(SET_WITH_C3, "set.toml")
    sm = set_delay_margins(prob.plant_set, prob.controller)
    assert len(sm.margins) == 1 + 4 + 3
    for m, margin in zip(prob.plant_set, sm.margins):
        L = control.minreal(m.plant * prob.controller, verbose=False)
        stable = np.all(closed_loop_poles(series(m.plant, prob.controller)).real < 0)
        ref = poly_delay_margin(L.num[0][0], L.den[0][0]) if stable else 0.0
        assert margin == pytest.approx(ref, rel=1e-6, abs=1e-12)
    assert sm.worst == min(sm.margins) and sm.nominal == pytest.approx(0.1602, abs=1e-4)
    # C3 cancels the plant's zero: moving the sensor 5 mm destabilizes it (its ||S|| is 744)
    assert sm.worst == 0.0 and sm.worst_label != "nominal"
    path = tmp_path / "set.toml"
    path.write_text(SET_WITH_C3)
    assert main(["margin", str(path), "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)["plant_set"]
    assert out["worst"] == sm.worst and out["worst_plant"] == sm.worst_label and len(out["plants"]) == 8
