"""The nonlinear acrobot simulator: its model, its delayed loop, and its verdicts at the delay margin."""

import json
from pathlib import Path

import control
import numpy as np
import pytest

from independent import simulate_dde
from synth.analysis import delay_margin
from synth.cli import main
from synth.core.serialize import dumps
from synth.core.status import SimulationStatus
from synth.errors import InvalidSystemError
from synth.lti import series
from synth.plants import AcrobotParams, acrobot, sensor_positions_for_zero
from synth.problems import load
from synth.simulate import acrobot_acceleration, balanced_controller, simulate, sweep_delay

PROBLEM = Path(__file__).resolve().parent.parent / "problems" / "acrobot_c3.toml"
FAST = dict(rtol=1e-6, atol=1e-10)  # tolerances of the verdict tests (their answers are far from them)


def fd_linearization(lr, p, eps=1e-6):
    """Central finite differences of the simulator's equations at the upright equilibrium."""
    def f(x, u):
        return np.concatenate([x[2:], acrobot_acceleration(x[:2], x[2:], u, p)])

    x0 = np.zeros(4)
    A = np.column_stack([(f(x0 + eps * e, 0.0) - f(x0 - eps * e, 0.0)) / (2 * eps) for e in np.eye(4)])
    B = ((f(x0, eps) - f(x0, -eps)) / (2 * eps)).reshape(4, 1)
    C = np.array([[p.l1 + lr, lr, 0.0, 0.0]])
    return A, B, C


def paper_c3_at_acrobot(z=1.281):
    """The paper's C3 (eq. 14) divided by the acrobot's gain, at the sensor position giving z."""
    (lr,) = sensor_positions_for_zero(z)
    P = acrobot(lr)
    ko = P.num[0][0][0]
    num = 0.6258 / ko * np.polymul([1, 14.6], np.polymul([1, 2.24], [1, 6.101]))
    den = np.polymul([1, z], np.polymul([1e-3, 1], [1e-3, 1]))
    return lr, control.tf(num, den)


@pytest.mark.parametrize("lr,params", [(0.53, AcrobotParams()), (0.2, AcrobotParams()),
                                       (1.2, AcrobotParams(m1=1.3, m2=0.8, lc2=0.9, I2=0.3))])
def test_linearization_equals_plants_acrobot(lr, params):
    A, B, C = fd_linearization(lr, params)
    P = acrobot(lr, params)
    w = np.array([0.3, 1.0, 3.0, 10.0])
    ref = control.ss(A, B, C, 0.0)(1j * w)
    np.testing.assert_allclose(P(1j * w), ref, rtol=1e-6)


def test_balanced_realization_is_the_controller():
    _, C3 = paper_c3_at_acrobot()
    Cb = balanced_controller(C3)
    w = np.logspace(-2, 4, 30)
    np.testing.assert_allclose(Cb(1j * w), C3(1j * w), rtol=1e-8)
    # balanced: equal, diagonal gramians
    Wc = control.gram(Cb, "c")
    Wo = control.gram(Cb, "o")
    np.testing.assert_allclose(Wc, Wo, rtol=1e-6, atol=1e-9 * np.max(np.abs(Wc)))
    np.testing.assert_allclose(Wc, np.diag(np.diag(Wc)), atol=1e-6 * np.max(np.abs(Wc)))


def test_small_motion_matches_independent_dde_of_the_linearized_loop():
    """At tiny amplitude the nonlinear loop is its linearization: compare with tests/independent.py."""
    lr, C3 = paper_c3_at_acrobot()
    h, T, a = 0.12, 2.5, 1e-7
    res = simulate(C3, lr=lr, delay=h, duration=T, x0=(a, 0, 0, 0), samples=501, rtol=1e-8, atol=1e-16,
                   settle_tolerance=1.0)
    # the loop P C with the plant's finite-difference linearization and the balanced controller:
    # states [theta, theta', xc], input e = -y(t - h), controller state -xc of the simulator's
    Ap, Bp, Cp = fd_linearization(lr, AcrobotParams())
    Cb = balanced_controller(C3)
    Ac, Bc, Cc, Dc = (np.asarray(m, float) for m in (Cb.A, Cb.B, Cb.C, Cb.D))
    n = Ac.shape[0]
    A = np.block([[Ap, Bp @ Cc], [np.zeros((n, 4)), Ac]])
    B = np.vstack([Bp * Dc[0, 0], Bc])
    C = np.hstack([Cp, np.zeros((1, n))])
    x0 = np.concatenate([[a, 0, 0, 0], np.zeros(n)])
    t, y = simulate_dde(A, B, C, h, T=T, dt=h / 1000, x0=x0)
    ref = np.interp(res.t, t, y)
    scale = np.max(np.abs(ref))
    assert scale > 2 * a  # C3 amplifies the initial offset: a real transient
    assert np.max(np.abs(res.output - ref)) < 2e-3 * scale


@pytest.mark.parametrize("controller", ["paper C3 at z = 1.281", "problem file, 1.09 x"])
def test_verdict_flips_at_the_linear_delay_margin(controller):
    if controller.startswith("paper"):
        lr, C = paper_c3_at_acrobot()
    else:
        prob = load(PROBLEM)
        lr, C = prob.lr, 1.09 * prob.controller
    dm = delay_margin(series(acrobot(lr), C)).margin
    assert 0.1 < dm < 0.2
    a = 1e-3
    settings = dict(lr=lr, duration=16.0, x0=(a, 0, 0, 0), settle_tolerance=a / 5, samples=401, **FAST)
    below = simulate(C, delay=0.97 * dm, **settings)
    above = simulate(C, delay=1.03 * dm, **settings)
    assert below.status == SimulationStatus.BALANCED and below.balanced
    assert below.final_amplitude < a / 5
    assert above.status == SimulationStatus.FELL
    assert above.final_amplitude > 10 * a  # it did not just settle slowly: the motion grew
    assert "not settled" in above.criterion or "reached" in above.criterion


def test_fall_is_detected_and_stops_the_run():
    lr, C3 = paper_c3_at_acrobot()
    res = simulate(C3, lr=lr, delay=0.3, duration=20.0, x0=(0.01, 0, 0, 0), samples=201, **FAST)
    assert res.status == SimulationStatus.FELL
    assert res.fall_time is not None and res.fall_time < 20.0
    assert max(abs(res.theta1[-1]), abs(res.theta2[-1])) == pytest.approx(1.0, abs=1e-6)
    assert res.t[-1] == pytest.approx(res.fall_time)


def test_torque_limit_and_noise():
    lr, C3 = paper_c3_at_acrobot()
    base = dict(lr=lr, delay=0.1, duration=0.6, x0=(0.01, 0, 0, 0), samples=121, **FAST)
    sat = simulate(C3, torque_limit=100.0, **base)
    assert np.max(np.abs(sat.torque)) <= 100.0 + 1e-12
    assert sat.peak_torque == pytest.approx(100.0)  # the kick at t = h (7159 N m unsaturated) is cut
    n1 = simulate(C3, noise=1e-4, seed=3, **base)
    n2 = simulate(C3, noise=1e-4, seed=3, **base)
    n3 = simulate(C3, noise=1e-4, seed=4, **base)
    np.testing.assert_array_equal(n1.theta1, n2.theta1)
    assert np.max(np.abs(n1.theta1 - n3.theta1)) > 0
    # the measurement the controller gets is the output delayed by h plus the noise
    quiet = simulate(C3, **base)
    k, j = 100, 80  # t = 0.5 s and 0.4 s on the 5 ms grid
    assert quiet.t[k] - quiet.t[j] == pytest.approx(0.1)
    assert quiet.measured[k] == pytest.approx(quiet.output[j], rel=1e-9)
    assert np.all(quiet.measured[quiet.t < 0.1 - 1e-12] == 0.0)  # zero history: nothing measured yet
    assert abs(n1.measured[k] - quiet.measured[k]) < 1e-3  # 10 sigma


def test_result_to_dict_is_json():
    lr, C3 = paper_c3_at_acrobot()
    res = simulate(C3, lr=lr, delay=0.05, duration=0.5, samples=11, **FAST)
    d = json.loads(dumps(res))
    assert d["status"] == res.status.value
    assert len(d["series"]["t"]) == 11
    assert "series" not in res.to_dict(series=False)


@pytest.mark.parametrize("kw,match", [({"delay": -1.0}, "delay"), ({"duration": 0.0}, "duration"),
                                      ({"x0": (1, 2)}, "x0"), ({"noise": -1.0}, "noise"),
                                      ({"lr": 3.0}, "lr"), ({"torque_limit": 0.0}, "torque_limit"),
                                      ({"output": "angle"}, "output")])
def test_bad_settings_are_rejected(kw, match):
    lr, C3 = paper_c3_at_acrobot()
    args = dict(lr=lr, duration=1.0)
    args.update(kw)
    with pytest.raises(InvalidSystemError, match=match):
        simulate(C3, **args)


def test_sweep_delay_brackets_the_margin():
    lr, C3 = paper_c3_at_acrobot()
    dm = delay_margin(series(acrobot(lr), C3)).margin
    res = sweep_delay(C3, [0.5 * dm, 1.1 * dm], lr=lr, min_angle=1e-3, max_angle=0.04, angle_tolerance=0.02,
                      duration=5.0, settle_tolerance=1e-2, **FAST)
    assert res.delay_margin == pytest.approx(dm)
    assert res.largest_angle[0] >= 1e-3
    assert res.largest_angle[1] == 0.0  # beyond the linear margin not even a small angle is recovered
    assert not res.unsettled[0]


def test_cli_simulate(tmp_path, capsys):
    png = tmp_path / "sim.png"
    code = main(["simulate", str(PROBLEM), "--delay", "0.1", "--duration", "1", "--json", "--plot", str(png)])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["delay"] == 0.1 and out["status"] in ("balanced", "fell")
    assert png.stat().st_size > 1000


@pytest.mark.parametrize("argv,match", [
    (["--delay", "nan"], "delay"), (["--x0", "1,2"], "x0"), (["--sweep-delay", "0:1"], "sweep-delay"),
    (["--torque-limit", "-1"], "torque-limit"),
])
def test_cli_simulate_bad_input(argv, match, capsys):
    assert main(["simulate", str(PROBLEM)] + argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err


def test_cli_simulate_needs_an_acrobot(capsys):
    c3 = PROBLEM.parent / "c3.toml"
    assert main(["simulate", str(c3)]) == 2
    assert "acrobot" in capsys.readouterr().err


@pytest.mark.parametrize("params", [AcrobotParams(), AcrobotParams(m1=1.3, m2=0.8, lc2=0.9, I2=0.3)])
def test_closed_form_jacobian_equals_finite_differences(params):
    """The solver's Jacobian of the acrobot's accelerations, against central differences of the equations."""
    from synth.simulate import _acceleration, _acceleration_jacobian

    rng = np.random.default_rng(7)
    for x in rng.normal(size=(60, 5)) * [1.0, 1.0, 3.0, 3.0, 20.0]:
        da, db = _acceleration_jacobian(*x, params)
        for i in range(5):
            e = 1e-6 * max(1.0, abs(x[i]))
            xp, xm = x.copy(), x.copy()
            xp[i] += e
            xm[i] -= e
            fd = (np.array(_acceleration(*xp, params)) - np.array(_acceleration(*xm, params))) / (2 * e)
            np.testing.assert_allclose([da[i], db[i]], fd, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("torque_limit", [None, 100.0])
def test_jacobian_run_equals_the_finite_difference_run(monkeypatch, torque_limit):
    """The closed-form Jacobian changes how the implicit solver converges, not the trajectory: the runs agree
    to well within the solver tolerance (saturated torque included: its Jacobian drops the controller states)."""
    import synth.simulate as sim

    lr, C3 = paper_c3_at_acrobot()
    kw = dict(lr=lr, delay=0.1, duration=0.8, x0=(0.01, 0, 0, 0), samples=161, torque_limit=torque_limit,
              rtol=1e-8, atol=1e-12)
    closed = simulate(C3, **kw)
    monkeypatch.setattr(sim, "JACOBIAN", False)
    fd = simulate(C3, **kw)
    scale = np.max(np.abs(fd.theta1))
    assert scale > 0.005
    assert np.max(np.abs(closed.theta1 - fd.theta1)) < 1e-5 * scale
    assert np.max(np.abs(closed.theta2 - fd.theta2)) < 1e-5 * np.max(np.abs(fd.theta2))
    assert closed.status == fd.status
