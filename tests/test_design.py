"""Design engine: known answers, paper structure, exact re-verification, infeasible bounds."""

import json
import math
import subprocess
import sys

import control
import numpy as np
import pytest

from synth.analysis import delay_margin, peak_sensitivity, stability_intervals
from synth.design import design, make_parameterization, paper_seeds, verify_controller
from synth.errors import InfeasibleError
from synth.lti import series
from synth.plants import paper_plant

P1281 = paper_plant(1.281)


def _reverify(plant, res, M=None):
    """Independent re-check of a verified result with the exact analysis."""
    C = res.controller
    assert np.all(np.roots(C.den[0][0]).real < 0), "controller must be stable"
    L = series(plant, C)
    dm = delay_margin(L)
    assert dm.stable_at_zero
    assert dm.margin == pytest.approx(res.delay_margin, rel=1e-9)
    ivs = stability_intervals(L, 1.5 * dm.margin)
    assert ivs.intervals[0].lower == 0.0
    assert ivs.intervals[0].upper == pytest.approx(dm.margin, rel=1e-9)
    assert ivs.is_stable(0.99 * dm.margin) and not ivs.is_stable(1.01 * dm.margin)
    ps = peak_sensitivity(L)
    assert ps.peak == pytest.approx(res.peak_sensitivity, rel=1e-9)
    if M is not None:
        assert ps.peak <= M * (1 + 1e-9)


def test_parameterizations_reproduce_c3():
    C3 = paper_seeds(P1281)[0][1]
    w = np.logspace(-2, 4, 50)
    ref = C3(1j * w)
    for structure, order in (("general", 3), ("paper", 1)):
        par = make_parameterization(P1281, structure, order)
        x = par.from_controller(C3)
        assert x is not None
        C = par.controller(x)
        assert np.allclose(C(1j * w), ref, rtol=1e-5), structure
        assert par.controller_order == 3


@pytest.mark.slow
def test_first_order_plant_bracket():
    # P = 1/(s - 1): a constant gain k > 1 gives DM = atan(w)/w, w = sqrt(k^2 - 1) -> 1 as k -> 1;
    # no LTI controller exceeds 2/a = 2 (Middleton and Miller).  A stable first-order controller
    # must land in [0.95, 2).
    P = control.tf([1.0], [1.0, -1.0])
    # one start (with starts=2 both random starts ended at the same 1.8858 s; it is random #1)
    res = design(P, order=1, structure="general", starts=1, seed=1, time_limit=20)
    assert res.status == "verified"
    assert 0.95 <= res.delay_margin < 2.0
    _reverify(P, res)


def test_paper_structure_reaches_016():
    res = design(P1281, order=1, structure="paper", starts=1, time_limit=20)
    assert res.status == "verified"
    assert res.delay_margin >= 0.16
    _reverify(P1281, res)


def test_general_order3_no_bound_beats_paper():
    # 6 trust-region rounds from the paper's C3 (0.1602 s) reach 0.2082 s (10: 0.2102 s; converged:
    # 0.2105 s in 37): the general structure's reference design of the time-scaling test below
    res = _unscaled_reference()
    assert res.settings.structure == "general" and res.best_seed == "paper C3"
    assert res.status == "verified"
    assert res.delay_margin >= 0.20
    _reverify(P1281, res)
    d = json.loads(json.dumps(res.to_dict(), default=float))
    assert d["ko"] == 1.0 and len(d["controller"]["den"]) == 4


@pytest.mark.slow
def test_bound_13_reaches_target_and_verifies():
    # issue-5 target at ||S|| <= 13 (>= 0.19); one start from the Nevanlinna-Pick controller
    # (||S|| = 5.68, margin 0.017; with a bound the first start is its homotopy in M) must climb
    # along the bound, which must hold exactly
    # at most 800 IPOPT iterations for the homotopy start (twice start_iteration_limit; exactly
    # reproducible): 0.2033 s (1000: 0.2039 s; 600: 0.1692 s; converged, 0.2059 s, in 2569
    # iterations and ~20 s of CPU)
    res = design(P1281, order=3, max_sensitivity=13.0, starts=1, start_iteration_limit=400)
    assert res.status == "verified"
    assert res.best_seed == "Nevanlinna-Pick + homotopy in M"
    assert res.peak_sensitivity <= 13.0
    assert res.peak_sensitivity > 12.9  # the bound is active at the optimum
    assert res.delay_margin >= 0.19
    _reverify(P1281, res, 13.0)


def test_level_frequencies_and_narrow_peaks():
    # S = den / (den + num) of a loop with a lightly damped resonance: the level crossings must
    # satisfy |S| = level (checked by evaluating S), and the peak finder must find the Hamiltonian
    # peak although the grid is far too coarse to resolve it
    from synth.design.refine import level_frequencies, sensitivity_peaks

    P = control.tf([1.0], [1.0, 0.002, 1.0])  # resonance at 1 rad/s, relative width 1e-3
    C = control.tf([0.05], [1.0])
    L = series(P, C)
    num, den = L.num[0][0], L.den[0][0]  # series returns a control.TransferFunction
    S = lambda w: np.abs(np.polyval(den, 1j * w) / np.polyval(np.polyadd(den, num), 1j * w))
    ps = peak_sensitivity(L)
    level = 0.5 * ps.peak
    wl = level_frequencies(num, den, level)
    assert len(wl) == 2
    assert np.allclose(S(wl), level, rtol=1e-8)
    grid = np.logspace(-2, 2, 41)  # 10 points per decade: misses the resonance
    assert S(grid).max() < 0.5 * ps.peak
    pk = sensitivity_peaks(S, grid, level, list(wl))
    assert len(pk) == 1
    assert pk[0][1] == pytest.approx(ps.peak, rel=1e-8)
    assert pk[0][0] == pytest.approx(ps.frequency, rel=1e-6)


def test_infeasible_bound_raises():
    with pytest.raises(InfeasibleError, match="Nevanlinna-Pick"):
        design(P1281, max_sensitivity=5.5)


def test_verify_controller_flags_violations():
    C3 = paper_seeds(P1281)[0][1]
    v = verify_controller(P1281, C3, max_sensitivity=100.0)
    assert not v.verified and "exceeds" in v.reason
    assert v.delay_margin == pytest.approx(0.1602, abs=5e-5)


def test_cli_infeasible_exit_3(tmp_path):
    r = subprocess.run([sys.executable, "-m", "synth.cli", "design", "problems/design_z1281_M20.toml",
                        "--max-sensitivity", "5"], capture_output=True, text=True,
                       cwd=str(__import__("pathlib").Path(__file__).resolve().parents[1]))
    assert r.returncode == 3  # InfeasibleError: exit status 3 (2 is bad input)
    assert "Nevanlinna-Pick" in r.stderr


# --------------------------------------------------------------------------- issue 10


def _unscaled_reference():
    """Computed once per run (:mod:`shared_memo`: under pytest-xdist, once for both workers)."""
    from shared_memo import shared

    return shared("test_design._unscaled_reference: paper_plant(1.281), order 3, 1 start, 6 rounds",
                  lambda: design(P1281, order=3, starts=1, max_rounds=6, time_limit=300, start_time_limit=300))


@pytest.mark.parametrize("alpha", [1e-2, 50.0, 1e2])
def test_time_scaled_plant_gives_the_scaled_design(alpha):
    # P_a(s) = P(s / alpha): poles and zeros times alpha, gain ko alpha^2.  Its loops are those of P
    # with time divided by alpha, so the same settings must give margin_a * alpha = margin (1 %);
    # short budgets of rounds (not of time) so the two runs do the same work
    kw = dict(order=3, starts=1, max_rounds=6, time_limit=300, start_time_limit=300)
    ref = _unscaled_reference()
    Pa = paper_plant(1.281 * alpha, p1=2.24 * alpha, p2=6.101 * alpha, ko=alpha ** 2)
    res = design(Pa, **kw)
    assert ref.status == "verified" and res.status == "verified"
    assert res.delay_margin * alpha == pytest.approx(ref.delay_margin, rel=0.01)
    assert res.peak_sensitivity == pytest.approx(ref.peak_sensitivity, rel=0.01)
    # independent check on the scaled loop: closed-loop roots, and the crossovers of |L| = 1
    # found by sign changes on a dense grid and brentq, margin = min psi(w_c) / w_c
    assert res.delay_margin == pytest.approx(_margin_by_crossovers(Pa, res.controller, 2.6 * alpha), rel=1e-7)


def _margin_by_crossovers(P, C, wc):
    import scipy.optimize as so

    n = np.polymul(P.num[0][0], C.num[0][0])
    d = np.polymul(P.den[0][0], C.den[0][0])
    assert np.all(np.roots(np.polyadd(d, n)).real < 0)
    assert np.all(np.roots(C.den[0][0]).real < 0)
    L = lambda w: np.polyval(n, 1j * w) / np.polyval(d, 1j * w)
    f = lambda w: np.log(np.abs(L(w)))
    w = np.logspace(math.log10(wc) - 4, math.log10(wc) + 7, 200001)
    v = f(w)
    idx = np.flatnonzero(np.sign(v[:-1]) != np.sign(v[1:]))
    assert idx.size >= 1
    margins = []
    for i in idx:
        r = so.brentq(f, w[i], w[i + 1], xtol=1e-14 * w[i], rtol=1e-15)
        margins.append(np.mod(np.angle(L(r)) + math.pi, 2 * math.pi) / r)
    return min(margins)


def test_fast_controller_poles_keep_their_degree():
    # a fifth-order controller with poles up to 1e5 w0: its denominator spans ~1e-25 to 1 when
    # written with unit DC gain; the degree must come from the structure, not the magnitudes
    par = make_parameterization(P1281, "general", 5)
    x = np.zeros(par.size)
    x[:6] = [0.1, -0.2, 0.3, 0.4, 1.0, 0.5]  # numerator coefficients (in s / w0)
    logs = [math.log(1e5), math.log(0.5), math.log(3e4), math.log(0.7), math.log(2e4)]
    x[6:] = logs
    C = par.controller_rational(x)
    assert len(C.den) == 6 and len(C.num) == 6
    w0 = par.w0
    expect = []
    for w, zeta in ((1e5 * w0, 0.5), (3e4 * w0, 0.7)):
        expect += list(np.roots([1.0, 2 * zeta * w, w * w]))
    expect.append(-2e4 * w0)
    got = np.sort_complex(C.poles())
    assert np.allclose(got, np.sort_complex(np.array(expect)), rtol=1e-6)
    v = verify_controller(P1281, C)
    assert len(v.controller_poles) == 5 and v.controller_stable


def test_not_strongly_stabilizable_is_diagnosed_first():
    # (s - 2)/((s - 1)(s - 3)(s + 4)): one real unstable pole (3) between the real RHP zeros 2 and
    # infinity, an odd count: no stable controller stabilizes it (parity interlacing)
    from synth.errors import NotStronglyStabilizableError
    from synth.pareto import pareto_sweep

    P = ([1.0, -2.0], np.polymul(np.polymul([1.0, -1.0], [1.0, -3.0]), [1.0, 4.0]))
    with pytest.raises(NotStronglyStabilizableError, match="3") as e:
        design(P, time_limit=600)
    assert "2" in str(e.value)
    with pytest.raises(NotStronglyStabilizableError):
        pareto_sweep(P, [5.0, 10.0], time_limit=600)


def test_a_failing_start_is_recorded_and_the_design_continues(monkeypatch):
    # the second start raises inside the engine: the first start's verified controller is kept
    from synth.design.local import LocalProblem
    from synth.errors import SolverError

    real = LocalProblem.run
    calls = []

    def flaky(self, x0, bound, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise SolverError("injected failure")
        return real(self, x0, bound, **kw)

    monkeypatch.setattr(LocalProblem, "run", flaky)
    res = design(P1281, order=3, starts=2, max_rounds=4, time_limit=300)
    assert [s.status for s in res.starts] == ["ok", "error"]
    assert "injected failure" in res.starts[1].error
    assert res.status == "verified"
    _reverify(P1281, res)


def test_settings_validation_names_the_field():
    from synth.design import DesignSettings
    from synth.errors import InvalidSystemError, ProblemFileError

    bad = [("order", "three"), ("order", 2.9), ("order", True), ("time_limit", "abc"),
           ("time_limit", math.nan), ("time_limit", math.inf), ("max_sensitivity", [1, 2]),
           ("strictly_proper", "false"), ("seed", -1), ("starts", 0), ("structure", "pi"),
           ("ipopt_options", {"tol": math.nan})]
    for key, value in bad:
        with pytest.raises(ProblemFileError, match=f"f.toml.*{key.split('.')[0]}"):
            DesignSettings.from_mapping({key: value}, source="f.toml")
        with pytest.raises(InvalidSystemError, match=key):
            DesignSettings(**{key: value})
    with pytest.raises(ProblemFileError, match="'ordr'"):
        DesignSettings.from_mapping({"ordr": 3}, source="f.toml")
    with pytest.raises(InvalidSystemError, match="'ordr'"):
        design(P1281, ordr=3)
    s = DesignSettings.from_mapping({"order": 4, "max_sensitivity": 13})
    assert (s.order, s.max_sensitivity, s.starts) == (4, 13.0, DesignSettings().starts)
    assert s.replace(seed=3).seed == 3 and s.seed == 0
    assert s.ipopt()["ipopt.max_cpu_time"] == s.ipopt_max_cpu_time


@pytest.mark.parametrize("toml_line,flag,key", [
    ('order = "three"', None, "order"), ('time_limit = "abc"', None, "time_limit"),
    ("max_sensitivity = [1, 2]", None, "max_sensitivity"), ('strictly_proper = "false"', None, "strictly_proper"),
    ("order = 2.9", None, "order"), ("ordr = 3", None, "ordr"), (None, ["--time-limit", "nan"], "time_limit"),
    (None, ["--seed=-1"], "seed"),
])
def test_cli_bad_design_settings_exit_2_one_line(tmp_path, toml_line, flag, key):
    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    lines = (root / "problems" / "design_z1281_M20.toml").read_text().splitlines()
    if toml_line is not None:
        name = toml_line.split("=")[0].strip()
        lines = [l for l in lines if l.split("=")[0].strip() != name]
        lines.insert(lines.index("[design]") + 1, toml_line)
    f = tmp_path / "p.toml"
    f.write_text("\n".join(lines) + "\n")
    r = subprocess.run([sys.executable, "-m", "synth.cli", "design", str(f)] + (flag or []),
                       capture_output=True, text=True, cwd=str(root))
    assert r.returncode == 2, r.stderr
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in r.stderr, r.stderr
    assert key in err[0]


def test_cli_not_strongly_stabilizable_exit_2(tmp_path):
    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    f = tmp_path / "nss.toml"
    f.write_text('name = "nss"\n[plant]\nfamily = "rational"\nnum = [1, -2]\nden = [1, 0, -13, 12]\n')
    for cmd in (["design", str(f)], ["pareto", str(f), "--bounds", "6,10"]):
        r = subprocess.run([sys.executable, "-m", "synth.cli"] + cmd, capture_output=True, text=True, cwd=str(root))
        assert r.returncode == 2
        err = r.stderr.strip().splitlines()
        assert len(err) == 1 and "parity interlacing" in err[0] and "3" in err[0], r.stderr


def test_stopping_rule_ends_when_starts_agree(monkeypatch):
    # every local run returns its starting point as a KKT point (no NLP): the seeds are tried best
    # first, so after the first start no converged start improves the margin and the design must
    # stop after 1 + stop_patience starts with the margin of the full run
    from synth.design.local import LocalProblem, LocalRun

    def at_start(self, x0, bound, **kw):
        return LocalRun(best=self.evaluate(x0), rounds=1, nlp_solves=0, iterations=0, kkt=True)

    monkeypatch.setattr(LocalProblem, "run", at_start)
    kw = dict(order=3, starts=6, max_sensitivity=1000.0, time_limit=300)
    a = design(P1281, stop_patience=2, stop_agree=0, **kw)
    b = design(P1281, stop_on_convergence=False, **kw)
    assert b.stop_reason == "starts exhausted" and len(b.starts) == 6
    assert a.stop_reason == "converged: 2 starts without improvement" and len(a.starts) == 3
    # the homotopy start (first with a bound) and the plain seed end at the same point: two
    # converged starts agree on the best margin, which ends the design after them by default
    c = design(P1281, **kw)
    assert c.stop_reason == "converged: 2 starts agree" and len(c.starts) == 2
    assert c.starts[0].seed.endswith("homotopy in M") and c.starts[0].delay_margin == c.starts[1].delay_margin
    assert c.delay_margin == b.delay_margin
    assert a.status == b.status == "verified"
    assert a.delay_margin == b.delay_margin
    # the margin of the first (best) seed is the exact one of its controller
    assert a.delay_margin == pytest.approx(delay_margin(series(P1281, a.controller)).margin, rel=1e-9)


@pytest.mark.slow
def test_workers_give_the_serial_result():
    P = control.tf([1.0], [1.0, -1.0])
    kw = dict(order=2, starts=4, seed=3, max_rounds=5, time_limit=300, start_time_limit=300,
              stop_on_convergence=False)
    a = design(P, **kw)
    b = design(P, workers=2, **kw)
    assert [s.seed for s in a.starts] == [s.seed for s in b.starts]
    assert [s.delay_margin for s in a.starts] == [s.delay_margin for s in b.starts]
    assert a.delay_margin == b.delay_margin
    assert np.array_equal(a.controller.num[0][0], b.controller.num[0][0])
