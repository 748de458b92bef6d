"""Row selection and the continuum check that drives the adaptive refinement.

After every solve the candidate ``(x, tau)`` is evaluated on a dense
frequency grid, and for each frequency the worst delay in ``[0, tau]`` is
found in closed form: ``L e^{-jwh}`` runs clockwise along the circle of
radius ``|L|`` through the angle ``w tau``, so the point of that arc closest
to ``-1`` is where the arc crosses the negative real axis (distance
``||L| - 1|``, at ``h = mod(angle L + pi, 2 pi) / w``) if it does, else an
end of the arc.  Local minima of that distance below ``delta`` are polished
by a bounded scalar search in ``w`` and added as rows ``(w, h / tau)``; the
same for ``|L| <= 1 - delta`` above ``2 pi / tau`` and for the sensitivity
bound (the exact peak from the Hamiltonian method included).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize as sopt

from .nlp import Rows

__all__ = ["worst_over_arc", "select_rows", "find_violations"]

TWO_PI = 2.0 * math.pi


def worst_over_arc(L: np.ndarray, w: np.ndarray, tau: float):
    """Smallest ``|1 + L(jw) e^{-jwh}|`` over ``h in [0, tau]`` and the ``theta = h / tau`` where it occurs.

    Parameters
    ----------
    L : numpy.ndarray
        Loop response at ``w``.
    w : numpy.ndarray
        Frequencies.
    tau : float
        The delay range ``[0, tau]``.
    """
    L = np.asarray(L, complex)
    w = np.asarray(w, float)
    mag = np.abs(L)
    psi = np.mod(np.angle(L) + math.pi, TWO_PI)
    rot = w * tau
    covers = psi <= rot
    v0 = np.abs(1 + L)
    v1 = np.abs(1 + L * np.exp(-1j * rot))
    theta = np.where(covers, psi / np.where(rot > 0, rot, 1.0), np.where(v0 <= v1, 0.0, 1.0))
    v = np.where(covers, np.abs(mag - 1.0), np.minimum(v0, v1))
    return v, theta


def dense_grid(w0: float, w_top: float, per_decade: int = 80) -> np.ndarray:
    lo = math.log10(w0) - 3.0
    hi = max(math.log10(w_top), lo + 1.0)
    return np.logspace(lo, hi, int((hi - lo) * per_decade) + 1)


def select_rows(Lfun, wgrid: np.ndarray, tau: float, M: float | None, keep: Rows,
                n_theta: int = 10, band: float = 2.5) -> Rows:
    """Rows near where they can bind at the current point, plus every refinement row kept so far.

    Parameters
    ----------
    Lfun : callable
        ``w -> L(jw)``.
    wgrid : numpy.ndarray
        The frequency grid.
    tau : float
        The current delay.
    M : float or None
        The sensitivity bound.
    keep : Rows
        Rows kept from earlier refinements.
    n_theta : int
        Delay fractions per delay row frequency.
    band : float
        Delay rows where ``1/band <= |L| <= band``.
    """
    wc = wgrid[::2]
    L = Lfun(wc)
    mag = np.abs(L)
    w_roll = TWO_PI / max(tau, 1e-6)
    near = (mag >= 1.0 / band) & (mag <= band)
    dw = wc[near & (wc < w_roll)]
    theta = np.linspace(0.0, 1.0, n_theta + 1)
    W, TH = np.meshgrid(dw, theta)
    rw = wc[(wc >= w_roll) & (mag >= 0.3)]
    rows = Rows(
        delay_w=np.concatenate([W.ravel(), keep.delay_w]),
        delay_theta=np.concatenate([TH.ravel(), keep.delay_theta]),
        rolloff_w=np.union1d(rw, keep.rolloff_w),
        sens_w=np.zeros(0),
    )
    if M is not None:
        S = 1.0 / np.abs(1 + L)
        rows.sens_w = np.union1d(wc[S >= M / 4.0], keep.sens_w)
    return rows


def _local_minima(v: np.ndarray) -> np.ndarray:
    n = len(v)
    idx = []
    for i in range(n):
        lo = v[i - 1] if i > 0 else np.inf
        hi = v[i + 1] if i < n - 1 else np.inf
        if v[i] <= lo and v[i] <= hi:
            idx.append(i)
    return np.array(idx, int)


def find_violations(Lfun, wgrid: np.ndarray, tau: float, delta: float, M: float | None,
                    crossings=(), peak=None, tol: float = 1e-3):
    """Points where the gridded constraints lied at ``(x, tau)``.

    Parameters
    ----------
    Lfun : callable
        ``w -> L(jw)``.
    wgrid : numpy.ndarray
        The dense grid.
    tau : float
        The delay.
    delta : float
        Distance of the delay rows from -1.
    M : float or None
        The sensitivity bound.
    crossings : sequence
        Exact crossings to include.
    peak : tuple, optional
        The exact peak ``(value, frequency)`` of ``|S|``.
    tol : float
        Relative tolerance.

    Returns
    -------
    tuple of list
        ``(delay_pairs, rolloff_w, sens_w)`` with ``delay_pairs`` a list of
        ``(w, theta)``.  Empty lists mean the continuum constraints hold (to
        ``tol`` relative).
    """
    delay_pairs, roll, sens = [], [], []
    w_roll = TWO_PI / max(tau, 1e-6)
    L = Lfun(wgrid)
    low = wgrid < w_roll
    v, th = worst_over_arc(L, wgrid, tau)
    v = np.where(low, v, np.inf)

    def vfun(wv):
        vv, tt = worst_over_arc(Lfun(np.array([wv])), np.array([wv]), tau)
        return float(vv[0]), float(tt[0])

    for i in _local_minima(v):
        if not v[i] < delta * (1 - tol):
            continue
        a = wgrid[max(i - 1, 0)]
        b = min(wgrid[min(i + 1, len(wgrid) - 1)], w_roll)
        if b > a:
            r = sopt.minimize_scalar(lambda q: vfun(q)[0], bounds=(a, b), method="bounded",
                                     options={"xatol": 1e-10 * b})
            wv = float(r.x)
        else:
            wv = float(wgrid[i])
        vv, tt = vfun(wv)
        delay_pairs.append((wv, tt))
        if wv != wgrid[i]:
            delay_pairs.append((float(wgrid[i]), float(th[i])))
    for c in crossings:
        if c.frequency > 0 and c.delay < tau * (1 - 1e-9) and c.frequency < w_roll:
            delay_pairs.append((float(c.frequency), float(c.delay / tau)))
        elif c.frequency >= w_roll:
            roll.append(float(c.frequency))
    mag = np.abs(L)
    high = np.flatnonzero(~low & (mag > (1 - delta) * (1 + tol)))
    if high.size:
        # local maxima of |L| above the roll-off frequency
        mh = np.where(~low, mag, -np.inf)
        for i in _local_minima(-mh):
            if mh[i] > (1 - delta) * (1 + tol):
                roll.append(float(wgrid[i]))
    if M is not None:
        S = 1.0 / np.abs(1 + L)
        for i in _local_minima(-S):
            if S[i] > M * (1 - 1e-6):
                sens.append(float(wgrid[i]))
        if peak is not None and math.isfinite(peak.frequency) and peak.peak > M * (1 - 1e-6):
            sens.append(float(peak.frequency))
    return delay_pairs, roll, sens


def _mirror(p: np.ndarray) -> np.ndarray:
    """Coefficients of ``p(-s)`` (highest power first)."""
    p = np.asarray(p, float)
    n = len(p) - 1
    return p * (-1.0) ** (n - np.arange(n + 1))


def level_frequencies(num: np.ndarray, den: np.ndarray, level: float) -> np.ndarray:
    """Frequencies ``w > 0`` where ``|S(jw)| = level`` for ``S = den / (den + num)``.

    Roots on the imaginary axis of the even polynomial
    ``level^2 a(s) a(-s) - b(s) b(-s)`` with ``a = den + num``, ``b = den``.
    """
    a = np.polyadd(den, num)
    b = np.asarray(den, float)
    F = np.polysub(level * level * np.polymul(a, _mirror(a)), np.polymul(b, _mirror(b)))
    F = np.trim_zeros(F, "f")
    if len(F) < 2:
        return np.zeros(0)
    r = np.roots(F)
    scale = np.maximum(1.0, np.abs(r))
    w = np.abs(r.imag[(np.abs(r.real) <= 1e-6 * scale) & (r.imag > 0)])
    return np.sort(w)


def sensitivity_peaks(Sfun, wgrid: np.ndarray, level: float, extra=()) -> list[tuple[float, float]]:
    """Every local maximum ``(w, |S(jw)|)`` of ``|S|`` with ``|S| >= level``.

    ``Sfun(w) -> |S(jw)|`` (vectorized).  ``extra`` holds frequencies that must
    be on the search grid (the level crossings from :func:`level_frequencies`
    and the exact peak), so that narrow resonances between grid points are not
    missed; each local maximum of the samples is polished by a bounded scalar
    search between its neighbours.
    """
    ex = np.asarray([e for e in extra if math.isfinite(e) and e > 0], float)
    if ex.size > 1:
        ex = np.union1d(ex, np.sqrt(ex[:-1] * ex[1:]))  # midpoints (log) between level crossings
    w = np.union1d(wgrid, ex)
    v = Sfun(w)
    out = []
    for i in _local_minima(-v):
        if v[i] < 0.9 * level:
            continue
        a = w[max(i - 1, 0)]
        b = w[min(i + 1, len(w) - 1)]
        if b > a:
            r = sopt.minimize_scalar(lambda q: -float(Sfun(np.array([q]))[0]), bounds=(a, b),
                                     method="bounded", options={"xatol": 1e-10 * b})
            wv, vv = float(r.x), -float(r.fun)
            if vv < v[i]:
                wv, vv = float(w[i]), float(v[i])
        else:
            wv, vv = float(w[i]), float(v[i])
        if vv >= level and not any(abs(wv - q) <= 1e-7 * wv for q, _ in out):
            out.append((wv, vv))
    return out
