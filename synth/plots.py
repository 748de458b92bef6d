"""Nyquist and Bode plots of delayed loops, the python-control 0.10 way.

* :func:`nyquist_response` computes (no drawing): a frozen :class:`NyquistResponseData`
  with the exact encirclement count of ``-1`` and the curve, and a ``.plot()`` method.
* :func:`nyquist_plot` and :func:`bode_plot` draw.  Given ``ax=`` they draw there and
  touch nothing else (no pyplot: fit for reports and servers).  Without ``ax`` they
  draw through :mod:`matplotlib.pyplot` like python-control does: on the current
  figure when it has the right number of axes (so a second call overlays), on a new
  one otherwise; a notebook then shows the figure without ``%matplotlib inline``.
* Both return a :class:`control.ControlPlot` (``.figure``, ``.axes``, ``.lines``,
  ``.legend``) and take python-control's keyword names (``omega=``, ``label=``,
  ``dB=``, ``deg=``, ``title=``).

Plotting lives here only: this module may import the analysis, nothing below it
imports this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import control
import numpy as np

from .analysis import encirclements
from .core.display import Display
from .errors import SynthError
from .loop import as_loop
from .lti import SystemLike, as_rational

__all__ = ["NyquistResponseData", "nyquist_response", "nyquist_plot", "bode_plot", "new_figure"]


ControlPlot = control.ControlPlot  # python-control >= 0.10.1


def new_figure(figsize: tuple[float, float] = (6.0, 5.0)):
    """A matplotlib figure with constrained layout, detached from pyplot and any GUI backend.

    Pass one of its axes as ``ax=`` to draw without pyplot (reports, servers, the CLI).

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


def _pyplot_axes(rows: int, figsize: tuple[float, float]) -> np.ndarray:
    """``rows`` x 1 axes of the current pyplot figure if it has exactly that many, else of a new figure."""
    import matplotlib.pyplot as plt  # deferred: only the no-``ax`` path needs pyplot

    fig = plt.gcf()
    axs = fig.get_axes()
    if len(axs) == rows:
        return np.asarray(axs, dtype=object).reshape(rows, 1)
    if axs:
        fig = plt.figure(figsize=figsize, layout="constrained")
    else:
        fig.set_size_inches(*figsize)
        fig.set_layout_engine("constrained")
    return np.asarray(fig.subplots(rows, 1, sharex=True, squeeze=False), dtype=object)


def _given_axes(ax: Any, rows: int, what: str) -> np.ndarray:
    """The user's ``ax`` as a ``rows`` x 1 object array, or a SynthError naming the expected shape."""
    axs = np.asarray(ax, dtype=object).reshape(-1)
    if axs.size != rows or not all(hasattr(a, "plot") for a in axs):
        raise SynthError(f"{what} needs ax= with {rows} matplotlib Axes, got {axs.size} object(s)")
    return axs.reshape(rows, 1)


def _reject_legacy(kwargs: dict) -> None:
    for old, new in (("w", "omega"), ("labels", "label")):
        if old in kwargs:
            raise SynthError(f"{old}= is now {new}= (python-control's keyword name)")


# ---------------------------------------------------------------- Nyquist


@dataclass(frozen=True, kw_only=True, eq=False)
class NyquistResponseData(Display):
    """The Nyquist curve of ``L(jw) e^{-jwh}`` and its exact encirclement count.

    Returned by :func:`nyquist_response`; the counterpart of python-control's
    ``NyquistResponseData`` for a loop with a delay.

    Attributes
    ----------
    count : int
        Counter-clockwise encirclements of ``-1`` over ``w`` in ``(-inf, inf)``,
        computed by :func:`synth.analysis.encirclements` (not read off :attr:`response`).
    delay : float
        Loop delay ``h`` (s).
    omega : numpy.ndarray
        Frequencies of the drawn curve (rad/s, ``>= 0``; the curve for ``w < 0`` is its mirror).
    response : numpy.ndarray
        ``L(j omega) e^{-j omega h}``.
    open_loop_unstable : int
        Right-half-plane poles of ``L``.
    sysname : str or None
        Name used as the default legend entry.
    """

    _headline = ("count", ("delay", "s"), "open_loop_unstable", "closed_loop_unstable")

    count: int
    delay: float
    omega: np.ndarray
    response: np.ndarray
    open_loop_unstable: int
    sysname: str | None = None

    @property
    def closed_loop_unstable(self) -> int:
        """Closed-loop right-half-plane poles by the Nyquist criterion, ``P - N``."""
        return self.open_loop_unstable - self.count

    @property
    def stable(self) -> bool:
        """The closed loop is stable (no right-half-plane pole by the Nyquist criterion)."""
        return self.closed_loop_unstable == 0

    def to_dict(self) -> dict:
        """The counts and the delay (the curve is left out)."""
        return {"count": self.count, "delay": self.delay, "open_loop_unstable": self.open_loop_unstable,
                "closed_loop_unstable": self.closed_loop_unstable, "stable": self.stable,
                "sysname": self.sysname}

    def plot(self, ax: Any = None, **kwargs: Any) -> ControlPlot:
        """Draw this response (see :func:`nyquist_plot` for the keywords).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Draw there; without it, through pyplot.
        **kwargs
            ``label``, ``title``, ``zoom`` and matplotlib line properties.

        Returns
        -------
        control.ControlPlot
        """
        return _draw_nyquist(self, ax=ax, **kwargs)


def _default_nyquist_omega(loop) -> np.ndarray:
    wl, wh = loop.frequency_scale
    wc = loop.level_crossings(1.0)
    # up to a few times the last gain crossover: beyond it |L| < 1 and a delay
    # only winds the curve around the origin without touching -1
    w_top = 4.0 * wc.max() if wc.size else 10.0 * wh
    return np.union1d(np.logspace(math.log10(wl) - 3, math.log10(w_top), 6000), np.linspace(0, w_top, 6000))


def nyquist_response(L: SystemLike, delay: float = 0.0, omega: Sequence[float] | None = None,
                     sysname: str | None = None) -> NyquistResponseData:
    """Nyquist response of the delayed loop ``L(jw) e^{-jwh}`` with its exact encirclement count.

    Parameters
    ----------
    L : SystemLike
        Open loop (``control.TransferFunction``, ``StateSpace`` or ``(num, den)``).
    delay : float
        Loop delay ``h`` (s).
    omega : array-like, optional
        Frequencies of the curve (rad/s, ``>= 0``); default: from well below the
        slowest dynamics to four times the last gain crossover.  The count does not
        depend on it.
    sysname : str, optional
        Legend entry of the plot.

    Returns
    -------
    NyquistResponseData

    Raises
    ------
    InvalidSystemError
        When ``L`` has poles on the imaginary axis or the curve passes through ``-1``.
    SynthError
        When ``omega`` holds negative or non-finite frequencies.
    """
    loop = as_loop(L)
    count = encirclements(loop, delay)  # validates the delay and the loop
    if omega is None:
        w = _default_nyquist_omega(loop)
    else:
        w = np.sort(np.atleast_1d(np.asarray(omega, dtype=float)).ravel())
        if w.size == 0 or not np.all(np.isfinite(w)) or w[0] < 0:
            raise SynthError("omega must hold finite frequencies >= 0 (rad/s)")
    G = loop.freqresp(w) * np.exp(-1j * w * float(delay))
    w.setflags(write=False)
    G.setflags(write=False)
    return NyquistResponseData(count=int(count), delay=float(delay), omega=w, response=G,
                               open_loop_unstable=int(loop.open_loop_unstable_count()), sysname=sysname)


def _draw_nyquist(data: NyquistResponseData, *, ax: Any = None, label: str | None = None, title: str | None = None,
                  zoom: float | None = 3.0, **line_kw: Any) -> ControlPlot:
    _reject_legacy(line_kw)
    axes = _pyplot_axes(1, (6.0, 5.0)) if ax is None else _given_axes(ax, 1, "nyquist_plot")
    a = axes[0, 0]
    G = data.response
    count_text = f"{data.count:+d} counter-clockwise encirclement(s) of -1"
    if label is None:
        label = f"{data.sysname + ', ' if data.sysname else ''}h = {data.delay:g} s: {data.count:+d}"
    pos, = a.plot(G.real, G.imag, lw=line_kw.pop("lw", line_kw.pop("linewidth", 1.2)), label=label, **line_kw)
    neg, = a.plot(G.real, -G.imag, color=pos.get_color(), lw=0.8, ls="--", label="_nolegend_")
    crit, = a.plot([-1], [0], "r+", ms=12, mew=2, label="_nolegend_")
    a.axhline(0, color="0.7", lw=0.5)
    a.axvline(0, color="0.7", lw=0.5)
    if zoom is not None:
        a.set_xlim(-zoom, zoom)
        a.set_ylim(-zoom, zoom)
    a.set_aspect("equal", adjustable="box")
    a.set_xlabel("Re")
    a.set_ylabel("Im")
    a.set_title(f"{title}\nh = {data.delay:g} s: {count_text}" if title
                else f"Nyquist plot, h = {data.delay:g} s: {count_text}", fontsize=10)
    legend = a.legend(loc="lower right", fontsize=8)
    lines = np.empty((1, 1), dtype=object)
    lines[0, 0] = [pos, neg, crit]
    return ControlPlot(lines, axes=axes, figure=a.figure, legend=np.array([[legend]], dtype=object))


def nyquist_plot(L: SystemLike | NyquistResponseData, delay: float = 0.0, *, ax: Any = None,
                 omega: Sequence[float] | None = None, label: str | None = None, title: str | None = None,
                 zoom: float | None = 3.0, **kwargs: Any) -> ControlPlot:
    """Nyquist plot of ``L(jw) e^{-jwh}`` with the exact count of encirclements of ``-1``.

    The curve for ``w > 0`` is solid, its mirror (``w < 0``) dashed, ``-1`` marked
    with a red cross; the title carries :attr:`NyquistResponseData.count`.

    Parameters
    ----------
    L : SystemLike or NyquistResponseData
        Open loop, or a response from :func:`nyquist_response` (then ``delay`` and
        ``omega`` are ignored).
    delay : float
        Loop delay ``h`` (s).
    ax : matplotlib Axes, optional
        Draw into this axes and nothing else; without it, through pyplot (current
        figure if it has one axes, else a new figure).
    omega : array-like, optional
        Frequencies of the curve (rad/s), see :func:`nyquist_response`.
    label : str, optional
        Legend entry (default: the delay and the count).
    title : str, optional
        Title head; the delay and the encirclement count are always added.
    zoom : float or None
        Half-width of the view around the origin (``None``: whole curve).
    **kwargs
        Matplotlib line properties (``color``, ``lw``...).

    Returns
    -------
    control.ControlPlot
        ``.figure``, ``.axes`` (1 x 1), ``.lines[0, 0]`` = ``[curve, mirror, -1 marker]``, ``.legend``.

    Raises
    ------
    InvalidSystemError
        When ``L`` has poles on the imaginary axis or the curve passes through ``-1``.
    SynthError
        On a wrong ``ax`` or a legacy keyword (``w=``, ``labels=``).
    """
    _reject_legacy(kwargs)
    data = L if isinstance(L, NyquistResponseData) else nyquist_response(L, delay, omega=omega)
    return _draw_nyquist(data, ax=ax, label=label, title=title, zoom=zoom, **kwargs)


# ---------------------------------------------------------------- Bode


def _default_bode_omega(rs) -> np.ndarray:
    mags = np.concatenate([np.abs(np.concatenate([r.poles(), r.zeros()])) for r in rs])
    mags = mags[mags > 1e-9]
    lo = math.log10(mags.min()) - 2 if mags.size else -2
    hi = math.log10(mags.max()) + 2 if mags.size else 3
    return np.logspace(lo, hi, 2000)


def _per_system(value, n: int, what: str) -> list:
    """One value for every system, or a sequence of exactly ``n`` values."""
    if value is None or np.isscalar(value):
        return [value] * n
    seq = list(value)
    if len(seq) != n:
        raise SynthError(f"{what}: {len(seq)} entries for {n} system(s)")
    return seq


def bode_plot(*systems: SystemLike, delay: float | Sequence[float] = 0.0, ax: Any = None,
              omega: Sequence[float] | None = None, label: str | Sequence[str] | None = None,
              dB: bool = False, deg: bool = True, title: str | None = None, **kwargs: Any) -> ControlPlot:
    """Bode magnitude and phase of one or more systems (with delays) on shared axes.

    Parameters
    ----------
    *systems : SystemLike
        Systems to plot (controllers, loops...; improper ones too).
    delay : float or sequence of float
        Delay ``h`` (s) multiplying each system by ``e^{-sh}`` (one for all, or one per system);
        it adds ``-w h`` to the phase and leaves the magnitude alone.
    ax : pair of matplotlib Axes, optional
        ``(magnitude, phase)`` axes to draw into; without it, through pyplot
        (current figure if it has two axes, else a new figure).
    omega : array-like, optional
        Frequencies (rad/s); default spans the systems' poles and zeros two decades each way.
    label : str or sequence of str, optional
        Legend entries (one per system).
    dB : bool
        Magnitude in decibels (default: absolute value on a log scale).
    deg : bool
        Phase in degrees (default) or radians.
    title : str, optional
        Title of the magnitude axes.
    **kwargs
        Matplotlib line properties applied to every curve.

    Returns
    -------
    control.ControlPlot
        ``.axes`` (2 x 1: magnitude, phase), ``.lines[i, 0]`` the curves on axes ``i``
        (one per system), ``.figure``, ``.legend``.

    Raises
    ------
    SynthError
        With no system, a negative delay, a wrong ``ax``, a ``label``/``delay`` list of the
        wrong length, or a legacy keyword (``w=``, ``labels=``).
    """
    _reject_legacy(kwargs)
    if not systems:
        raise SynthError("bode_plot needs at least one system")
    rs = [as_rational(s, name=f"system {i + 1}", allow_improper=True) for i, s in enumerate(systems)]
    n = len(rs)
    delays = [float(h) for h in _per_system(delay, n, "delay")]
    if any(not math.isfinite(h) or h < 0 for h in delays):
        raise SynthError(f"delay must be finite and >= 0 s, got {delay!r}")
    if isinstance(label, str) and n > 1:
        raise SynthError(f"label: one string for {n} systems; give one label per system")
    labels = _per_system(label, n, "label")
    w = _default_bode_omega(rs) if omega is None else np.atleast_1d(np.asarray(omega, dtype=float)).ravel()
    if w.size == 0 or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise SynthError("omega must hold finite frequencies > 0 (rad/s)")
    axes = _pyplot_axes(2, (7.0, 5.5)) if ax is None else _given_axes(ax, 2, "bode_plot")
    ax_m, ax_p = axes[0, 0], axes[1, 0]
    mag_lines, phase_lines = [], []
    for r, h, lab in zip(rs, delays, labels):
        G = np.asarray(r.freqresp(w)).ravel()
        mag = np.abs(G)
        # unwrap the rational part only, then add the delay's exact -w h (unwrapping the
        # product would alias on a coarse grid once w h turns fast)
        phase = np.unwrap(np.angle(G)) - w * h
        if dB:
            m_line, = ax_m.semilogx(w, 20 * np.log10(mag), label=lab, **kwargs)
        else:
            m_line, = ax_m.loglog(w, mag, label=lab, **kwargs)
        p_kw = dict(kwargs)
        p_kw.setdefault("color", m_line.get_color())
        p_line, = ax_p.semilogx(w, np.degrees(phase) if deg else phase, label=lab, **p_kw)
        mag_lines.append(m_line)
        phase_lines.append(p_line)
    ax_m.set_ylabel("magnitude (dB)" if dB else "magnitude")
    ax_p.set_ylabel("phase (deg)" if deg else "phase (rad)")
    ax_p.set_xlabel("frequency (rad/s)")
    for a in (ax_m, ax_p):
        a.grid(True, which="both", lw=0.3)
    legend = ax_m.legend(fontsize=8) if any(lab is not None for lab in labels) else None
    if title:
        ax_m.set_title(title)
    lines = np.empty((2, 1), dtype=object)
    lines[0, 0], lines[1, 0] = mag_lines, phase_lines
    return ControlPlot(lines, axes=axes, figure=ax_m.figure, legend=np.array([[legend], [None]], dtype=object))
