"""Nyquist and Bode plots of delayed loops (matplotlib figures, no display needed).

Plotting lives here only: this module may import the analysis, nothing below it
imports this module.
"""

from __future__ import annotations

import math

import numpy as np

from .analysis import encirclements
from .loop import as_loop
from .lti import SystemLike, as_rational

__all__ = ["new_figure", "nyquist_plot", "bode_plot"]


def new_figure(figsize: tuple[float, float] = (6.0, 5.0)):
    """A matplotlib figure with constrained layout, detached from any GUI backend.

    Parameters
    ----------
    figsize : (float, float)
        Width and height (inches).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure  # deferred: matplotlib is needed only when a figure is drawn

    return Figure(figsize=figsize, layout="constrained")


def nyquist_plot(L: SystemLike, delay: float = 0.0, title: str | None = None, ax=None,
                 zoom: float | None = 3.0):
    """Nyquist plot of ``L(jw) e^{-jwh}`` with the counted encirclements of ``-1``.

    Parameters
    ----------
    L : SystemLike
        Open loop.
    delay : float
        Loop delay ``h`` (s).
    title : str, optional
        Axis title; the encirclement count is always added.
    ax : matplotlib Axes, optional
        Draw into this axis instead of a new figure.
    zoom : float or None
        Half-width of the view around the origin (``None``: whole curve).

    Returns
    -------
    fig : matplotlib.figure.Figure
    count : int
        Counter-clockwise encirclements of ``-1`` (:func:`synth.analysis.encirclements`).
    """
    loop = as_loop(L)
    count = encirclements(loop, delay)
    wl, wh = loop.frequency_scale
    wc = loop.level_crossings(1.0)
    # show the curve up to a few times the last gain crossover: beyond it |L| < 1
    # and a delay only winds it around the origin without touching -1
    w_top = 4.0 * wc.max() if wc.size else 10.0 * wh
    w = np.union1d(np.logspace(math.log10(wl) - 3, math.log10(w_top), 6000), np.linspace(0, w_top, 6000))
    G = loop.freqresp(w) * np.exp(-1j * w * delay)
    if ax is None:
        fig = new_figure()
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    ax.plot(G.real, G.imag, color="C0", lw=1.2, label=r"$\omega > 0$")
    ax.plot(G.real, -G.imag, color="C0", lw=0.8, ls="--", label=r"$\omega < 0$")
    ax.plot([-1], [0], "r+", ms=12, mew=2)
    ax.axhline(0, color="0.7", lw=0.5)
    ax.axvline(0, color="0.7", lw=0.5)
    if zoom is not None:
        ax.set_xlim(-zoom, zoom)
        ax.set_ylim(-zoom, zoom)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("Re")
    ax.set_ylabel("Im")
    head = title or "Nyquist plot"
    ax.set_title(f"{head}\nh = {delay:g} s: {count:+d} counter-clockwise encirclement(s) of -1")
    ax.legend(loc="lower right", fontsize=8)
    return fig, count


def bode_plot(*systems: SystemLike, labels=None, w=None, title: str | None = None):
    """Bode magnitude (dB) and phase (deg) of one or more systems on shared axes.

    Parameters
    ----------
    *systems : SystemLike
        Systems to plot (controllers, loops...).
    labels : sequence of str, optional
        Legend entries.
    w : array-like, optional
        Frequencies (rad/s); default spans the systems' dynamics.
    title : str, optional
        Title of the magnitude axis.

    Returns
    -------
    matplotlib.figure.Figure
    """
    rs = [as_rational(s, allow_improper=True) for s in systems]
    if w is None:
        mags = np.concatenate([np.abs(np.concatenate([r.poles(), r.zeros()])) for r in rs])
        mags = mags[mags > 1e-9]
        lo = math.log10(mags.min()) - 2 if mags.size else -2
        hi = math.log10(mags.max()) + 2 if mags.size else 3
        w = np.logspace(lo, hi, 2000)
    w = np.asarray(w, dtype=float)
    fig = new_figure((7.0, 5.5))
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    for i, r in enumerate(rs):
        G = r.freqresp(w)
        lab = labels[i] if labels is not None else None
        ax_m.semilogx(w, 20 * np.log10(np.abs(G)), label=lab)
        ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(G))), label=lab)
    ax_m.set_ylabel("magnitude (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (rad/s)")
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", lw=0.3)
    if labels is not None:
        ax_m.legend(fontsize=8)
    if title:
        ax_m.set_title(title)
    return fig
