"""Time responses of delayed linear loops against closed forms and the independent DDE solver."""

import math

import control
import numpy as np
import pytest

import paper_cases as pc
from independent import dde_rightmost_root, growth_rate, realization, simulate_dde
from synth.analysis import delay_margin
from synth.errors import InvalidSystemError
from synth.lti import series
from synth.timedomain import disturbance_response, loop_response, method_of_steps, step_response


def test_first_two_intervals_match_the_closed_form():
    # L = k/(s + 1), e = 1 - y(t - h):  y = k (1 - e^{-t}) on [0, h], and on [h, 2h]
    # y = k - k^2 + k^2 (t - h) e^{-(t - h)} + (k^2 - k e^{-h}) e^{-(t - h)}
    k, h = 2.0, 0.5
    r = step_response(control.tf([k], [1, 1]), h, 2 * h, samples=201)
    t = r.t
    first = t <= h
    np.testing.assert_allclose(r.output[first], k * (1 - np.exp(-t[first])), atol=1e-8)
    s = t[~first] - h
    second = k - k**2 + k**2 * s * np.exp(-s) + (k**2 - k * math.exp(-h)) * np.exp(-s)
    np.testing.assert_allclose(r.output[~first], second, atol=1e-8)


def test_free_response_matches_independent_dde_and_converges_to_it():
    L = control.minreal(pc.plant() * pc.c3(), verbose=False)
    A, B, C = realization(L.num[0][0], L.den[0][0])
    h, T = 0.1, 1.5
    x0 = np.ones(A.shape[0])
    r = loop_response(control.ss(A, B, C, 0), h, T, kind="initial", x0=x0, samples=301)
    errors = []
    for m in (250, 1000):
        t, y = simulate_dde(A, B, C, h, T=T, dt=h / m, x0=x0)
        errors.append(np.max(np.abs(np.interp(r.t, t, y) - r.output)) / np.max(np.abs(y)))
    # the second-order reference approaches the method of steps as its step shrinks
    assert errors[1] < errors[0] / 4
    assert errors[1] < 1e-3


@pytest.mark.parametrize("kappa", [1.0, 1.09])
def test_step_and_disturbance_settle_below_the_margin(kappa):
    L = series(pc.plant(), pc.c3(kappa))
    dm = delay_margin(L).margin
    L0 = L(0.0).real
    for h in (0.0, 0.5 * dm):
        T = 40.0 if h == 0 else 500 * h  # samples every h / 10
        st = step_response(L, h, T, samples=5001)
        di = disturbance_response(L, h, T, samples=5001)
        assert st.final_value == pytest.approx(L0 / (1 + L0))
        assert di.final_value == pytest.approx(1 / (1 + L0))
        if h > 0:  # (at h = 0, C3's loop has a pole at -0.0059: it settles only after minutes)
            assert st.output[-1] == pytest.approx(st.final_value, rel=1e-3)
            assert di.output[-1] == pytest.approx(di.final_value, rel=1e-3, abs=1e-6)
        # 1 - 1/(1 + L e^{-hs}) = e^{-hs} L/(1 + L e^{-hs}): y_d(t) = 1 - y_step(t - h)
        shift = 0 if h == 0 else 10
        shifted = np.concatenate([np.zeros(shift), st.output[:st.output.size - shift]])
        np.testing.assert_allclose(di.output, 1.0 - shifted, atol=1e-5 * st.peak)


def test_growth_beyond_the_margin_matches_the_rightmost_root():
    L = control.minreal(pc.plant() * pc.c3(), verbose=False)
    dm = delay_margin(series(pc.plant(), pc.c3())).margin
    h = 1.15 * dm
    A, B, C = realization(L.num[0][0], L.den[0][0])
    rate = dde_rightmost_root(A, B, C, h, N=60).real
    assert rate > 0
    r = loop_response(control.ss(A, B, C, 0), h, 12.0, kind="initial", x0=np.ones(A.shape[0]), samples=4001)
    assert growth_rate(r.t, r.output) == pytest.approx(rate, rel=0.05)


def test_zero_delay_is_the_ordinary_closed_loop():
    L = control.tf([3.0], [1, 2, 1])
    r = step_response(L, 0.0, 8.0, samples=81)
    T = control.feedback(L, 1)
    _, y = control.step_response(T, r.t)
    np.testing.assert_allclose(r.output, y, atol=1e-7)


def test_method_of_steps_history_and_stop():
    # x' = -v, v(t) = x(t - 1), history 1: on [0, 1] x = 1 - t exactly, then x = 1 - t + (t - 1)^2 / 2
    traj = method_of_steps(lambda t, x, v: np.array([-v]), lambda t, x: x[0], [1.0], 1.0, 2.0,
                           history=lambda t: 1.0)
    t = np.linspace(0, 2, 21)
    exact = np.where(t <= 1, 1 - t, 1 - t + (t - 1) ** 2 / 2)
    np.testing.assert_allclose(traj.state(t)[0], exact, atol=1e-9)
    stopped = method_of_steps(lambda t, x, v: np.array([-v]), lambda t, x: x[0], [1.0], 1.0, 2.0,
                              history=lambda t: 1.0, stop=lambda t, x: x[0] - 0.5)
    assert stopped.stopped and stopped.t_end == pytest.approx(0.5)


def test_bad_input():
    with pytest.raises(InvalidSystemError, match="strictly proper"):
        step_response(control.tf([0.5, 1], [1, 1]), 0.1)
    with pytest.raises(InvalidSystemError, match="kind"):
        loop_response(control.tf([1], [1, 1]), 0.1, kind="ramp")
    with pytest.raises(InvalidSystemError, match="delay"):
        step_response(control.tf([1], [1, 1]), -0.1)
    with pytest.raises(InvalidSystemError, match="x0"):
        loop_response(control.tf([1], [1, 1]), 0.1, kind="initial", x0=[1, 2])


def test_plot_and_dict():
    r = step_response(control.tf([2.0], [1, 1]), 0.5, 5.0, samples=51)
    fig = r.plot()
    assert fig.axes and fig.axes[0].lines
    d = r.to_dict()
    assert d["kind"] == "step" and len(d["t"]) == 51


def test_dense_evaluator_is_the_dense_output_bit_for_bit():
    # the method of steps reads the previous interval through dense_evaluator: the same numbers as
    # the solver's own dense output, at step ends, between them and outside the interval
    import scipy.integrate as sint

    from synth.timedomain import dense_evaluator

    A = np.array([[0.0, 1.0, 0.0], [-4.0, -0.3, 1.0], [0.0, 0.0, -50.0]])
    res = sint.solve_ivp(lambda t, x: A @ x + np.array([0.0, np.sin(3 * t), 1.0]), (0.2, 1.7), [1.0, 0.0, 2.0],
                         method="Radau", rtol=1e-6, atol=1e-10, dense_output=True)
    fast = dense_evaluator(res.sol)
    assert fast is not res.sol and len(res.sol.interpolants) > 5  # the fast path is taken
    ts = np.concatenate([res.t, np.linspace(0.1, 1.8, 997), (res.t[1:] + res.t[:-1]) / 2])
    for t in ts:
        assert np.array_equal(fast(float(t)), res.sol(t))
    # another method's dense output is evaluated by itself
    other = sint.solve_ivp(lambda t, x: -x, (0.0, 1.0), [1.0], method="RK45", dense_output=True)
    assert dense_evaluator(other.sol) is other.sol


def test_lapack_radau_is_scipys_radau_bit_for_bit():
    # a stiff nonlinear system (a fast linear part beside a pendulum): the same steps, the same
    # numbers, the same factorization count; a right-hand side turning NaN ends as in scipy
    import scipy.integrate as sint

    from synth.timedomain import LapackRadau

    def f(t, x):
        return np.array([x[1], -9.81 * np.sin(x[0]) + 1e3 * x[2], -2e5 * x[2] + np.cos(40 * t) + x[0]])

    runs = [sint.solve_ivp(f, (0.0, 2.0), [0.3, 0.0, 0.0], method=m, rtol=1e-7, atol=1e-10, dense_output=True)
            for m in ("Radau", LapackRadau)]
    a, b = runs
    assert a.success and b.success and a.nlu == b.nlu > 10 and a.nfev == b.nfev
    assert np.array_equal(a.t, b.t) and np.array_equal(a.y, b.y)
    assert np.array_equal(a.sol(np.linspace(0, 2, 301)), b.sol(np.linspace(0, 2, 301)))

    def bad(t, x):
        return np.array([np.nan if t > 0.1 else -x[0]])

    outcomes = []
    for m in ("Radau", LapackRadau):
        try:
            r = sint.solve_ivp(bad, (0.0, 1.0), [1.0], method=m)
            outcomes.append((r.status, r.message, r.t.tolist(), np.isnan(r.y).tolist()))
        except ValueError as exc:
            outcomes.append(("raised", str(exc)))
    assert outcomes[0] == outcomes[1]
