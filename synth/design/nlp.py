"""The gridded NLP: maximize ``tau`` over a parameterization, solved by IPOPT.

Decision variables ``(x, y, tau)``: ``x`` the controller parameters, ``y``
the closed-loop poles (log parameters of stable factors, see below), ``tau``
the delay to be certified.  With ``G(jw) = P(jw) F(jw)`` precomputed and the
core ``n/d`` symbolic, ``L(jw) = G(jw) n(jw)/d(jw)``::

    maximize    tau
    subject to  |1 + L(jw_i) exp(-j w_i theta_i tau)|^2 >= delta^2    (delay rows)
                |L(jw_i)|^2 <= (1 - delta)^2                          (roll-off rows)
                |1 + L(jw_i)|^2 >= 1 / M^2                            (sensitivity rows)
                phi(sigma; x) / lead(x) = m(sigma; y)                 (nominal stability)
                bounds on x, y and tau

Tuning goals (:mod:`synth.design.goals`) add, per plant block, the rows of
:class:`BoundRows` for every closed-loop bound (``||KS||``, ``||T||``,
``||C||``, roll-off, weighted)::

                ln |W(jw_i) N_X(jw_i)|^2 - ln |D_X(jw_i)|^2 <= 0          (goal grid rows)
                same at tracked maxima v_k, with d/d ln w of it = 0     (goal peaks)

(``N_S = 1``, ``N_T = L``, ``N_KS = C``, ``D = 1 + L``; ``N = L`` or ``C``
and ``D = 1`` for the roll-off and the controller gain), the phase-margin rows
``PM <= psi(w_k) - w_k h0 <= 2 pi - PM`` at the tracked crossovers, the
gain-margin rows at tracked phase crossovers ``v_k`` of ``L e^{-s h0}``
(``arg(-L(jv_k) e^{-j v_k h0}) = 0`` and ``|ln |L(jv_k)|| >= ln GM`` on the
crossover's side of 1), rows on ``x`` alone (the controller bandwidth,
``x_rows``) and rows on the pole variables ``y`` (closed-loop pole goals,
``PlantBlock.pole_goals``, below).

``phi = D_P F_den d + N_P F_num n`` is the closed-loop characteristic
polynomial at zero delay, written in ``sigma = s / w0``, and ``m(sigma; y)`` a
monic product of factors ``sigma^2 + e^{y_a} sigma + e^{y_b}`` and
``sigma + e^{y_c}``: every feasible point has a Hurwitz closed loop.
The closed-loop pole goals are smooth rows on ``y`` (``a`` the decay rate in
units of ``w0``): ``y_c >= ln a`` per real factor; per quadratic
``e^{y_a} >= 2 a`` and ``1 - e^{y_a} / a + e^{y_b} / a^2 >= 0`` (the factor
shifted by ``a`` has nonnegative coefficients: both roots, complex or real,
in ``Re sigma <= -a``); the damping ``zeta`` ``y_a - y_b / 2 >= ln(2 zeta)``.

Several plants (robust design): the NLP carries one :class:`PlantBlock` per
plant, all sharing ``x`` and ``tau``; each block brings its own pole
variables ``y_i`` (nominal stability of plant ``i``), tracked crossovers
(``tau`` is then at most every plant's certified delay), peaks of ``|S_i|``,
extrema of ``|L_i|``, guards and grid rows, emitted by :func:`block_rows`.
One block is the single-plant NLP, variable for variable and row for row.

``L(jw)`` is one CasADi SX function of a single frequency mapped over the
distinct grid frequencies (``Function.map``); the rows are MX vector
expressions on top, so the graph stays small however many rows the adaptive
refinement adds.  IPOPT uses the exact Hessian.  The rows of the form
``|alpha + G C(jw) e^{-j rho tau}|^2`` (delay, roll-off, sensitivity rows and
guards: nearly all rows) and the goals' grid rows (logarithms of such
magnitudes) get their Jacobian and their multiplier-weighted Hessian in
closed form (:mod:`synth.design.grid_derivatives`, passed to ``nlpsol`` as
``jac_g`` and ``hess_lag``, with the structure CasADi's AD would give);
CasADi differentiates the other rows.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import casadi as ca
import numpy as np

from .grid_derivatives import CoefficientDerivatives, GridRows, LogRows, grid_callbacks
from .parameterize import Parameterization, poly_mul

PRINT_LEVEL = 0
EXPAND = False  # expanding the MX graph to SX was measured slower here (nlpsol construction dominates)
CLOSED_FORM_GRID = True  # grid rows' Jacobian and Lagrangian Hessian in closed form (grid_derivatives)

__all__ = ["Rows", "NLPSolution", "LoopModel", "BoundRows", "PlantBlock", "block_rows", "pole_goal_rows", "solve_gridded", "group_stable_roots", "roots_to_y"]


@dataclass
class Rows:
    """The grid rows of one solve (frequencies in rad/s, ``h = theta tau``).

    Attributes
    ----------
    delay_w, delay_theta : numpy.ndarray
        Frequencies and delay fractions of the delay rows.
    rolloff_w : numpy.ndarray
        Frequencies of the roll-off rows.
    sens_w : numpy.ndarray
        Frequencies of the sensitivity rows.
    """

    delay_w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    delay_theta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rolloff_w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sens_w: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def size(self) -> int:
        return len(self.delay_w) + len(self.rolloff_w) + len(self.sens_w)


@dataclass(frozen=True)
class NLPSolution:
    """Outcome of one IPOPT solve.

    Attributes
    ----------
    x : numpy.ndarray
        Controller parameters.
    ys : tuple of numpy.ndarray
        Pole variables, one entry per plant block.
    tau : float
        The certified delay of the NLP.
    block_crossovers : tuple of numpy.ndarray
        Tracked crossover frequencies, one entry per plant block.
    success : bool
        IPOPT reported success.
    return_status : str
        IPOPT's return status.
    iterations : int
        IPOPT iterations.
    time : float
        Seconds.
    constraints : int
        Rows of the NLP.
    """

    x: np.ndarray
    ys: tuple
    tau: float
    block_crossovers: tuple
    success: bool
    return_status: str
    iterations: int
    time: float
    constraints: int

    @property
    def y(self) -> np.ndarray:
        """The pole variables of the first block."""
        return self.ys[0]

    @property
    def crossovers(self) -> np.ndarray:
        """The tracked crossovers of the first block."""
        return self.block_crossovers[0]


def group_stable_roots(roots: np.ndarray):
    """Split stable roots into quadratic factors (pairs) and at most one real root.

    Parameters
    ----------
    roots : numpy.ndarray
        The roots.
    """
    roots = np.asarray(roots, complex)
    tol = 1e-9
    cplx = [r for r in roots if r.imag > tol * max(1.0, abs(r))]
    real = sorted([r.real for r in roots if abs(r.imag) <= tol * max(1.0, abs(r))])
    quads = [(r.real, abs(r) ** 2) for r in cplx]  # s^2 - 2 Re s + |r|^2
    while len(real) >= 2:
        a, b = real.pop(0), real.pop(0)
        quads.append((0.5 * (a + b), a * b))
    return quads, real


def roots_to_y(roots: np.ndarray, w0: float) -> np.ndarray | None:
    """Log parameters ``y`` of the monic stable polynomial with these roots (in sigma = s/w0).

    Parameters
    ----------
    roots : numpy.ndarray
        The roots (rad/s); ``None`` is returned when one is not in the open left half plane.
    w0 : float
        The normalizing frequency.
    """
    roots = np.asarray(roots, complex) / w0
    if roots.size and np.max(roots.real) >= 0:
        return None
    quads, real = group_stable_roots(roots)
    y = []
    for re, prod in quads:
        y += [math.log(-2.0 * re), math.log(prod)]
    y += [math.log(-r) for r in real]
    return np.array(y)


def _poly_from_y(y, nq: int, nr: int):
    m = [1.0]
    for q in range(nq):
        m = poly_mul(m, [1.0, ca.exp(y[2 * q]), ca.exp(y[2 * q + 1])])
    for r in range(nr):
        m = poly_mul(m, [1.0, ca.exp(y[2 * nq + r])])
    return m


class LoopModel:
    """CasADi pieces for one (plant, parameterization): ``C(jw)`` and the closed-loop polynomial.

    Parameters
    ----------
    par : Parameterization
        The controller parameterization.
    plant_num, plant_den : numpy.ndarray
        The plant's coefficients (normalized frequency, highest power first).
    """

    def __init__(self, par: Parameterization, plant_num: np.ndarray, plant_den: np.ndarray):
        self.par = par
        x = ca.SX.sym("x", par.size)
        w = ca.SX.sym("w")
        num, den = par.core(x)

        def horner(coeffs):
            re, im = 0, 0
            for c in coeffs:
                re, im = -im * w + c, re * w
            return re, im

        nr, ni = horner(num)
        dr, di = horner(den)
        dd = dr * dr + di * di
        self.fC = ca.Function("C", [x, w], [(nr * dr + ni * di) / dd, (ni * dr - nr * di) / dd])
        # full loop L(jw) = P(jw) F(jw) n(jw)/d(jw) at a symbolic frequency
        pn = np.polymul(plant_num, par.fixed_num)
        pd = np.polymul(plant_den, par.fixed_den)
        ar, ai = horner([float(c) for c in pn])
        br, bi = horner([float(c) for c in pd])
        bb = br * br + bi * bi
        gr = (ar * br + ai * bi) / bb
        gi = (ai * br - ar * bi) / bb
        cr = (nr * dr + ni * di) / dd
        ci = (ni * dr - nr * di) / dd
        lr = gr * cr - gi * ci
        li = gr * ci + gi * cr
        self.fL = ca.Function("L", [x, w], [lr, li])
        # the full controller F(jw) n(jw)/d(jw) (the closed-loop bounds on K S and on C)
        fr, fi = horner([float(c) for c in par.fixed_num])
        er, ei = horner([float(c) for c in par.fixed_den])
        ee = er * er + ei * ei
        Fr, Fi = (fr * er + fi * ei) / ee, (fi * er - fr * ei) / ee
        self._sym = (x, w, lr, li, Fr * cr - Fi * ci, Fr * ci + Fi * cr, horner)
        self._bound_functions: dict = {}
        # |1 + L(jw)|^2 and its logarithmic slope d ln|1+L|^2 / d ln w (zero at a
        # local maximum of |S|: the tracked sensitivity peaks)
        fs = (1 + lr) ** 2 + li ** 2
        self.fS = ca.Function("S", [x, w], [fs, w * ca.jacobian(fs, w) / fs])
        # |L(jw)|^2 and its logarithmic slope (zero at a local extremum of |L|:
        # the tracked extrema that keep |L| on its side of 1)
        fm = lr ** 2 + li ** 2
        self.fM = ca.Function("Lmag", [x, w], [fm, w * ca.jacobian(fm, w) / fm])
        dpf = np.polymul(plant_den, par.fixed_den)
        npf = np.polymul(plant_num, par.fixed_num)
        phi = _padd_list(poly_mul([float(c) for c in dpf], den), poly_mul([float(c) for c in npf], num))
        n = len(phi) - 1
        w0 = par.w0
        # coefficients in sigma = s/w0, highest first: phi_k s^k = phi_k w0^k sigma^k
        phis = [phi[i] * w0 ** (n - i) for i in range(n + 1)]
        lead = phis[0]
        self.degree = n
        self.nq, self.nr = n // 2, n % 2
        self.fphi = ca.Function("phi", [x], [ca.vertcat(*[p / lead for p in phis[1:]])])
        self.plant_num, self.plant_den = plant_num, plant_den
        self._core = (x, num, den)
        self._coefficients: CoefficientDerivatives | None = None

    @property
    def coefficients(self) -> CoefficientDerivatives:
        """The core's coefficients with their derivatives (the grid rows' closed-form derivatives; built once)."""
        if self._coefficients is None:
            x, num, den = self._core
            self._coefficients = CoefficientDerivatives(num, den, x)
        return self._coefficients

    def bound_function(self, kind: str, num: tuple, den: tuple) -> ca.Function:
        """``(x, w) -> (ln r, d ln r / d ln w)`` with ``r = |W N_X|^2 / |D_X|^2`` (memoized).

        ``N_S = 1``, ``N_T = L``, ``N_KS = C``, ``N_L = L``, ``N_C = C``;
        ``D = 1 + L`` for the closed-loop maps ``S, T, KS`` and ``D = 1`` for
        ``L`` and ``C``.  The row ``ln r <= 0`` is ``|W X(jw)| <= 1``.

        Parameters
        ----------
        kind : {"S", "T", "KS", "L", "C"}
            The bounded map.
        num, den : tuple of float
            The weight ``W`` (normalized frequency, bound folded in).
        """
        key = (kind, tuple(num), tuple(den))
        if key not in self._bound_functions:
            x, w, lr, li, cr, ci, horner = self._sym
            ar, ai = horner([float(c) for c in num])
            br, bi = horner([float(c) for c in den])
            ww = (ar * ar + ai * ai) / (br * br + bi * bi)
            nn = {"S": 1.0, "T": lr ** 2 + li ** 2, "KS": cr ** 2 + ci ** 2, "L": lr ** 2 + li ** 2,
                  "C": cr ** 2 + ci ** 2}[kind]
            dd = (1 + lr) ** 2 + li ** 2 if kind in ("S", "T", "KS") else 1.0
            lnr = ca.log(ww) + (ca.log(nn) if kind != "S" else 0.0) - (ca.log(dd) if kind in ("S", "T", "KS") else 0.0)
            self._bound_functions[key] = ca.Function(f"bound_{kind}", [x, w], [lnr, w * ca.jacobian(lnr, w)])
        return self._bound_functions[key]

    def closed_loop_roots(self, xv) -> np.ndarray:
        """Roots of the closed-loop characteristic polynomial at zero delay.

        Parameters
        ----------
        xv : numpy.ndarray
            The controller parameters.
        """
        num, den = self.par.coefficients(xv)
        phi = np.polyadd(np.polymul(self.plant_den, den), np.polymul(self.plant_num, num))
        return np.roots(phi)


def _padd_list(a, b):
    n = max(len(a), len(b))
    a = [0] * (n - len(a)) + list(a)
    b = [0] * (n - len(b)) + list(b)
    return [p + q for p, q in zip(a, b)]


@dataclass(frozen=True, kw_only=True)
class BoundRows:
    """The rows of one closed-loop bound ``|W(jw) N_X(jw)|^2 <= |D_X(jw)|^2`` (a tuning goal).

    Grid rows ``ln r(w_i) <= 0`` and tracked local maxima: frequency variables
    ``v_k`` with ``d ln r / d ln w = 0`` and ``ln r(v_k) <= 0``, like the
    tracked peaks of ``|S|`` (see :meth:`LoopModel.bound_function`).

    Attributes
    ----------
    kind : {"S", "T", "KS", "L", "C"}
        The bounded map.
    num, den : tuple of float
        The weight (normalized frequency; a plain bound ``b`` is ``W = 1 / b``).
    grid : numpy.ndarray
        Grid frequencies of the rows.
    peaks : tuple of float
        Starting frequencies of the tracked maxima.
    lower : float
        Tracked maxima stay at or above this frequency (the roll-off band's edge; 0 otherwise).
    """

    kind: str
    num: tuple
    den: tuple
    grid: np.ndarray = field(default_factory=lambda: np.zeros(0))
    peaks: tuple = ()
    lower: float = 0.0


@dataclass(frozen=True, kw_only=True)
class PlantBlock:
    """Everything one plant contributes to the NLP: its variables and its rows.

    One NLP carries several blocks that share the controller parameters ``x``
    and the delay ``tau``; each block adds its closed-loop pole variables
    ``y`` (nominal stability of its plant), its tracked frequencies
    (crossovers, peaks of ``|S|``, extrema of ``|L|``) and its rows
    (:func:`block_rows`).  With one block the NLP is the single-plant one.

    Attributes
    ----------
    model : LoopModel
        CasADi pieces of this plant's loop.
    G : callable
        ``w -> P(jw) F(jw)`` of this plant (numeric).
    y0 : numpy.ndarray
        Starting closed-loop pole variables (see :func:`roots_to_y`).
    rows : Rows
        Grid rows (delay, roll-off, sensitivity).
    crossovers : tuple of (float, float)
        Tracked gain crossovers ``(w_k, psi_k)`` at the start.
    guards : tuple of (float, float, float)
        Side guards ``(w, lo, hi)`` on ``|L(jw)|^2``.
    peaks : tuple of float
        Tracked local maxima of ``|S|`` (frequencies), used when a bound is set.
    extrema : tuple of (float, float, float)
        Tracked local extrema of ``|L|``: ``(u, lo, hi)`` on ``|L(ju)|^2``.
    y_bounds : tuple of arrays or None
        Trust region on ``y`` (``(lo, hi)``).
    bounds : tuple of BoundRows
        Closed-loop bounds of the tuning goals (grid rows and tracked maxima).
    phase_margin : (float, float) or None
        ``(PM, h0)``: at every tracked crossover ``PM <= psi(w_k) - w_k h0 <= 2 pi - PM`` (radians).
    phase_crossovers : tuple of (float, int, float)
        Tracked phase crossovers of ``L e^{-s h0}`` (goal ``MinGainMargin``):
        ``(w_k, side, level)`` with the rows ``arg(-L(jv_k) e^{-j v_k h0}) = 0``
        and ``ln|L(jv_k)| <= -level`` (``side = -1``) or ``>= level``
        (``side = +1``) at the frequency variable ``v_k``; ``w_k = 0`` is the
        fixed crossing at zero frequency (``L(0)`` real), a row without variable.
    gain_margin_delay : float
        The nominal delay ``h0`` of those rows.
    pole_goals : tuple of (str, float)
        Closed-loop pole goals on ``y``: ``("decay", a)`` (every root in
        ``Re sigma <= -a``, normalized) and ``("damping", zeta)``.
    """

    model: LoopModel
    G: Callable[[np.ndarray], np.ndarray]
    y0: np.ndarray
    rows: Rows = field(default_factory=Rows)
    crossovers: tuple = ()
    guards: tuple = ()
    peaks: tuple = ()
    extrema: tuple = ()
    y_bounds: tuple | None = None
    bounds: tuple = ()
    phase_margin: tuple | None = None
    phase_crossovers: tuple = ()
    gain_margin_delay: float = 0.0
    pole_goals: tuple = ()

    @property
    def tracked_phase_crossovers(self) -> tuple:
        """The phase crossovers with a frequency variable (``w > 0``)."""
        return tuple(pc for pc in self.phase_crossovers if pc[0] > 0)

    def active(self, *, feasibility_only: bool, bounded: bool) -> "PlantBlock":
        """The block as one solve uses it (tracked sets dropped in phase one, peaks without a bound).

        Parameters
        ----------
        feasibility_only : bool
            Phase one: no tracked frequencies, no guards.
        bounded : bool
            A sensitivity bound is imposed (peaks are tracked only then).
        """
        if feasibility_only:
            return dataclasses.replace(self, crossovers=(), guards=(), peaks=(), extrema=(), bounds=(),
                                       phase_crossovers=())
        return dataclasses.replace(
            self, crossovers=tuple((float(wc), float(ps)) for wc, ps in self.crossovers),
            peaks=tuple(float(w) for w in self.peaks) if bounded else (),
            extrema=tuple((float(a), float(b), float(c)) for a, b, c in self.extrema))

    @property
    def frequency_count(self) -> int:
        """Tracked frequency variables of the block (crossovers, peaks, extrema)."""
        return (len(self.crossovers) + len(self.peaks) + len(self.extrema) + sum(len(b.peaks) for b in self.bounds)
                + len(self.tracked_phase_crossovers))

    def frequency_start(self) -> np.ndarray:
        """Starting values of the tracked frequencies (crossovers, peaks, extrema)."""
        return np.concatenate([np.array([c[0] for c in self.crossovers]), np.array(self.peaks, float),
                               np.array([e[0] for e in self.extrema]),
                               *[np.array(b.peaks, float) for b in self.bounds],
                               np.array([pc[0] for pc in self.tracked_phase_crossovers], float)])

    def frequency_bounds(self, crossover_box: float, peak_box: float) -> tuple[np.ndarray, np.ndarray]:
        """Boxes of the tracked frequencies: ``w / box .. w box``.

        Parameters
        ----------
        crossover_box : float
            Relative box of the crossovers.
        peak_box : float
            Relative box of the peaks and extrema.
        """
        wc0 = np.array([c[0] for c in self.crossovers])
        wp0 = np.array(self.peaks, float)
        we0 = np.array([e[0] for e in self.extrema])
        bl = [np.maximum(np.array(b.peaks, float) / peak_box, b.lower) for b in self.bounds]
        bu = [np.array(b.peaks, float) * peak_box for b in self.bounds]
        wx0 = np.array([pc[0] for pc in self.tracked_phase_crossovers], float)
        return (np.concatenate([wc0 / crossover_box, wp0 / peak_box, we0 / peak_box, *bl, wx0 / crossover_box]),
                np.concatenate([wc0 * crossover_box, wp0 * peak_box, we0 * peak_box, *bu, wx0 * crossover_box]))


def pole_goal_rows(ys, nq: int, nr: int, kind: str, level: float) -> tuple[list, list]:
    """Rows ``expression >= lower`` on the closed-loop pole variables of one block.

    Parameters
    ----------
    ys : casadi.MX
        The block's pole variables (``nq`` quadratic factors first, then ``nr`` real ones).
    nq, nr : int
        The factor counts.
    kind : {"decay", "damping"}
        ``"decay"``: every root in ``Re sigma <= -level``; ``"damping"``: every
        quadratic factor with damping ``>= level``.
    level : float
        The normalized decay rate or the damping ratio.

    Returns
    -------
    tuple of lists
        Row expressions and their lower bounds (the upper bounds are ``inf``).
    """
    g, lo = [], []
    if kind == "decay":
        la = math.log(level)
        for q in range(nq):
            ya, yb = ys[2 * q], ys[2 * q + 1]
            g.append(ya)
            lo.append([math.log(2.0) + la])
            g.append(1.0 - ca.exp(ya - la) + ca.exp(yb - 2.0 * la))
            lo.append([0.0])
        for r in range(nr):
            g.append(ys[2 * nq + r])
            lo.append([la])
    elif kind == "damping":
        for q in range(nq):
            g.append(ys[2 * q] - 0.5 * ys[2 * q + 1])
            lo.append([math.log(2.0 * level)])
    else:
        raise ValueError(f"unknown pole goal {kind!r}")
    return g, lo


def _bound_log_rows(kind: str, w: np.ndarray, G: np.ndarray, F: np.ndarray, log_weight: np.ndarray) -> LogRows:
    """The rows ``ln |W N_X|^2 - ln |D_X|^2`` (see :meth:`LoopModel.bound_function`) as :class:`LogRows`.

    ``N_T = N_L = L = G C``, ``N_KS = N_C = F C`` (``F`` the fixed factor),
    ``N_S = 1``; ``D = 1 + L`` for ``S, T, KS``, ``1`` for ``L, C``.
    """
    zero, one = np.zeros(len(w)), np.ones(len(w))

    def term(alpha, factor):
        return GridRows(w=w, rate=zero, G=np.asarray(factor, complex), alpha=alpha)

    numerator = {"S": None, "T": G, "L": G, "KS": F, "C": F}[kind]
    terms = [] if numerator is None else [(term(zero, numerator), 1.0)]
    if kind in ("S", "T", "KS"):
        terms.append((term(one, G), -1.0))
    return LogRows(terms=tuple(terms), offset=log_weight)


def block_rows(block: PlantBlock, xs, ys, tau, freqs, *, delta: float, max_sensitivity: float | None,
               feasibility_only: bool = False, grid: list | None = None) -> tuple[list, list, list]:
    """The rows of one plant: ``(expressions, lower bounds, upper bounds)``.

    Parameters
    ----------
    block : PlantBlock
        The plant's block, as returned by :meth:`PlantBlock.active`.
    xs, ys, tau, freqs : casadi.MX
        The shared parameters, this block's pole variables, the shared delay
        and this block's tracked frequencies (crossovers, peaks, extrema).
    delta : float
        Distance of the delay rows from ``-1``.
    max_sensitivity : float or None
        Bound inside the NLP.
    feasibility_only : bool
        Only the closed-loop pole equalities (phase one).
    grid : list, optional
        When given, receives ``(k, rows)`` for every returned expression
        ``k`` whose derivatives :mod:`synth.design.grid_derivatives` computes
        in closed form: :class:`GridRows` ``|alpha + G C e^{-j rho tau}|^2``
        (delay, roll-off, sensitivity rows and guards) and :class:`LogRows`
        (the goals' grid rows ``ln |W N_X|^2 - ln |D_X|^2``).

    Returns
    -------
    tuple of lists
        Row expressions and their bounds, in the order stability, grid rows,
        guards, crossovers, peaks, extrema.
    """
    def tag(w, rate, G, alpha):
        if grid is not None:
            n = len(w)
            rates = np.broadcast_to(np.asarray(rate, float), (n,)).copy()
            grid.append((len(g) - 1, GridRows(w=np.asarray(w, float), rate=rates, G=np.asarray(G, complex),
                                              alpha=np.full(n, float(alpha)))))

    model, rows = block.model, block.rows
    g, lbg, ubg = [], [], []
    nc, npk, nex = len(block.crossovers), len(block.peaks), len(block.extrema)
    wcs, wps, wes = freqs[:nc], freqs[nc:nc + npk], freqs[nc + npk:nc + npk + nex]
    nbp = sum(len(b.peaks) for b in block.bounds)
    wbs = freqs[nc + npk + nex:nc + npk + nex + nbp]
    wxs = freqs[nc + npk + nex + nbp:]
    # nominal stability: coefficient matching, each row scaled by the start's magnitude
    ny = len(block.y0)
    ysx = ca.SX.sym("y", ny)
    mfun = ca.Function("m", [ysx], [ca.vertcat(*_poly_from_y(ysx, model.nq, model.nr)[1:])])
    m = mfun(ys)
    scale = np.maximum(1.0, np.abs(np.asarray(mfun(block.y0), float).ravel()))
    g.append((model.fphi(xs) - m) / scale)
    lbg.append(np.zeros(model.degree))
    ubg.append(np.zeros(model.degree))
    if not feasibility_only:
        for kind, level in block.pole_goals:
            pg, plo = pole_goal_rows(ys, model.nq, model.nr, kind, level)
            g += pg
            lbg += plo
            ubg += [np.full(len(lo), np.inf) for lo in plo]
    if not feasibility_only:
        wf = np.unique(np.concatenate([rows.delay_w, rows.rolloff_w, rows.sens_w]))
        if wf.size:
            Gf = block.G(wf)
            CR, CI = model.fC.map(len(wf))(xs, wf[None, :])
            LR = Gf.real[:, None] * CR.T - Gf.imag[:, None] * CI.T
            LI = Gf.real[:, None] * CI.T + Gf.imag[:, None] * CR.T
        if len(rows.delay_w):
            idx = np.searchsorted(wf, rows.delay_w)
            lr, li = LR[idx.tolist()], LI[idx.tolist()]
            ph = (rows.delay_w * rows.delay_theta) * tau
            c, s = ca.cos(ph), ca.sin(ph)
            er = 1 + lr * c + li * s
            ei = li * c - lr * s
            g.append(er * er + ei * ei)
            tag(rows.delay_w, rows.delay_w * rows.delay_theta, Gf[idx], 1.0)
            lbg.append(np.full(len(rows.delay_w), delta * delta))
            ubg.append(np.full(len(rows.delay_w), np.inf))
        if len(rows.rolloff_w):
            idx = np.searchsorted(wf, rows.rolloff_w).tolist()
            g.append(LR[idx] ** 2 + LI[idx] ** 2)
            tag(rows.rolloff_w, 0.0, Gf[idx], 0.0)
            lbg.append(np.full(len(rows.rolloff_w), -np.inf))
            ubg.append(np.full(len(rows.rolloff_w), (1 - delta) ** 2))
        if max_sensitivity is not None and len(rows.sens_w):
            idx = np.searchsorted(wf, rows.sens_w).tolist()
            g.append((1 + LR[idx]) ** 2 + LI[idx] ** 2)
            tag(rows.sens_w, 0.0, Gf[idx], 1.0)
            lbg.append(np.full(len(rows.sens_w), 1.0 / max_sensitivity ** 2))
            ubg.append(np.full(len(rows.sens_w), np.inf))
    if block.guards and not feasibility_only:
        # keep |L| on its side of 1 at the local extrema of |L| (no new crossover pair)
        gw = np.array([gd[0] for gd in block.guards])
        GL = model.fL.map(len(gw))(xs, gw[None, :])
        mag2 = (GL[0] ** 2 + GL[1] ** 2).T
        g.append(mag2)
        tag(gw, 0.0, block.G(gw), 0.0)
        lbg.append(np.array([gd[1] for gd in block.guards]))
        ubg.append(np.array([gd[2] for gd in block.guards]))
    for k, (wc, psi0) in enumerate(block.crossovers):
        # gain crossover k: ln|L(j w_k)| = 0 and psi(w_k) >= w_k tau, with psi the
        # phase mod 2 pi on the branch centred at its value at the start
        lr, li = model.fL(xs, wcs[k])
        g.append(0.5 * ca.log(lr * lr + li * li))
        lbg.append([0.0]); ubg.append([0.0])
        ur = -(lr * math.cos(psi0) + li * math.sin(psi0))
        ui = -(li * math.cos(psi0) - lr * math.sin(psi0))
        psi = psi0 + ca.atan2(ui, ur)
        g.append(psi - wcs[k] * tau)
        lbg.append([0.0]); ubg.append([np.inf])
        if block.phase_margin is not None:
            # phase margin at the nominal delay h0 (goal MinPhaseMargin)
            pm, h0 = block.phase_margin
            g.append(psi - wcs[k] * h0)
            lbg.append([pm]); ubg.append([2 * math.pi - pm])
    for k in range(npk):
        # tracked local maximum of |S| (local reduction of the semi-infinite bound):
        # frequency v_k with d|1+L|^2/dw = 0 and |1+L(j v_k)|^2 >= 1/M^2
        fs, slope = model.fS(xs, wps[k])
        g.append(fs)
        lbg.append([1.0 / max_sensitivity ** 2]); ubg.append([np.inf])
        g.append(slope)
        lbg.append([0.0]); ubg.append([0.0])
    for k, (we, lo, hi) in enumerate(block.extrema):
        # tracked local extremum of |L| (frequency u_k, d|L|^2/dw = 0) kept on its side of 1
        fm, slope = model.fM(xs, wes[k])
        g.append(fm)
        lbg.append([lo]); ubg.append([hi])
        g.append(slope)
        lbg.append([0.0]); ubg.append([0.0])
    j = 0
    for br in block.bounds:
        # closed-loop bound of a tuning goal: grid rows and tracked maxima of ln |W X|^2
        fb = model.bound_function(br.kind, br.num, br.den)
        if len(br.grid):
            # ln |W|^2 + ln |N_X|^2 - ln |D_X|^2 on C(jw) (one mapped SX function), with the plant
            # and the weight numeric, like the delay and sensitivity rows
            bw = np.asarray(br.grid, float)
            log_weight = np.log(np.abs(np.polyval(br.num, 1j * bw)) ** 2 / np.abs(np.polyval(br.den, 1j * bw)) ** 2)
            Gb, Fb = block.G(bw), model.par.fixed_response(bw)
            CR, CI = (v.T for v in model.fC.map(len(bw))(xs, bw[None, :]))
            LRb, LIb = Gb.real * CR - Gb.imag * CI, Gb.real * CI + Gb.imag * CR
            vals = log_weight
            if br.kind in ("T", "L"):
                vals = vals + ca.log(LRb ** 2 + LIb ** 2)
            elif br.kind in ("KS", "C"):
                vals = vals + ca.log((Fb.real * CR - Fb.imag * CI) ** 2 + (Fb.real * CI + Fb.imag * CR) ** 2)
            if br.kind in ("S", "T", "KS"):
                vals = vals - ca.log((1 + LRb) ** 2 + LIb ** 2)
            g.append(vals)
            if grid is not None:
                grid.append((len(g) - 1, _bound_log_rows(br.kind, bw, Gb, Fb, log_weight)))
            lbg.append(np.full(len(br.grid), -np.inf)); ubg.append(np.zeros(len(br.grid)))
        for _ in br.peaks:
            v, slope = fb(xs, wbs[j])
            g.append(v)
            lbg.append([-np.inf]); ubg.append([0.0])
            g.append(slope)
            lbg.append([0.0]); ubg.append([0.0])
            j += 1
    k = 0
    h0 = block.gain_margin_delay
    for w, side, level in block.phase_crossovers:
        # gain margin at the nominal delay h0 (goal MinGainMargin): a tracked phase crossover
        # v_k of L e^{-s h0} (-L e^{-j v_k h0} real positive) with |L| on its side of 1 by the margin
        if w > 0:
            wv = wxs[k]
            k += 1
            lr, li = model.fL(xs, wv)
            c, s = ca.cos(wv * h0), ca.sin(wv * h0)
            er, ei = lr * c + li * s, li * c - lr * s
            g.append(ca.atan2(-ei, -er))
            lbg.append([0.0]); ubg.append([0.0])
        else:
            lr, li = model.fL(xs, 0.0)
        g.append(0.5 * ca.log(lr * lr + li * li))
        lbg.append([level if side > 0 else -np.inf]); ubg.append([np.inf if side > 0 else -level])
    return g, lbg, ubg


def _grid_derivatives(z, f, g: list, grid: list, coef: CoefficientDerivatives, n: int, itau: int):
    """The nlpsol options ``jac_g`` and ``hess_lag`` with the grid rows' parts in closed form.

    The grid rows (``grid``: ``(k, rows)`` for the pieces ``g[k]``) depend
    on ``x = z[:n]`` and ``tau = z[itau]`` only; their Jacobian and their
    multiplier-weighted Hessian come from :class:`~synth.design.grid_derivatives.GridJacobian` and
    :class:`~synth.design.grid_derivatives.GridHessian` (one call each per evaluation), the other rows keep
    CasADi's automatic differentiation.  Same rows, same order, same bounds:
    only the way IPOPT's derivatives are evaluated changes.

    Returns
    -------
    (dict, tuple)
        The options and the callbacks (to be kept alive while the solver lives).
    """
    sizes = [ca.vertcat(p).shape[0] for p in g]
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    grid_pieces = [k for k, _ in grid]
    rest_pieces = sorted(set(range(len(g))) - set(grid_pieces))

    def span(ks):
        return [i for k in ks for i in range(offsets[k], offsets[k + 1])]

    rest_idx, grid_idx = span(rest_pieces), span(grid_pieces)
    jac_cb, hess_cb = grid_callbacks(coef, [r for _, r in grid])
    nz, ng = z.shape[0], int(offsets[-1])
    # (x, tau) -> z: the grid rows' derivatives scattered into the variables
    sel = ca.DM(ca.Sparsity.triplet(nz, n + 1, list(range(n)) + [itau], list(range(n + 1))), 1.0)
    xs, tau = z[:n], z[itau]
    g_rest = ca.vertcat(*[g[k] for k in rest_pieces])
    p = ca.MX.sym("p", 0)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
    lagrangian = lam_f * f + (ca.dot(lam_g[rest_idx], g_rest) if rest_idx else 0)
    h_rest = ca.hessian(lagrangian, z)[0]
    h_grid = ca.mtimes(ca.mtimes(sel, hess_cb.at(xs, tau, lam_g[grid_idx])), sel.T)
    hess = ca.Function("nlp_hess_l", [z, p, lam_f, lam_g], [ca.triu(h_rest + h_grid)])
    # the rows' values too from the callback (the MX graph of the grid rows is not evaluated again)
    v_grid, j_grid = jac_cb.at(xs, tau)
    j_grid = ca.mtimes(j_grid, sel.T)
    j_all = ca.vertcat(ca.jacobian(g_rest, z), j_grid) if rest_idx else j_grid
    v_all = ca.vertcat(g_rest, v_grid) if rest_idx else v_grid
    position = np.empty(ng, int)
    position[np.array(rest_idx + grid_idx, int)] = np.arange(ng)
    jac = ca.Function("nlp_jac_g", [z, p], [v_all[position.tolist()], j_all[position.tolist(), :]])
    return {"hess_lag": hess, "jac_g": jac}, (hess_cb, jac_cb)


def solve_gridded(
    blocks: Sequence[PlantBlock],
    x0: np.ndarray,
    tau0: float,
    *,
    delta: float,
    max_sensitivity: float | None,
    tau_bounds: tuple[float, float],
    max_iter: int = 300,
    feasibility_only: bool = False,
    x_bounds: tuple | None = None,
    crossover_box: float = 4.0,
    peak_box: float = 1.2,
    ipopt_options: dict | None = None,
    x_rows: tuple = (),
) -> NLPSolution:
    """Solve the NLP of one or several plants once with IPOPT from ``x0``, ``tau0``.

    The blocks share the controller parameters ``x`` and the delay ``tau``
    (so ``tau`` is at most every plant's certified delay); each brings its own
    pole variables, tracked frequencies and rows (:func:`block_rows`).  The
    variables are ``z = (x, y_1, ..., y_n, tau, f_1, ..., f_n)`` with ``f_i``
    the tracked frequencies of block ``i``.  With ``feasibility_only`` the
    rows are dropped and only the closed-loop pole equalities are solved
    (phase one: a stabilizing start from a random point).  ``ipopt_options``
    (CasADi names, ``"ipopt.tol"``...) override the defaults below, e.g.
    :meth:`synth.design.DesignSettings.ipopt`; ``max_iter`` overrides theirs.

    Parameters
    ----------
    blocks : sequence of PlantBlock
        One block per plant (at least one), all of the same parameterization.
    x0 : numpy.ndarray
        Starting controller parameters.
    tau0 : float
        Starting delay.
    delta : float
        Distance of the delay rows from ``-1``.
    max_sensitivity : float or None
        Bound on ``||S||_inf`` inside the NLP (every plant).
    tau_bounds : (float, float)
        Bounds of the delay variable.
    max_iter : int
        IPOPT iterations.
    feasibility_only : bool
        Phase one (pole equalities only).
    x_bounds : tuple of arrays, optional
        Trust region on ``x`` (intersected with the parameterization's bounds).
    crossover_box, peak_box : float
        Relative boxes of the tracked crossovers and of the tracked peaks/extrema.
    ipopt_options : dict, optional
        CasADi/IPOPT options.
    x_rows : tuple of (casadi.Function, float, float)
        Rows ``lo <= f(x) <= hi`` on the parameters alone (the controller-bandwidth goal).

    Returns
    -------
    NLPSolution
    """
    if not blocks:
        raise ValueError("solve_gridded needs at least one plant block")
    par = blocks[0].model.par
    t0 = time.perf_counter()
    n = par.size
    bounded = max_sensitivity is not None
    blocks = [b.active(feasibility_only=feasibility_only, bounded=bounded) for b in blocks]
    nys = [len(b.y0) for b in blocks]
    nfs = [b.frequency_count for b in blocks]
    ny = sum(nys)
    z = ca.MX.sym("z", n + ny + 1 + sum(nfs))
    xs, tau = z[:n], z[n + ny]
    g, lbg, ubg, grid = [], [], [], []
    yo, fo = n, n + ny + 1
    for b, nyb, nfb in zip(blocks, nys, nfs):
        gridb = [] if CLOSED_FORM_GRID else None
        gb, lb, ub = block_rows(b, xs, z[yo:yo + nyb], tau, z[fo:fo + nfb], delta=delta,
                                max_sensitivity=max_sensitivity, feasibility_only=feasibility_only, grid=gridb)
        grid += [(len(g) + k, rows) for k, rows in gridb or ()]
        g += gb; lbg += lb; ubg += ub
        yo, fo = yo + nyb, fo + nfb
    if not feasibility_only:
        for fx, lo, hi in x_rows:
            g.append(fx(xs)); lbg.append([lo]); ubg.append([hi])
    gg = ca.vertcat(*g)
    f = 0 * tau if feasibility_only else -tau
    ylbs, yubs = [], []
    for b, nyb in zip(blocks, nys):
        ylb = np.full(nyb, math.log(1e-4))
        yub = np.full(nyb, math.log(1e12))
        if b.y_bounds is not None:
            ylb, yub = np.maximum(ylb, b.y_bounds[0]), np.minimum(yub, b.y_bounds[1])
            # a start outside the global box (a very slow or fast closed-loop pole) keeps its own
            # value inside the bounds (else IPOPT refuses lb > ub)
            ylb, yub = np.minimum(ylb, b.y0), np.maximum(yub, b.y0)
        ylbs.append(ylb); yubs.append(yub)
    xlb, xub = (par.lb, par.ub) if x_bounds is None else (np.maximum(par.lb, x_bounds[0]), np.minimum(par.ub, x_bounds[1]))
    fb = [b.frequency_bounds(crossover_box, peak_box) for b in blocks]
    lbz = np.concatenate([xlb, *ylbs, [tau_bounds[0]], *[lo for lo, _ in fb]])
    ubz = np.concatenate([xub, *yubs, [tau_bounds[1]], *[hi for _, hi in fb]])
    opts = {
        "ipopt.print_level": PRINT_LEVEL,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iter,
        "ipopt.tol": 1e-9,
        "ipopt.acceptable_tol": 1e-6,
        "ipopt.acceptable_iter": 8,
        "ipopt.mu_strategy": "adaptive",
        "ipopt.max_cpu_time": 30.0,
        "expand": EXPAND,
    }
    if ipopt_options:
        opts.update(ipopt_options)
    opts["ipopt.max_iter"] = max_iter
    if grid and not opts.get("expand", False):
        # ``_callbacks`` stays referenced until the solve returns (CasADi does not own Python callbacks)
        derivative_functions, _callbacks = _grid_derivatives(z, f, g, grid, blocks[0].model.coefficients, n, n + ny)
        opts.update(derivative_functions)
    solver = ca.nlpsol("design", "ipopt", {"x": z, "f": f, "g": gg}, opts)
    zz0 = np.concatenate([np.clip(x0, xlb, xub),
                          *[np.clip(b.y0, lo, hi) for b, lo, hi in zip(blocks, ylbs, yubs)],
                          [min(max(tau0, tau_bounds[0]), tau_bounds[1])],
                          *[b.frequency_start() for b in blocks]])
    sol = solver(x0=zz0, lbx=lbz, ubx=ubz, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
    st = solver.stats()
    zs = np.asarray(sol["x"], float).ravel()
    ys, fs = [], []
    yo, fo = n, n + ny + 1
    for b, nyb, nfb in zip(blocks, nys, nfs):
        ys.append(zs[yo:yo + nyb])
        fs.append(zs[fo:fo + len(b.crossovers)])
        yo, fo = yo + nyb, fo + nfb
    return NLPSolution(
        x=zs[:n], ys=tuple(ys), tau=float(zs[n + ny]), block_crossovers=tuple(fs),
        success=bool(st.get("success", False)),
        return_status=str(st.get("return_status", "")), iterations=int(st.get("iter_count", 0)),
        time=time.perf_counter() - t0, constraints=int(gg.shape[0]),
    )
