"""Nyquist and Bode plots: the data objects, ``ax=``, pyplot use, python-control's keywords."""

import dataclasses
import math

import control
import matplotlib.pyplot as plt
import numpy as np
import pytest

from conftest import ROOT
from paper_cases import c3, plant
from synth.analysis import encirclements, stability_intervals
from synth.errors import SynthError
from synth.lti import series
from synth.plots import NyquistResponseData, bode_plot, new_figure, nyquist_plot, nyquist_response
from synth.problems import load

H6 = 0.1575  # the delay of the paper's Fig. 6


@pytest.fixture(scope="module")
def loop_c3():
    """``P C3`` from the shipped problem file (the paper's eq. 14 at z = 1.281)."""
    prob = load(ROOT / "problems" / "c3.toml")
    return series(prob.plant, prob.controller)


@pytest.fixture(autouse=True)
def _close_pyplot():
    plt.close("all")
    yield
    plt.close("all")


def winding_from_curve(L, h, w):
    """Encirclements of -1 read off ``1 + L e^{-jwh}`` on a dense grid (w >= 0 plus its mirror).

    Independent of :func:`synth.analysis.encirclements`: python-control's evaluation and a
    plain phase unwrap; past the grid ``|L| < 1`` so the rest adds less than half a turn.
    """
    G = np.array([complex(control.evalfr(L, 1j * x)) for x in w]) * np.exp(-1j * w * h)
    phi = np.unwrap(np.angle(1.0 + G))
    return round(2.0 * (phi[-1] - phi[0]) / (2.0 * math.pi))


# ------------------------------------------------------------------ nyquist_response


def test_nyquist_count_is_exact_and_the_papers(loop_c3):
    r = nyquist_response(loop_c3, delay=H6)
    assert isinstance(r, NyquistResponseData)
    assert r.count == encirclements(loop_c3, H6) == 2  # the paper's Fig. 6: +2 counter-clockwise
    # independently: python-control's frequency response of the paper's own C3, unwrapped
    w = np.union1d(np.linspace(0.0, 60.0, 30001), np.logspace(-3, 1.8, 2000))
    assert winding_from_curve(plant() * c3(), H6, w) == 2
    assert r.open_loop_unstable == 2 and r.closed_loop_unstable == 0 and r.stable


def test_nyquist_verdict_agrees_with_the_stability_intervals(loop_c3):
    ivs = stability_intervals(loop_c3, 1.0).intervals
    for h in (0.05, H6, 0.17, 0.5):
        inside = any(iv.lower <= h < iv.upper for iv in ivs)
        r = nyquist_response(loop_c3, delay=h)
        assert r.count == encirclements(loop_c3, h)
        assert r.stable == inside, h
    assert nyquist_response(loop_c3, delay=0.17).closed_loop_unstable == 2


def test_nyquist_response_curve_and_omega(loop_c3):
    w = np.array([3.0, 0.5, 1.0, 10.0])
    r = nyquist_response(loop_c3, delay=0.1, omega=w)
    np.testing.assert_array_equal(r.omega, np.sort(w))
    direct = np.array([complex(control.evalfr(plant() * c3(), 1j * x)) for x in np.sort(w)]) * np.exp(-0.1j * np.sort(w))
    np.testing.assert_allclose(r.response, direct, rtol=1e-10)
    # the count does not depend on the drawn frequencies
    assert r.count == nyquist_response(loop_c3, delay=0.1).count


def test_nyquist_response_is_frozen(loop_c3):
    r = nyquist_response(loop_c3, delay=H6, omega=[0.5, 1.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.count = 0
    with pytest.raises(ValueError):
        r.response[0] = 0.0
    assert r.to_dict() == {"count": 2, "delay": H6, "open_loop_unstable": 2, "closed_loop_unstable": 0,
                           "stable": True, "sysname": None}


def test_nyquist_response_rejects_bad_omega(loop_c3):
    with pytest.raises(SynthError, match="omega"):
        nyquist_response(loop_c3, omega=[-1.0, 1.0])
    with pytest.raises(SynthError, match="omega"):
        nyquist_response(loop_c3, omega=[1.0, math.nan])


# ------------------------------------------------------------------ nyquist_plot


def test_nyquist_plot_on_given_axes_leaves_pyplot_alone(loop_c3):
    fig = new_figure()
    ax = fig.add_subplot()
    cp = nyquist_plot(loop_c3, H6, ax=ax, label="C3")  # the old positional delay keeps working
    assert isinstance(cp, control.ControlPlot)
    assert cp.axes.shape == (1, 1) and cp.axes[0, 0] is ax and cp.figure is fig
    curve, mirror, crit = cp.lines[0, 0]
    assert all(line in ax.lines for line in (curve, mirror, crit))
    assert plt.get_fignums() == []  # nothing went through pyplot
    # the drawn data is the response, its mirror and -1
    r = nyquist_response(loop_c3, H6)
    np.testing.assert_allclose(curve.get_xdata() + 1j * curve.get_ydata(), r.response)
    np.testing.assert_allclose(mirror.get_ydata(), -r.response.imag)
    assert (crit.get_xdata()[0], crit.get_ydata()[0]) == (-1, 0)
    assert "+2 counter-clockwise" in ax.get_title()
    assert [t.get_text() for t in cp.legend[0, 0].get_texts()] == ["C3"]


def test_nyquist_plot_without_ax_uses_pyplot_and_overlays(loop_c3):
    cp = nyquist_plot(loop_c3, delay=H6)
    assert plt.get_fignums() == [cp.figure.number] and plt.gcf() is cp.figure
    cp2 = nyquist_plot(loop_c3, delay=0.17, color="C3")  # same figure: one axes, like python-control
    assert cp2.figure is cp.figure and cp2.axes[0, 0] is cp.axes[0, 0]
    assert all(line in cp.axes[0, 0].lines for line in cp.lines[0, 0] + cp2.lines[0, 0])
    assert cp2.lines[0, 0][0].get_color() == cp2.lines[0, 0][1].get_color() == "C3"
    assert "+0 counter-clockwise" in cp2.axes[0, 0].get_title()


def test_nyquist_plot_of_a_response_and_response_plot(loop_c3):
    r = nyquist_response(loop_c3, delay=H6, omega=np.linspace(0, 20, 200))
    ax = new_figure().add_subplot()
    cp = nyquist_plot(r, ax=ax, zoom=None)
    assert len(cp.lines[0, 0][0].get_xdata()) == 200
    cp2 = r.plot(ax=new_figure().add_subplot(), title="Fig. 6")
    assert cp2.axes[0, 0].get_title().startswith("Fig. 6\n")


def test_nyquist_plot_rejects_wrong_axes_and_legacy_keywords(loop_c3):
    fig = new_figure()
    with pytest.raises(SynthError, match="1 matplotlib Axes"):
        nyquist_plot(loop_c3, ax=fig.subplots(2, 1))
    with pytest.raises(SynthError, match="omega="):
        nyquist_plot(loop_c3, w=[1.0, 2.0])


# ------------------------------------------------------------------ bode_plot


def test_bode_plot_keywords_and_values():
    C, L = c3(), series(plant(), c3())  # a control.TransferFunction and synth's loop
    w = np.logspace(-1, 2, 300)
    fig = new_figure()
    axes = fig.subplots(2, 1)
    cp = bode_plot(C, L, omega=w, label=["C3", "P C3"], dB=True, deg=True, ax=axes, title="Fig. 7")
    assert isinstance(cp, control.ControlPlot) and cp.axes.shape == (2, 1)
    assert cp.axes[0, 0] is axes[0] and cp.axes[1, 0] is axes[1] and plt.get_fignums() == []
    resp = control.frequency_response(C, w)
    mag_line, phase_line = cp.lines[0, 0][0], cp.lines[1, 0][0]
    np.testing.assert_allclose(mag_line.get_xdata(), w)
    np.testing.assert_allclose(mag_line.get_ydata(), 20 * np.log10(resp.magnitude), rtol=1e-9)
    # phases agree with python-control's up to whole turns
    turns = (phase_line.get_ydata() - np.degrees(resp.phase)) / 360.0
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-9)
    assert [t.get_text() for t in cp.legend[0, 0].get_texts()] == ["C3", "P C3"]
    assert axes[0].get_title() == "Fig. 7" and axes[0].get_ylabel() == "magnitude (dB)"


def test_bode_plot_absolute_magnitude_radians_and_delay():
    L = plant() * c3()  # a control.TransferFunction
    w = np.logspace(-1, 2, 200)
    h = 0.1
    cp = bode_plot(L, L, delay=[0.0, h], omega=w, ax=new_figure().subplots(2, 1), dB=False, deg=False)
    m0, mh = cp.lines[0, 0]
    p0, ph = cp.lines[1, 0]
    np.testing.assert_allclose(m0.get_ydata(), np.abs(control.frequency_response(L, w).complex), rtol=1e-9)
    np.testing.assert_allclose(mh.get_ydata(), m0.get_ydata())  # a delay leaves the magnitude alone
    np.testing.assert_allclose(p0.get_ydata() - ph.get_ydata(), w * h, rtol=1e-12)  # and adds -w h (rad)
    assert cp.axes[0, 0].get_yscale() == "log" and cp.axes[1, 0].get_ylabel() == "phase (rad)"
    assert cp.legend[0, 0] is None


def test_bode_plot_without_ax_uses_pyplot(loop_c3):
    nyquist_plot(loop_c3, H6)  # a one-axes figure: bode needs two, so it opens a new figure
    cp = bode_plot(c3(), label="C3")
    assert len(plt.get_fignums()) == 2 and plt.gcf() is cp.figure and len(cp.figure.axes) == 2
    cp2 = bode_plot(c3(), label="C3 again")  # overlays on the current two-axes figure
    assert cp2.figure is cp.figure and len(cp.axes[0, 0].lines) == 2


def test_bode_plot_bad_input():
    with pytest.raises(SynthError, match="at least one"):
        bode_plot()
    with pytest.raises(SynthError, match="label=") as e:
        bode_plot(c3(), labels=["C3"])
    assert "python-control" in str(e.value)
    with pytest.raises(SynthError, match="omega="):
        bode_plot(c3(), w=np.logspace(0, 1))
    with pytest.raises(SynthError, match="2 matplotlib Axes"):
        bode_plot(c3(), ax=new_figure().add_subplot())
    with pytest.raises(SynthError, match="label"):
        bode_plot(c3(), c3(), label=["only one"])
    with pytest.raises(SynthError, match="label"):
        bode_plot(c3(), c3(), label="one for two")
    with pytest.raises(SynthError, match="delay"):
        bode_plot(c3(), delay=-0.1)
    with pytest.raises(SynthError, match="omega"):
        bode_plot(c3(), omega=[0.0, 1.0])
