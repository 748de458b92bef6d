"""Order continuation: seeds that are the lower-order controller, designs never worse than it."""

import control
import numpy as np
import pytest

from independent import poly_delay_margin
from synth.design import DesignSettings
from synth.design.continuation import design_orders
from synth.design.seeds import continuation_seeds
from synth.errors import InvalidSystemError, SynthError

# one unstable pole, one RHP zero beyond it: strongly stabilizable, ceiling 2/p - 2/z = 4/3 s
PLANT = control.tf([1.0, -3.0], np.polymul([1.0, -1.0], [1.0, 2.0]))
C1 = control.tf([-0.9, -0.9], [0.1, 1.0])  # stabilizes PLANT (margin 0.128 s)


def _margin(cnum, cden):
    """The loop's delay margin by the independent polynomial method."""
    return poly_delay_margin(np.polymul(PLANT.num[0][0], cnum), np.polymul(PLANT.den[0][0], cden))


def test_continuation_seeds_are_the_controller_at_every_placement():
    from synth.analysis import delay_margin
    from synth.lti import series

    m1 = delay_margin(series(PLANT, C1)).margin
    assert 0 < m1 == pytest.approx(_margin(C1.num[0][0], C1.den[0][0]), rel=1e-9)
    seeds = continuation_seeds(PLANT, C1, 3, placements=(0.1, 1.0, 10.0))
    assert [n for n, _ in seeds] == ["continuation x 0.1", "continuation x 1", "continuation x 10"]
    w = np.logspace(-2, 3, 400)
    ref = np.polyval(C1.num[0][0], 1j * w) / np.polyval(C1.den[0][0], 1j * w)
    for _, C in seeds:
        assert len(C.den) - 1 == 3  # two cancelling pairs: order 1 -> 3
        got = np.polyval(C.num, 1j * w) / np.polyval(C.den, 1j * w)
        assert np.max(np.abs(got - ref) / np.abs(ref)) < 1e-12
        assert _margin(C.num, C.den) == pytest.approx(m1, rel=1e-9)  # independent polynomial margin


def test_continuation_seeds_of_an_order_already_reached_are_none():
    assert continuation_seeds(PLANT, C1, 1) == []
    with pytest.raises(SynthError):
        continuation_seeds(PLANT, C1, 2, placements=(-1.0,))


def test_design_orders_never_worse_than_the_lower_order_and_merit_is_exact():
    st = DesignSettings(starts=1, time_limit=60.0, start_time_limit=30.0, max_rounds=8)
    res = design_orders(PLANT, [1, 2], st)
    assert res.orders == (1, 2) and len(res.results) == 2
    m = res.delay_margins
    assert m[0] > 0 and m[1] >= m[0] * (1 - 1e-12)
    assert m[1] < 4.0 / 3.0  # below the ceiling 2/p - 2/z
    for r in res.results:
        assert r.status == "verified"
        # the engine's own (normalized) figure of the returned start is the exact margin of
        # the controller it returned, re-verified in seconds
        rec = [s for s in r.starts if s.seed == r.best_seed]
        assert rec and max(s.delay_margin for s in rec) == pytest.approx(r.delay_margin, rel=1e-9)
        assert _margin(r.controller.num[0][0], r.controller.den[0][0]) == pytest.approx(r.delay_margin, rel=1e-7)
    d = res.to_dict()
    assert d["orders"] == [1, 2] and d["delay_margins"] == list(m)


def test_design_orders_refuses_bad_orders():
    with pytest.raises(InvalidSystemError):
        design_orders(PLANT, [2, 2])
    with pytest.raises(InvalidSystemError):
        design_orders(PLANT, [1, 2], DesignSettings(structure="leadlag"))


def test_lower_order_seed_padded_exactly():
    """``from_controller`` pads a lower-order controller with cancelling pairs: the same controller."""
    from synth.design.parameterize import make_parameterization
    from synth.design.seeds import paper_seeds
    from synth.plants import paper_plant

    P = paper_plant(1.281)
    C3 = paper_seeds(P)[0][1]
    w = np.logspace(-2, 4, 60)
    ref = C3(1j * w)
    for order in (4, 6):
        par = make_parameterization(P, "general", order)
        C = par.controller(par.from_controller(C3))
        assert C.den[0][0].size - 1 == order
        assert np.max(np.abs(C(1j * w) - ref) / np.abs(ref)) < 1e-12


@pytest.mark.parametrize("alpha", [0.01, 100.0])
def test_continuation_seeds_are_time_scale_covariant(alpha):
    """For ``P(s / alpha)`` and ``C(s / alpha)`` the seeds are the seeds of ``P``, ``C`` time-scaled."""
    def scaled(num, den):  # G(s / alpha)
        num, den = np.asarray(num, float), np.asarray(den, float)
        n = num * alpha ** -np.arange(len(num) - 1, -1, -1.0)
        d = den * alpha ** -np.arange(len(den) - 1, -1, -1.0)
        return control.tf(n / d[0], d / d[0])

    Ps = scaled(PLANT.num[0][0], PLANT.den[0][0])
    Cs = scaled(C1.num[0][0], C1.den[0][0])
    w = np.logspace(-2, 3, 200)
    for (n1, S1), (n2, S2) in zip(continuation_seeds(PLANT, C1, 2), continuation_seeds(Ps, Cs, 2)):
        assert n1 == n2
        ref = np.polyval(S1.num, 1j * w) / np.polyval(S1.den, 1j * w)
        got = np.polyval(S2.num, 1j * w * alpha) / np.polyval(S2.den, 1j * w * alpha)
        assert np.max(np.abs(got - ref) / np.abs(ref)) < 1e-9


def _cli(args, tmp_path):
    import subprocess
    import sys

    prob = tmp_path / "p.toml"
    prob.write_text('name = "one pole one zero"\n[plant]\nfamily = "rational"\nnum = [1.0, -3.0]\n'
                    'den = [1.0, 1.0, -2.0]\n')
    return subprocess.run([sys.executable, "-m", "synth.cli", "design", str(prob)] + args,
                          capture_output=True, text=True, timeout=300)


def test_cli_continue_from(tmp_path):
    import json

    r = _cli(["--order", "2", "--continue-from", "1", "--starts", "1", "--max-rounds", "8", "--json"], tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("synth design: order 1:")]
    m1 = float(lines[0].split(":")[2].split()[0])
    assert out["order"] == 2 and out["status"] == "verified"
    assert m1 * (1 - 1e-5) <= out["delay_margin"] < 4.0 / 3.0
    assert _margin(out["controller"]["num"], out["controller"]["den"]) == pytest.approx(out["delay_margin"], rel=1e-7)


def test_cli_continue_from_refuses_an_order_not_below(tmp_path):
    r = _cli(["--order", "2", "--continue-from", "2"], tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--continue-from" in r.stderr
