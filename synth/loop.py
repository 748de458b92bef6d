"""A validated open loop ``L(s)`` prepared for exact delay analysis.

:class:`Loop` holds one balanced state-space realization and the poles/zeros
of ``L``; it evaluates ``L(jw)`` and ``dL/dw`` and finds every frequency where
``|L(jw)|`` equals a level from the imaginary-axis eigenvalues of a
Hamiltonian matrix (Boyd, Balakrishnan and Kabamba 1989), refined to machine
precision by bracketing root finding on ``log|L(jw)| - log(level)``.

The realization comes from the system as given (a zpk system: a cascade of
first/second-order sections of its frequency-normalized factors; a product
synth formed from coefficient factors (:attr:`synth.lti.Rational.factors`):
the same, from every factor's own zeros and poles, never from the expanded
product; coefficients: controllable canonical form; state space: as is),
diagonally balanced, and is never minimized: a common factor of the
numerator and denominator stays a root of ``den + num e^{-hs}`` for every
delay, which is what internal stability of the interconnection requires.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from types import SimpleNamespace

import numpy as np
import scipy.linalg as sla

from .core.exact import LevelExcess, closed_loop_polynomial, hurwitz, right_half_plane_roots, root_counts
from .core.norms import refine_max
from .core.realization import companion
from .errors import InvalidSystemError
from .lti import Rational, SystemLike, as_rational, magnitude_ordered, ss_relative_degree, zpk_eval, zpk_realization

__all__ = ["EXACT_COUNT_MAX_ORDER", "EXACT_COUNT_MAX_SS_ORDER", "Loop", "as_loop", "is_stable", "series_loop", "ss_zpk"]

#: Loops up to this order count their unstable closed-loop roots at zero delay exactly (Routh array in
#: integers from the loop's own data); above it the Nyquist count in floats decides (21 ms at order 22,
#: 0.7 s at 47 for the exact count).
EXACT_COUNT_MAX_ORDER = 24
#: ... and a state-space factor up to this order (its exact polynomials come from Berkowitz's algorithm in
#: integers, 2.5 ms at order 8 and 25-40 ms at 24, where the Nyquist count takes a few ms).
EXACT_COUNT_MAX_SS_ORDER = 8


def _ss(A: np.ndarray, B: np.ndarray, C: np.ndarray, d: float) -> SimpleNamespace:
    """A SISO realization as the ``.A/.B/.C/.D`` record :func:`ss_zpk` reads (no python-control)."""
    n = A.shape[0]
    return SimpleNamespace(A=A, B=np.reshape(B, (n, 1)), C=np.reshape(C, (1, n)), D=np.array([[d]]))


#: Local extrema of ``|L|`` refined per unconfirmed eigenvalue (:meth:`Loop._local_crossings`).
LOCAL_EXTREMA = 8


def _bisect(f, lo: float, hi: float, xtol: float, points: int = 17) -> float:
    """A root of ``f`` in ``[lo, hi]`` (``f(lo) f(hi) < 0``) to ``xtol + 4 eps |w|``, ``f`` on arrays.

    Each pass evaluates ``f`` at ``points - 2`` interior points of the bracket
    in one call and keeps the first cell whose ends differ in sign, so the
    bracket shrinks by ``points - 1`` per pass (bisection halves it per scalar
    call): a bracket widened by ``1e-10`` relative reaches rounding in about
    three passes, a cell of a 400-per-decade grid in about ten.  A sign
    change of a continuous ``f`` always lies in the cell kept, so the answer
    is a root to the tolerance, as with bisection.  Every bracket synth
    refines here is already narrow (an eigenvalue estimate widened by
    ``1e-10`` relative, or one cell of a dense grid); :mod:`scipy.optimize`
    (a tenth of a second to import) stays off the analysis path.
    """
    eps = np.finfo(float).eps
    flo = float(np.asarray(f(np.array([lo])), dtype=float)[0])
    if flo == 0.0:
        return lo
    n = max(int(points), 3)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if hi - lo <= xtol + 4 * eps * abs(mid) or mid in (lo, hi):
            return mid
        x = np.linspace(lo, hi, n)[1:-1]
        x = x[(x > lo) & (x < hi)]
        if x.size == 0:
            return mid
        v = np.asarray(f(x), dtype=float)
        zero = np.flatnonzero(v == 0.0)
        other = np.flatnonzero((v < 0) != (flo < 0))
        if zero.size and (not other.size or zero[0] <= other[0]):
            return float(x[zero[0]])
        if other.size:
            k = int(other[0])
            lo, hi = (float(x[k - 1]), float(x[k])) if k > 0 else (lo, float(x[0]))
            if k > 0:
                flo = float(v[k - 1])
        else:
            lo, flo = float(x[-1]), float(v[-1])
    return 0.5 * (lo + hi)


@dataclass(frozen=True, eq=False)
class Loop:
    """An open loop ``L = num/den`` with ``|L(inf)| < 1`` (retarded or stable neutral).

    Use :func:`as_loop` to build one from any system type.

    Attributes
    ----------
    rational : Rational
        The validated loop as given (coefficients, or the state-space/zpk form it came in).
    A, B, C : numpy.ndarray
        Its diagonally balanced realization (``B`` and ``C`` as vectors), never minimized:
        a common factor of numerator and denominator stays a closed-loop root.
    d : float
        The feedthrough ``L(inf)``.
    poles, zeros : numpy.ndarray
        Poles and zeros of ``L`` (rad/s).
    gain : float
        The factored form's gain: ``L(s) = gain prod(s - z) / prod(s - p)``.
    """

    rational: Rational
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    d: float
    poles: np.ndarray
    zeros: np.ndarray
    gain: float
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def order(self) -> int:
        return self.A.shape[0]

    @cached_property
    def frequency_scale(self) -> tuple[float, float]:
        """``(w_low, w_high)``: the smallest and largest nonzero pole/zero magnitude.

        "Nonzero" is relative to the largest magnitude (an integrator computed
        as an eigenvalue is zero only to round-off).  A loop without nonzero
        poles or zeros (a constant, or integrators only) gets the frequency
        where ``|L| = 1`` or, failing that, ``1``.
        """
        return _frequency_scale(self.poles, self.zeros, self.gain)

    @cached_property
    def characteristic_frequency(self) -> float:
        """``sqrt(w_low w_high)``: the unit every solver of this loop measures frequency in."""
        wl, wh = self.frequency_scale
        return math.sqrt(wl * wh)

    def __call__(self, s) -> np.ndarray:
        """``L(s)`` at complex points, from the factored form ``k prod(s - z) / prod(s - p)``.

        Zeros and poles are paired by magnitude so that the running products
        neither overflow nor underflow for high orders and far poles.
        """
        z, p = self.ordered_roots
        return zpk_eval(z, p, self.gain, s, ordered=True)

    @cached_property
    def ordered_roots(self) -> tuple[np.ndarray, np.ndarray]:
        """``(zeros, poles)`` sorted by magnitude, once per loop (the pairing of ``L(s)``)."""
        return magnitude_ordered(self.zeros, self.poles)

    def freqresp(self, w) -> np.ndarray:
        """``L(jw)`` for real ``w``.

        Parameters
        ----------
        w : array_like
            Angular frequencies (rad/s).
        """
        return self(1j * np.asarray(w, dtype=float))

    def sensitivity(self, w, delay: float = 0.0) -> np.ndarray:
        """``|S(jw)| = 1 / |1 + L(jw) e^{-jw h}|`` (``0`` at poles of ``L``).

        Parameters
        ----------
        w : array_like
            Angular frequencies (rad/s).
        delay : float
            The loop delay ``h`` (s).
        """
        w = np.atleast_1d(np.asarray(w, dtype=float))
        Lw = self.freqresp(w)
        with np.errstate(divide="ignore", invalid="ignore"):
            S = np.abs(1.0 / (1.0 + Lw * np.exp(-1j * w * delay)))
        S[~np.isfinite(Lw)] = 0.0
        return S

    def log_derivative(self, w) -> np.ndarray:
        """``d log L(jw) / dw = j (sum 1/(jw - z) - sum 1/(jw - p))``.

        Parameters
        ----------
        w : array_like
            Angular frequencies (rad/s).
        """
        s = 1j * np.atleast_1d(np.asarray(w, dtype=float))
        acc = np.zeros(s.shape, dtype=complex)
        for z in self.zeros:
            acc += 1.0 / (s - z)
        for p in self.poles:
            acc -= 1.0 / (s - p)
        return 1j * acc

    def level_excess(self, level: float = 1.0) -> LevelExcess:
        """``|num(jw)|^2 - level^2 |den(jw)|^2`` from the loop's own data in exact arithmetic (memoized).

        What decides, without round-off, on which side of the level ``|L(jw)|`` is
        at a frequency and how many level crossings an interval holds (see
        :mod:`synth.core.exact`); the data are the factors the loop was formed
        from when synth formed it (:meth:`synth.lti.Rational.exact_factors`).

        Parameters
        ----------
        level : float
            The level, finite and positive.

        Raises
        ------
        InvalidSystemError
            For a level that is not a finite positive number.
        """
        if not (isinstance(level, (int, float)) and math.isfinite(level) and level > 0):
            raise InvalidSystemError(f"the level must be a finite number > 0, got {level!r}")
        key = ("level_excess", float(level))
        if key not in self._cache:
            self._cache[key] = LevelExcess(self.rational.exact_factors(), float(level))
        return self._cache[key]

    def hamiltonian(self, level: float, normalized: bool = False) -> np.ndarray:
        """Hamiltonian whose imaginary eigenvalues ``jw`` are the points with ``|L(jw)| = level``.

        Parameters
        ----------
        level : float
            The level, ``> |L(inf)|``.
        normalized : bool
            Build it for ``L(w0 s)`` with ``w0`` the :attr:`characteristic_frequency`
            (imaginary eigenvalues ``j w / w0``): what the solvers use, so that
            their eigenvalue tests do not depend on the time unit.
        """
        A, B, C, d = self.A, self.B, self.C, self.d
        if normalized:
            w0 = self.characteristic_frequency
            A, B = A / w0, B / w0
        r = level * level - d * d
        Ad = A + np.outer(B, C) * (d / r)
        top = np.hstack([Ad, np.outer(B, B) / r])
        bot = np.hstack([-np.outer(C, C) * (level * level / r), -Ad.T])
        return np.vstack([top, bot])

    def level_crossings(self, level: float = 1.0) -> np.ndarray:
        """Every frequency ``w >= 0`` where ``|L(jw)| = level``, sorted.

        Candidates are the imaginary-axis eigenvalues of :meth:`hamiltonian`;
        each is refined to machine precision on ``log|L(jw)| = log(level)``.
        Points where ``|L|`` only touches the level (double roots) are kept
        if the refinement confirms them.  Results are memoized per level, so the
        analyses of one :class:`Loop` share them.

        Parameters
        ----------
        level : float
            The level, ``> |L(inf)|`` (1 for the gain crossovers).
        """
        if level <= abs(self.d):
            raise InvalidSystemError(f"level {level} must exceed |L(inf)| = {abs(self.d):.6g}")
        key = ("level_crossings", float(level))
        if key not in self._cache:
            self._cache[key] = self._level_crossings(float(level))
        return self._cache[key].copy()

    def _level_crossings(self, level: float) -> np.ndarray:
        if self.order == 0:
            return np.zeros(0)
        # eigenvalues of the frequency-normalized Hamiltonian: every test below is in units
        # of the loop's own characteristic frequency w0, so none depends on the time unit
        w0 = self.characteristic_frequency
        lam = np.linalg.eigvals(self.hamiltonian(level, normalized=True))
        wl = self.frequency_scale[0] / w0
        cand = []
        for x in lam:
            mag = abs(x)
            # a loose test: where |L| stays within ~1e-8 of the level over a band (designs that
            # maximize the margin end there), the eigenvalues of the nearly double crossings are
            # ill-conditioned and leave the axis by ~1e-6 relative (a scale-dependent miss was seen
            # at 1.2e-6); a candidate counts only once the refinement below finds g = 0 at it
            if abs(x.real) <= 1e-3 * max(mag, wl) and x.imag >= -1e-12 * max(mag, wl):
                cand.append(abs(x.imag))
        cand = w0 * np.unique(np.round(np.sort(cand), 14)) if cand else np.zeros(0)
        logl = math.log(level)

        def g(w):
            """``log|L(jw)| - log(level)``: a float at a float, an array at an array."""
            v = np.log(np.abs(self.freqresp(w))) - logl
            return float(v) if np.ndim(w) == 0 else v

        out: list[float] = []
        lost: list[float] = []
        for w0 in cand:
            w = self._refine(g, w0)
            if w is None:
                lost.append(w0)
                continue
            if abs(g(w)) > 1e-6:
                continue
            if any(abs(w - o) <= 1e-9 * max(w, wl * w0) for o in out):
                continue  # the refinement of a loose candidate can land on a root found before
            out.append(w)
        # An eigenvalue near the axis that no bracket around it confirms is the estimate of a
        # nearly double pair (|L| within ~1e-8 of the level over a band): such estimates were seen
        # 0.3 % away from the pair, which then lay inside one cell of the grid below (no sign
        # change there, so the parity check could not see it).  Look around it closely.
        for w0 in lost:
            for w in self._local_crossings(g, w0):
                # (the roots of such a pair are ill-conditioned: two scans agree to ~1e-10 only)
                if not any(abs(w - o) <= 1e-9 * max(w, wl * w0) for o in out):
                    out.append(w)
        # A cheap safety net: sign changes of g on a dense grid that the
        # eigenvalues missed (never seen in tests, but the cost is small).
        grid = self.frequency_grid(400)
        with np.errstate(divide="ignore"):  # |L| may underflow to 0 far above the band
            vals = np.log(np.abs(self.freqresp(grid))) - logl
        found = np.array(out)
        # parity: a sign change of g over a cell means an odd number of crossings in it, no
        # change an even number.  A cell whose found crossings have the other parity misses one,
        # typically the partner of a nearly double pair (|L| within ~1e-8 of the level over a
        # band, the eigenvalues ill-conditioned): look for it between the cell's ends and points
        # just beside each crossing found in it.  Counts per cell by one sorted search.
        found = np.sort(found)
        per_cell = np.searchsorted(found, grid[1:], side="right") - np.searchsorted(found, grid[:-1], side="left")
        changes = np.sign(vals[:-1]) * np.sign(vals[1:]) < 0
        for i in np.flatnonzero(changes != (per_cell % 2 == 1)):
            inside = found[(found >= grid[i]) & (found <= grid[i + 1])]
            pts = [grid[i], grid[i + 1]]
            for wf in inside:
                for d in (1e-8, 1e-6, 1e-4):
                    pts += [x for x in (wf * (1 - d), wf * (1 + d)) if grid[i] < x < grid[i + 1]]
            pts = np.array(sorted(pts))
            gp = g(pts)
            for a, b, ga, gb in zip(pts[:-1], pts[1:], gp[:-1], gp[1:]):
                if ga * gb >= 0 or np.any((inside > a) & (inside < b)):
                    continue
                w = _bisect(g, a, b, 1e-15 * b)
                if not any(abs(w - o) <= 1e-12 * max(w, wl * w0) for o in out):
                    out.append(w)
        return np.array(sorted(out))

    @staticmethod
    def _local_crossings(g, w0: float, width: float = 1e-2, points: int = 2001) -> list[float]:
        """Roots of ``g`` within ``width`` (relative) of ``w0``: a dense local grid, one call.

        Sign changes between samples are bisected; a local extremum of the
        samples whose refined value (:func:`synth.core.norms.refine_max` on the
        cells beside it) lies across the level adds the two roots on its sides,
        so a dip narrower than the spacing is found too.
        """
        if not (w0 > 0 and math.isfinite(w0)):
            return []
        xs = np.linspace(w0 * (1 - width), w0 * (1 + width), points)
        with np.errstate(divide="ignore", invalid="ignore"):
            v = np.asarray(g(xs), dtype=float)
        ok = np.isfinite(v)
        roots: list[float] = []
        for i in np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(v[:-1]) * np.sign(v[1:]) < 0)):
            roots.append(_bisect(g, float(xs[i]), float(xs[i + 1]), 1e-15 * float(xs[i + 1])))
        a, b, c = v[:-2], v[1:-1], v[2:]
        both = ok[:-2] & ok[1:-1] & ok[2:]
        # strict on one side, so a flat run of samples (|L| constant to rounding) is not a row of extrema
        dips = both & (b > 0) & (b <= a) & (b <= c) & ((b < a) | (b < c))    # |L| comes down towards the level
        bumps = both & (b < 0) & (b >= a) & (b >= c) & ((b > a) | (b > c))   # |L| comes up towards the level
        ext = np.flatnonzero(dips | bumps) + 1
        # the extrema closest to the level first, at most LOCAL_EXTREMA of them
        ext = ext[np.argsort(np.abs(v[ext]))][:LOCAL_EXTREMA]
        for i in ext:
            lo_, hi_ = float(xs[i - 1]), float(xs[i + 1])
            if v[i] > 0:
                x, fx = refine_max(lambda x: -np.asarray(g(x), dtype=float), lo_, hi_, 1e-15 * hi_)
                fx = -fx
            else:
                x, fx = refine_max(g, lo_, hi_, 1e-15 * hi_)
            if fx * v[i] < 0 and lo_ < x < hi_:
                roots += [_bisect(g, lo_, x, 1e-15 * x), _bisect(g, x, hi_, 1e-15 * hi_)]
        return roots

    def _refine(self, g, w0: float) -> float | None:
        """Polish an eigenvalue estimate of a level crossing: Newton on g, then a bracket (bisection)."""
        if w0 <= 0:
            return 0.0 if abs(g(0.0)) < 1e-9 else None
        w = w0
        prev = None  # (w, g(w)) of the previous iterate
        for _ in range(8):
            gw = g(w)
            if gw == 0.0:
                return w
            if prev is not None and prev[1] * gw < 0 and abs(w - prev[0]) <= 1e-14 * w:
                # two iterates a few ulps apart with opposite signs: a bracket of machine width
                # (what brentq would end with), so the root is certified without scipy.optimize
                return w if abs(gw) <= abs(prev[1]) else prev[0]
            dg = float(self.log_derivative(w)[0].real)
            if dg == 0.0 or not math.isfinite(gw):
                break
            prev = (w, gw)
            step = gw / dg
            w_new = w - step
            if not (0.5 * w0 < w_new < 2.0 * w0):
                break
            w = w_new
            if abs(step) <= 4e-16 * w:
                return w
        for rel in (1e-10, 1e-8, 1e-6, 1e-4, 1e-3):
            lo, hi = w0 * (1 - rel), w0 * (1 + rel)
            if g(lo) * g(hi) < 0:
                return _bisect(g, lo, hi, 1e-15 * w0)
        # tangency: keep the eigenvalue estimate if it is on the level
        return w0 if abs(g(w0)) < 1e-8 else None

    def frequency_grid(self, points_per_decade: int = 60, extra=()) -> np.ndarray:
        """A log-spaced grid covering the loop's dynamics, plus ``extra`` points.

        Parameters
        ----------
        points_per_decade : int
            Grid density.
        extra : sequence of float
            Frequencies (rad/s) added to the grid.
        """
        wl, wh = self.frequency_scale
        lo = math.log10(wl) - 3
        hi = math.log10(wh) + 3
        n = max(int((hi - lo) * points_per_decade), 50)
        grid = np.logspace(lo, hi, n)
        if len(extra):
            grid = np.union1d(grid, np.asarray(extra, dtype=float))
        return grid

    def closed_loop_poles(self) -> np.ndarray:
        """Roots of ``den(s) + num(s)`` (the closed loop at zero delay), via the state matrix."""
        if self.order == 0:
            return np.zeros(0, dtype=complex)
        Acl = self.A - np.outer(self.B, self.C) / (1.0 + self.d)
        return np.linalg.eigvals(Acl)

    def unstable_count(self) -> int:
        """Closed-loop poles at zero delay in the closed right half plane.

        Up to order :data:`EXACT_COUNT_MAX_ORDER` (state-space factors up to
        :data:`EXACT_COUNT_MAX_SS_ORDER`) decided in exact arithmetic: the Routh
        array of ``den + num`` formed from the loop's own data
        (:func:`synth.core.exact.right_half_plane_roots`; 0.25 ms at order 8, 21 ms at 22),
        and where the array is singular (a closed-loop root on or placed
        symmetrically about the imaginary axis) by Sturm sequences of ``den + num``
        on the axis (:func:`synth.core.exact.root_counts`: axis roots counted
        with multiplicity, as unstable).
        Above those orders by the Nyquist criterion, ``Z = P - N``: ``P``
        the open-loop right-half-plane poles, ``N`` the encirclements of
        ``-1`` summed over the exact real-axis crossings of ``L(jw)`` left of
        ``-1`` (:meth:`real_axis_crossings`).  It depends only on the factored
        evaluation of ``L``, which stays accurate where the eigenvalues of a
        closed-loop state matrix do not (clustered or repeated poles at high
        order).  When ``L`` has poles on or next to the imaginary axis, or the
        curve passes through ``-1``, the eigenvalues of the closed-loop state
        matrix decide, with a pole counted as on the axis when its real part is
        within ``1e-10`` of its magnitude (or of the lowest pole/zero frequency).
        """
        key = ("unstable_count",)
        if key not in self._cache:
            n = self._exact_unstable_count()
            if n is None:
                n = self._nyquist_count()
            if n is None:
                p = self.closed_loop_poles()
                floor = self.frequency_scale[0]
                n = int(np.sum(p.real >= -1e-10 * np.maximum(np.abs(p), floor)))
            self._cache[key] = n
        return self._cache[key]

    def _exact_unstable_count(self) -> int | None:
        factors = self.rational.exact_factors()
        if not _exact_affordable(self.order, factors):
            return None
        p = closed_loop_polynomial(factors)
        n = right_half_plane_roots(p)
        if n is None and any(p):
            # a singular Routh array (a root on the axis, or a pair placed symmetrically about it)
            rhp, axis = root_counts(p)
            n = rhp + axis
        return n

    def _nyquist_count(self) -> int | None:
        wl = self.frequency_scale[0]
        if self.order == 0 or np.any(np.abs(self.poles.real) <= 1e-8 * np.maximum(np.abs(self.poles), wl)):
            return None
        enc = 0  # counterclockwise encirclements of -1 over w in (-inf, inf)
        for w in self.real_axis_crossings():
            v = self.freqresp(w)[()]
            if not v.real < -1.0:
                if abs(v.real + 1.0) <= 1e-9:
                    return None  # through -1: a closed-loop pole on the axis
                continue
            dv = complex(self.log_derivative(w)[0]) * v  # d L(jw) / dw
            if dv.imag == 0.0:
                return None  # tangent to the real axis: not a crossing we can sign
            sign = 1 if dv.imag < 0 else -1
            enc += sign if w == 0.0 else 2 * sign  # w and -w cross alike (conjugate symmetry)
        # the curve passes through -1 only where |L| = 1: a closed-loop pole on the axis that no
        # real-axis crossing shows when L(jw) runs along the real axis (L = k / (s^2 - a^2))
        for w in self.level_crossings(1.0):
            if abs(self.freqresp(w)[()] + 1.0) <= 1e-9:
                return None
        z = self.open_loop_unstable_count() - enc
        return z if z >= 0 else None

    def real_axis_crossings(self) -> np.ndarray:
        """Every ``w >= 0`` where ``L(jw)`` is real (finite), sorted.

        Candidates are the imaginary-axis zeros of ``L(s) - L(-s)``, whose
        realization ``(diag(A, -A), [B; B], [C, C], 0)`` is built in normalized
        frequency; each is refined on ``Im L(jw) / |L(jw)|`` by bracketing,
        and sign changes on a dense grid are added (as for the level
        crossings).  Memoized.
        """
        key = ("real_axis_crossings",)
        if key not in self._cache:
            self._cache[key] = self._real_axis_crossings()
        return self._cache[key].copy()

    def _real_axis_crossings(self) -> np.ndarray:
        out: list[float] = []
        if self.gain == 0.0:
            return np.zeros(0)
        L0 = self.freqresp(0.0)[()]
        if np.isfinite(L0):
            out.append(0.0)  # L(0) of a real system is real (its computed imaginary part is round-off)
        n = self.order
        if n == 0:
            return np.array(out)
        w0 = self.characteristic_frequency
        wl = self.frequency_scale[0] / w0

        def f(w):
            """``Im L(jw) / |L(jw)|``: a float at a float, an array at an array."""
            v = self.freqresp(w)
            r = v.imag / np.abs(v)
            return float(r) if np.ndim(w) == 0 else r

        A = self.A / w0
        B = self.B / w0
        A2 = np.block([[A, np.zeros((n, n))], [np.zeros((n, n)), -A]])
        _, zeros, _ = ss_zpk(_ss(A2, np.concatenate([B, B]), np.concatenate([self.C, self.C]), 0.0))
        cand = sorted(w0 * abs(z.imag) for z in zeros
                      if abs(z.real) <= 1e-6 * max(abs(z), wl) and z.imag > 0)

        def bracket(lo, hi):
            return _bisect(f, lo, hi, 1e-15 * hi)

        for w in cand:
            for rel in (1e-10, 1e-8, 1e-6, 1e-4, 1e-3):
                lo, hi = w * (1 - rel), w * (1 + rel)
                if f(lo) * f(hi) < 0:
                    got = bracket(lo, hi)
                    if not any(abs(got - o) <= 1e-9 * got for o in out):
                        out.append(got)
                    break
        grid = self.frequency_grid(400)
        Lg = self.freqresp(grid)
        with np.errstate(invalid="ignore", divide="ignore"):
            vals = Lg.imag / np.abs(Lg)
        for i in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0):
            got = bracket(grid[i], grid[i + 1])
            if not any(abs(got - o) <= 1e-7 * got for o in out):
                out.append(got)
        return np.array(sorted(out))

    def open_loop_unstable_count(self) -> int:
        """Poles of ``L`` in the open right half plane (relative test, as :meth:`unstable_count`)."""
        floor = self.frequency_scale[0]
        return int(np.sum(self.poles.real > 1e-12 * np.maximum(np.abs(self.poles), floor)))


def _frequency_scale(poles: np.ndarray, zeros: np.ndarray, gain: float) -> tuple[float, float]:
    """Smallest and largest pole/zero magnitude that is nonzero relative to the largest one."""
    mags = np.abs(np.concatenate([poles, zeros]))
    if mags.size:
        mags = mags[mags > 1e-12 * mags.max()]
    if mags.size == 0:
        # k / s^m: |L(jw)| = 1 at w = |k|^(1/m)
        m = poles.size - zeros.size
        w = abs(gain) ** (1.0 / m) if m > 0 and gain != 0.0 else 1.0
        return w, w
    return float(mags.min()), float(mags.max())


def _factor_roots(r: Rational) -> tuple[np.ndarray, np.ndarray, float] | None:
    """``(zeros, poles, gain)`` of a product of coefficient factors, factor by factor.

    The roots of an expanded product are far less accurate than its factors' own roots
    (at order 22 ``|L(jw)|`` read from them was 1e-7 off, and at order 47 the Hamiltonian
    of its companion realization lost a crossover pair); ``None`` when ``r`` is not such a
    product (given as zpk or state space, or one factor in state space: those keep their
    own data)."""
    if r.zpk is not None or r.ss is not None or not r.factors:
        return None
    if any(f.zpk is not None or f.ss is not None for f in r.factors):
        return None
    k = float(np.prod([f.gain() for f in r.factors]))
    poles = np.concatenate([f.poles() for f in r.factors])
    zeros = np.concatenate([f.zeros() for f in r.factors]) if k != 0.0 else np.zeros(0, complex)
    if len(poles) != len(r.den) - 1 or len(zeros) != (len(r.num) - 1 if k != 0.0 else 0):
        return None  # an exactly cancelled leading coefficient (cannot happen for a product); keep the product
    return zeros, poles, k


def _balanced_realization(r: Rational, factored: tuple | None = None):
    if r.zpk is not None or factored is not None:
        # realize L(w0 s) from the normalized factors and scale back (A = w0 An, B = w0 Bn):
        # the solvers' normalized realization (A / w0, B / w0) is then the same, to rounding,
        # whatever the time unit of the loop
        z, p, k = r.zpk if r.zpk is not None else factored
        wl, wh = _frequency_scale(p, z, k)
        w0 = math.sqrt(wl * wh)
        An, Bn, C, d = zpk_realization(z / w0, p / w0, k * w0 ** (len(z) - len(p)))
        A, B = w0 * An, w0 * Bn
    elif r.ss is not None:
        A = np.asarray(r.ss.A, dtype=float)
        B = np.asarray(r.ss.B, dtype=float)[:, 0]
        C = np.asarray(r.ss.C, dtype=float)[0, :]
        d = float(np.asarray(r.ss.D, dtype=float)[0, 0])
    else:
        num = r.num
        den = r.den
        if len(num) < len(den):
            num = np.concatenate([np.zeros(len(den) - len(num)), num])
        A, B, C, d = companion(num, den)
        B, C = B[:, 0], C[0, :]
    if A.shape[0]:
        # Ab = T^{-1} A T with T = diag(sc): B -> T^{-1} B, C -> C T
        with np.errstate(invalid="ignore"):
            # scipy casts the permutation LAPACK leaves unset (permute=False) to int: for a companion
            # matrix with entries over ~50 decades that cast warns, the scaling itself is fine
            A, (sc, _) = sla.matrix_balance(A, permute=False, separate=True)
        B = B / sc
        C = C * sc
    return A, B, C, d


def ss_zpk(sys) -> tuple[np.ndarray, np.ndarray, float]:
    """Poles, invariant zeros and gain of a SISO state-space model, without forming coefficients.

    The number of finite zeros is ``n - r`` with ``r`` the structural relative
    degree (:func:`synth.lti.ss_relative_degree`); with ``D != 0`` they are the
    eigenvalues of ``A - B C / D``, otherwise the ``n - r`` finite generalized
    eigenvalues of the Rosenbrock pencil (computed in normalized frequency).
    The gain is the first nonzero Markov parameter ``C A^{r-1} B`` (``D`` when
    ``r = 0``), exact, not matched at a sample point.

    Parameters
    ----------
    sys : object with A, B, C, D
        A SISO realization (a ``control.StateSpace`` or any record with those matrices).
    """
    A = np.asarray(sys.A, dtype=float)
    n = A.shape[0]
    B = np.asarray(sys.B, dtype=float).reshape(n)
    C = np.asarray(sys.C, dtype=float).reshape(n)
    d = float(np.asarray(sys.D, dtype=float)[0, 0])
    poles = np.linalg.eigvals(A) if n else np.zeros(0, complex)
    if n == 0:
        return poles, np.zeros(0, complex), d
    r = ss_relative_degree(A, B, C, d)
    if r > n:
        return poles, np.zeros(0, complex), 0.0
    if r == 0:
        return poles, np.linalg.eigvals(A - np.outer(B, C) / d), d
    gain = float(C @ np.linalg.matrix_power(A, r - 1) @ B)
    if r == n:
        return poles, np.zeros(0, complex), gain
    w0 = max(float(np.max(np.abs(poles))), np.finfo(float).tiny)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A / w0
    M[:n, n] = B / np.linalg.norm(B)
    M[n, :n] = C / np.linalg.norm(C)
    N = np.zeros((n + 1, n + 1))
    N[:n, :n] = np.eye(n)
    alpha, beta = sla.eigvals(M, N, homogeneous_eigvals=True)
    # the n - r eigenvalues of largest |beta| / |alpha| are the finite ones
    ratio = np.abs(beta) / np.maximum(np.abs(alpha), np.finfo(float).tiny)
    keep = np.argsort(-ratio)[: n - r]
    zeros = w0 * alpha[keep] / beta[keep]
    return poles, zeros, gain


def series_loop(*systems: SystemLike, name: str = "loop") -> Loop:
    """The open loop ``G1 G2 ...`` validated for delay analysis, without building a control object.

    Parameters
    ----------
    *systems : control.TransferFunction, control.StateSpace or (num, den)
        The factors of the loop (plant, controller, constant gains as ``([k], [1])``).
    name : str
        What to call the loop in error messages.

    Returns
    -------
    Loop
        The same loop as ``as_loop(synth.lti.series(*systems))`` (the product in the
        numerically best form of its factors), built without importing python-control
        when every factor is given by coefficients: what the command line uses.

    Raises
    ------
    InvalidSystemError
        As :func:`as_loop`.
    """
    return as_loop(Rational.series(*systems), name)


def _exact_affordable(order: int, factors: tuple) -> bool:
    """Whether the exact decisions are within their caps: order and state-space factors' order."""
    ss_order = max((np.asarray(f[1]).shape[0] for f in factors if f[0] == "ss"), default=0)
    return order <= EXACT_COUNT_MAX_ORDER and ss_order <= EXACT_COUNT_MAX_SS_ORDER


def is_stable(system: SystemLike, name: str = "system") -> bool:
    """Whether every pole of ``system`` lies in the open left half-plane.

    Decided in exact arithmetic on the system's own data
    (:func:`synth.core.exact.hurwitz`: its poles where it is given by them, else
    the Routh array of each factor's denominator in integers) up to order
    :data:`EXACT_COUNT_MAX_ORDER` with state-space factors up to
    :data:`EXACT_COUNT_MAX_SS_ORDER`; above that from the computed poles.  A
    pole within round-off of the imaginary axis (a lightly damped or repeated
    pair, whose computed roots can land on the wrong side) is therefore placed
    on its true side.

    Parameters
    ----------
    system : SystemLike
        The system (a controller, a weight, a plant).
    name : str
        Its name in error messages.

    Returns
    -------
    bool
    """
    r = as_rational(system, name)
    factors = r.exact_factors()
    if _exact_affordable(r.order, factors):
        return hurwitz(factors)
    return bool(np.all(r.poles().real < 0))


def as_loop(L: SystemLike, name: str = "loop") -> Loop:
    """Validate an open loop for delay analysis.

    Parameters
    ----------
    L : control.TransferFunction, control.StateSpace, (num, den) or Loop
        The open loop (a :class:`Loop` is returned as is).
    name : str
        What to call the loop in error messages.

    Returns
    -------
    Loop

    Raises
    ------
    InvalidSystemError
        If the loop is improper, has NaN coefficients, or ``|L(inf)| >= 1``
        (then ``1 + L e^{-hs}`` is a neutral system whose high-frequency roots
        approach or cross the imaginary axis for every delay: no delay margin).
    """
    if isinstance(L, Loop):
        return L
    r = as_rational(L, name)
    factored = _factor_roots(r)
    A, B, C, dd = _balanced_realization(r, factored)
    # L(inf) from the realization's feedthrough (exact), not from coefficients that a
    # state-space-to-polynomial conversion may have polluted with round-off
    d = dd if r.ss is not None else r.high_frequency_gain
    if abs(d) >= 1.0:
        raise InvalidSystemError(
            f"{name} has |L(inf)| = {abs(d):.6g} >= 1: with any delay the closed loop is a neutral "
            "system with roots on or right of the imaginary axis at high frequency"
        )
    if r.zpk is not None or factored is not None:
        zeros, poles, gain = r.zpk if r.zpk is not None else factored
        zeros = zeros.copy()
        d = r.high_frequency_gain
    elif r.ss is not None:
        poles, zeros, gain = ss_zpk(_ss(A, B, C, dd))
    else:
        poles = np.roots(r.den) if len(r.den) > 1 else np.zeros(0, complex)
        zeros = r.zeros()
        gain = float(r.num[0]) if np.any(r.num) else 0.0
    if not np.any(r.num):
        zeros = np.zeros(0, complex)
    return Loop(r, A, B, C, dd, np.asarray(poles, complex), np.asarray(zeros, complex), gain)
