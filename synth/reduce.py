"""Finite-order controllers from the exact delay-maximizing controller (paper, Section 4).

The target is the exact, infinite-dimensional controller of :mod:`synth.optimal`
with a roll-off that makes it proper (the optimal ``Qm`` does not decay, so eq.
(2) with ``Q_opt`` grows like ``s^2``) ::

    C_target(s) = C_opt(s) / (tau s + 1)^2,       tau = eps = 1e-3 by default,

which is the controller of eq. (2) for the rolled-off, suboptimal
``Q = Q_opt / (tau s + 1)^2`` (its level ``||R - e^{-hs} N Q||_inf`` is
reported).  Three ways to a rational controller of a given order ``n``:

``"fit"``
    Direct rational fit of the exact frequency response ``C_target(jw)`` on the
    band that matters, ``w in [w_lo, w_hi]`` (log grid), by vector fitting
    (Gustavsen and Semlyen's pole relocation, a Sanathanan-Koerner iteration
    in a partial-fraction basis), relative weighting ``1/|C_target|``, unstable
    poles reflected into the left half plane at every iteration (the
    controller is stable by construction).
``"balred"``
    Balanced truncation (python-control ``balred`` / Slycot ``ab09ad``; our
    own square-root method where that fails) of the high-order rational
    controller obtained by the Padé approximation inside the exact formula.
``"pade"``
    The Padé approximation inside the formula itself: ``e^{-h(sI - H)}``
    replaced by the diagonal matrix Padé approximant of degree ``k``, which
    keeps the removable singularities removable (``(sI-H)^{-1}(I - P_k)`` is
    rational with no poles at the eigenvalues of ``H``).  Its order is
    ``6k + 8`` before cancellations; for a requested order ``n`` the largest
    ``k`` whose minimal realization fits is used (none for small ``n``).

Every controller is analysed exactly (:mod:`synth.analysis`): controller
stability, delay margin, every stability interval over the delay up to a
horizon, ``||S||_inf`` at zero delay, and the fit error (max relative error
over the band).  :func:`seeds_for_design` returns the stable reduced
controllers as :class:`control.TransferFunction` for the design engine.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import Iterable, Sequence

import control
import numpy as np
import scipy.linalg as sla

from .analysis import delay_margin, peak_sensitivity, stability_intervals
from .errors import SolverError, SynthError
from .lti import coeffs_to_lists, series
from .optimal import DEFAULT_DH, OptimalQ, optimal_q
from .plants import paper_plant
from .strong import DEFAULT_EPS, DEFAULT_P1, DEFAULT_P2, strong_problem
from .strong import controller as strong_controller

__all__ = [
    "METHODS",
    "DEFAULT_METHOD",
    "DEFAULT_BAND",
    "ReducedController",
    "ReductionResult",
    "target_response",
    "vector_fit",
    "pade_controller",
    "balanced_truncation",
    "reduce_controller",
    "analyse_controller",
    "tune_gain",
    "parse_orders",
    "reduce_optimal",
    "seeds_for_design",
]

METHODS = ("fit", "balred", "pade")
DEFAULT_METHOD = "fit"
DEFAULT_BAND = (1e-2, 20.0)
DEFAULT_PADE = 3


# --------------------------------------------------------------------------- target


def target_response(opt: OptimalQ, w, tau: float | None = DEFAULT_EPS) -> np.ndarray:
    """``C_target(jw) = C_opt(jw) / (tau jw + 1)^2`` (exact, delay terms included)."""
    w = np.asarray(w, dtype=float)
    return opt.C(1j * w, tau=tau)


def band_grid(band: tuple[float, float], points: int = 400) -> np.ndarray:
    lo, hi = band
    if not (0 < lo < hi and math.isfinite(hi)):
        raise SynthError(f"the fit band needs 0 < w_lo < w_hi, got {band}")
    return np.logspace(math.log10(lo), math.log10(hi), points)


# --------------------------------------------------------------------------- vector fitting


def _vf_basis(s: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """Real partial-fraction basis: a real pole gives 1/(s-a); a pair a, conj(a) gives
    1/(s-a) + 1/(s-a*) and j/(s-a) - j/(s-a*)."""
    cols = []
    i = 0
    while i < len(poles):
        a = poles[i]
        if a.imag == 0:
            cols.append(1.0 / (s - a.real))
            i += 1
        else:
            cols.append(1.0 / (s - a) + 1.0 / (s - np.conj(a)))
            cols.append(1j / (s - a) - 1j / (s - np.conj(a)))
            i += 2
    return np.stack(cols, axis=1) if cols else np.zeros((s.size, 0), complex)


def _vf_state(poles: np.ndarray):
    """Real ``(A, b)`` with ``c (sI - A)^{-1} b`` = the basis combination with coefficients ``c``."""
    n = len(poles)
    A = np.zeros((n, n))
    b = np.zeros(n)
    i = 0
    while i < n:
        a = poles[i]
        if a.imag == 0:
            A[i, i] = a.real
            b[i] = 1.0
            i += 1
        else:
            A[i:i + 2, i:i + 2] = [[a.real, a.imag], [-a.imag, a.real]]
            b[i:i + 2] = [2.0, 0.0]
            i += 2
    return A, b


def _sort_poles(p: np.ndarray) -> np.ndarray:
    """Real poles first, then one of each conjugate pair (positive imaginary part) followed by its conjugate."""
    p = np.asarray(p, complex)
    scale = np.maximum(np.abs(p), 1e-300)
    real = np.sort(p[np.abs(p.imag) <= 1e-9 * scale].real).astype(complex)
    cplx = p[(np.abs(p.imag) > 1e-9 * scale) & (p.imag > 0)]
    out = list(real)
    for a in sorted(cplx, key=abs):
        out += [a, np.conj(a)]
    return np.array(out, complex)


def _stabilize(p: np.ndarray) -> np.ndarray:
    p = p.copy()
    p.real = -np.abs(p.real)
    p.real = np.where(p.real == 0, -1e-6 * np.maximum(np.abs(p), 1e-6), p.real)
    return p


def _initial_poles(order: int, band: tuple[float, float]) -> np.ndarray:
    lo, hi = band
    npairs = order // 2
    beta = np.logspace(math.log10(lo), math.log10(hi), max(npairs, 1))[:npairs]
    p = []
    if order % 2:
        p.append(-math.sqrt(lo * hi) + 0j)
    for b in beta:
        p += [complex(-0.01 * b, b), complex(-0.01 * b, -b)]
    return _sort_poles(np.array(p, complex))


@dataclass(frozen=True)
class VectorFit:
    """A rational fit ``d + sum r_i / (s - a_i)`` (real coefficients, stable poles)."""

    poles: np.ndarray
    coeffs: np.ndarray  # real coefficients in the real basis
    d: float
    rms_error: float
    max_rel_error: float
    iterations: int

    def ss(self) -> control.StateSpace:
        A, b = _vf_state(self.poles)
        return control.ss(A, b.reshape(-1, 1), self.coeffs.reshape(1, -1), [[self.d]])

    def residues(self) -> np.ndarray:
        """Complex residue of each pole (``r = c1 + j c2`` for a pair, conjugate for its partner)."""
        r = np.zeros(len(self.poles), complex)
        i = 0
        while i < len(self.poles):
            if self.poles[i].imag == 0:
                r[i] = self.coeffs[i]
                i += 1
            else:
                r[i] = self.coeffs[i] + 1j * self.coeffs[i + 1]
                r[i + 1] = np.conj(r[i])
                i += 2
        return r

    def tf(self) -> control.TransferFunction:
        """``d + sum r_i / (s - a_i)`` as num/den, built from the residues (no state-space conversion)."""
        n = len(self.poles)
        if n == 0:
            return control.tf([self.d], [1.0])
        den = np.poly(self.poles)
        num = self.d * den
        for i, (a, r) in enumerate(zip(self.poles, self.residues())):
            num = np.polyadd(num, r * np.poly(np.delete(self.poles, i)))
        return control.tf(np.real(num), np.real(den))


def _vector_fit_once(s: np.ndarray, target: np.ndarray, order: int, *, weight: np.ndarray | None = None,
               band: tuple[float, float] | None = None, iterations: int = 30, proper: bool = True) -> VectorFit:
    """One vector-fitting run from starting poles spread over ``band``; see :func:`vector_fit`."""
    s = np.asarray(s, complex)
    f = np.asarray(target, complex)
    if order < 0:
        raise SynthError(f"the fit order must be >= 0, got {order}")
    wgt = 1.0 / np.maximum(np.abs(f), 1e-300) if weight is None else np.asarray(weight, float)
    if order == 0:
        d = float(np.sum(wgt ** 2 * f.real) / np.sum(wgt ** 2))
        rel = np.abs(d - f) / np.maximum(np.abs(f), 1e-300)
        return VectorFit(np.zeros(0, complex), np.zeros(0), d, float(np.sqrt(np.mean((np.abs(d - f) * wgt) ** 2))),
                         float(np.max(rel)), 0)
    band = band or (float(np.min(np.abs(s))), float(np.max(np.abs(s))))
    poles = _initial_poles(order, band)
    m = len(s)

    def solve(A):
        Ar = np.vstack([A.real, A.imag])
        # column scaling for conditioning
        nrm = np.linalg.norm(Ar, axis=0)
        nrm[nrm == 0] = 1.0
        x, *_ = np.linalg.lstsq(Ar / nrm, np.concatenate([rhs.real, rhs.imag]), rcond=None)
        return x / nrm

    it = 0
    for it in range(1, iterations + 1):
        Phi = _vf_basis(s, poles)
        cols = [Phi]
        if proper:
            cols.append(np.ones((m, 1)))
        # sigma f ~ model: Phi r + d - f Phi c = f
        Amat = np.hstack(cols + [-f[:, None] * Phi]) * wgt[:, None]
        rhs = f * wgt
        # relaxed normalization avoided for simplicity: sigma = 1 + sum c_i phi_i
        x = solve(Amat)
        c = x[-order:]
        Asig, bsig = _vf_state(poles)
        new = np.linalg.eigvals(Asig - np.outer(bsig, c))
        new = _sort_poles(_stabilize(new))
        if len(new) != order:  # a conjugate pair split numerically: rebuild
            new = _sort_poles(_stabilize(np.linalg.eigvals(Asig - np.outer(bsig, c))))
        change = np.max(np.abs(np.sort_complex(new) - np.sort_complex(poles)) / np.maximum(np.abs(poles), 1e-12))
        poles = new
        if change < 1e-10:
            break
    Phi = _vf_basis(s, poles)
    cols = [Phi] + ([np.ones((m, 1))] if proper else [])
    Amat = np.hstack(cols) * wgt[:, None]
    rhs = f * wgt
    x = solve(Amat)
    coeffs = x[:order]
    d = float(x[order]) if proper else 0.0
    fit = Phi @ coeffs + d
    rel = np.abs(fit - f) / np.maximum(np.abs(f), 1e-300)
    return VectorFit(poles, coeffs, d, float(np.sqrt(np.mean((np.abs(fit - f) * wgt) ** 2))), float(np.max(rel)), it)


def vector_fit(s: np.ndarray, target: np.ndarray, order: int, *, weight: np.ndarray | None = None,
               band: tuple[float, float] | None = None, iterations: int = 30, proper: bool = True) -> VectorFit:
    """Fit a stable rational function of ``order`` to samples ``target`` at points ``s``.

    Vector fitting (Gustavsen and Semlyen 1999): Sanathanan-Koerner pole
    relocation in a partial-fraction basis, real arithmetic, unstable poles
    reflected at every step.  High orders on a smooth target can make the
    relocation degenerate; the fit is then restarted from starting poles
    spread over a wider band and the best one (smallest max relative error) is kept.

    Parameters
    ----------
    s : array of complex
        Sample points (``jw``).
    target : array of complex
        Values to fit.
    order : int
        Number of poles (>= 0).
    weight : array of float, optional
        Least-squares weights (default ``1/|target|``: relative error).
    band : (float, float), optional
        Where to seed the starting poles (default: the sample range).
    iterations : int
        Pole-relocation steps.
    proper : bool
        Include the constant term ``d`` (else strictly proper).
    """
    s = np.asarray(s, complex)
    band = band or (float(np.min(np.abs(s))), float(np.max(np.abs(s))))
    best = None
    for lo_f, hi_f in ((1.0, 1.0), (1.0, 10.0), (0.1, 100.0), (1.0, 0.3)):
        b = (band[0] * lo_f, max(band[1] * hi_f, band[0] * lo_f * 10))
        fit = _vector_fit_once(s, target, order, weight=weight, band=b, iterations=iterations, proper=proper)
        if best is None or fit.max_rel_error < best.max_rel_error:
            best = fit
        if order == 0 or best.max_rel_error < 1e-3:
            break
    return best


# --------------------------------------------------------------------------- Padé inside the formula


def _pade_poly(k: int) -> np.ndarray:
    """``P(x)`` (descending) with ``e^{-x} ~ P(-x) / P(x)``."""
    c = [math.factorial(2 * k - j) * math.factorial(k) / (math.factorial(2 * k) * math.factorial(j) *
                                                         math.factorial(k - j)) for j in range(k + 1)]
    return np.array(c[::-1])


def _companion_ss(num: np.ndarray, den: np.ndarray):
    sys = control.ss(control.tf(num, den))
    return np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C), np.asarray(sys.D)


def pade_controller(opt: OptimalQ, k: int = DEFAULT_PADE, tau: float | None = DEFAULT_EPS,
                    alpha: float = 1.0) -> control.StateSpace:
    """The controller with ``e^{-h(sI-H)}`` in ``f`` replaced by its degree-``k`` diagonal Padé approximant.

    ``X^{-1} (I - P(-hX) P(hX)^{-1}) = t_k(X)``, ``X = sI - H``, with the
    scalar strictly proper ``t_k(y) = (P(hy) - P(-hy)) / (y P(hy))``; with a
    realization ``t_k(y) = c_t (yI - A_t)^{-1} b_t`` the rational part of ``f``
    is ``(c_t kron row) (sI - (I kron H + A_t kron I))^{-1} (b_t kron v)``, of
    order ``2 n k``.  The tail ``c e^{-hs}/(s+z)`` (zero for the paper's
    weight) uses the scalar approximant.  ``Qm = [(s+alpha) q] [(s+alpha) f]^{-1}``
    and the controller of eq. (2) with the roll-off ``1/(tau s + 1)^2``.
    Returned as a minimal state-space model.
    """
    if k < 1 or k % 2 == 0:
        raise SynthError(f"Padé degree must be odd and >= 1, got {k}: an even-degree approximant of e^{{-x}} "
                         "tends to +1 at infinity, which cancels the 1/s decay of f and makes Qm improper")
    bd = opt.boundary
    P = opt.problem
    h = opt.h
    n = bd.n
    Pk = _pade_poly(k)
    Pm = Pk * np.array([(-1.0) ** (k - j) for j in range(k + 1)])  # P(-x)
    # t(y) in x = h y:  (P(x) - P(-x)) / (x P(x)) * h ; the numerator is odd, divide by x exactly
    diff = np.polysub(Pk, Pm)
    tnum, rem = np.polydiv(diff, [1.0, 0.0])
    # scale to y: x = h y -> polynomials in y
    sc = lambda p: p * h ** np.arange(len(p) - 1, -1, -1)  # noqa: E731
    tn_y = sc(tnum) * h  # t(y) = h * tnum(hy)/P(hy)
    td_y = sc(Pk)
    At, Bt, Ct, Dt = _companion_ss(tn_y, td_y)
    m2 = 2 * n
    row = np.hstack([bd.D * bd.C.ravel(), opt.gamma * bd.B.ravel()]) / bd.g2
    v = np.concatenate([np.zeros(n), bd.p0])
    Af = np.kron(np.eye(k), bd.H) + np.kron(At, np.eye(m2))
    Bf = np.kron(Bt, v.reshape(-1, 1))
    Cf = np.kron(Ct, row.reshape(1, -1))
    fsys = control.ss(Af, Bf, Cf, np.kron(Dt, np.zeros((1, 1))))
    if opt.tail != 0.0:
        ptf = control.tf(sc(Pm), sc(Pk))
        fsys = fsys + control.ss(opt.tail * ptf * control.tf([1.0], [1.0, P.z]))
    A, B, C, D = (np.asarray(x) for x in (fsys.A, fsys.B, fsys.C, fsys.D))
    Dn = float((C @ B)[0, 0] + D[0, 0])
    Cn = C @ (A + alpha * np.eye(A.shape[0])) + alpha * D * 0
    if abs(Dn) < 1e-14:
        raise SolverError("Padé f has a vanishing high-frequency gain; cannot invert")
    inv = control.ss(A - B @ Cn / Dn, B / Dn, -Cn / Dn, [[1.0 / Dn]])
    qs = control.tf(np.polymul([1.0, alpha], opt.q_num), opt.q_den)
    plus = np.polymul([1.0, P.p1], [1.0, P.p2])
    K = control.tf(np.polymul(np.polymul(plus, plus), P.weight.den),
                   P.ko * np.polymul(np.polymul([1.0, 2 * P.z, P.z * P.z], P.weight.num),
                                     np.polymul([tau or 0.0, 1.0], [tau or 0.0, 1.0])))
    if tau is None:
        raise SynthError("the Padé controller needs a roll-off tau (C_opt is improper)")
    sys = control.series(inv, control.ss(qs), control.ss(K))
    return _minimal(sys)


def _minimal(sys: control.StateSpace, tol: float = 1e-10) -> control.StateSpace:
    """Minimal realization by a balanced truncation of the states with Hankel singular value ~ 0.

    For a possibly unstable model, falls back to python-control's ``minreal``.
    """
    poles = np.linalg.eigvals(np.asarray(sys.A))
    if np.max(poles.real) < 0:
        return balanced_truncation(sys, None, rtol=tol)
    return control.minreal(sys, tol=tol, verbose=False)


# --------------------------------------------------------------------------- balanced truncation


def _sqrt_bt(A, B, C, D, order: int | None, rtol: float = 1e-12):
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    Q = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    wp, Vp = np.linalg.eigh(0.5 * (P + P.T))
    wq, Vq = np.linalg.eigh(0.5 * (Q + Q.T))
    Lp = Vp * np.sqrt(np.clip(wp, 0, None))
    Lq = Vq * np.sqrt(np.clip(wq, 0, None))
    U, s, Vt = np.linalg.svd(Lq.T @ Lp)
    keep = int(np.sum(s > rtol * s[0])) if order is None else min(order, int(np.sum(s > 1e-15 * s[0])))
    U, sk, Vt = U[:, :keep], s[:keep], Vt[:keep]
    si = 1.0 / np.sqrt(sk)
    T = Lp @ Vt.T * si
    Ti = (si[:, None] * U.T) @ Lq.T
    return Ti @ A @ T, Ti @ B, C @ T, D, s


def balanced_truncation(sys: control.StateSpace, order: int | None, *, rtol: float = 1e-12,
                        prefer_slycot: bool = True) -> control.StateSpace:
    """Balanced truncation of a stable SISO model to ``order`` states (``None``: minimal).

    Uses python-control's ``balred`` (Slycot ``ab09ad``) when available and
    successful, else the square-root method on eigen-factored Gramians (robust
    to semidefinite Gramians).
    """
    A, B, C, D = (np.asarray(x, float) for x in (sys.A, sys.B, sys.C, sys.D))
    if A.shape[0] == 0:
        return sys
    if prefer_slycot and order is not None and order < A.shape[0]:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                red = control.balred(sys, order, method="truncate")
            ev = np.linalg.eigvals(np.asarray(red.A))
            if red.nstates == order and np.all(np.isfinite(np.asarray(red.A))) and np.max(ev.real) < 0:
                return red
        except Exception:  # noqa: BLE001 - slycot errors come in several types; fall back below
            pass
    Ar, Br, Cr, Dr, _ = _sqrt_bt(A, B, C, D, order, rtol)
    return control.ss(Ar, Br, Cr, Dr)


# --------------------------------------------------------------------------- analysis


@dataclass(frozen=True)
class ReducedController:
    """A finite-order controller and its exact analysis on the paper's plant.

    Attributes
    ----------
    order : int
        Controller order (denominator degree).
    method : str
        ``"fit"``, ``"balred"`` or ``"pade"``.
    controller : control.TransferFunction
        For the plant with the gain ``ko`` of the problem.
    ko : float
        Plant gain the controller is for.
    stable : bool
        Controller poles all in the open left half plane.
    stable_at_zero : bool
        Closed loop stable without delay.
    delay_margin : float
        Exact (s); 0 when unstable at zero delay.
    intervals : tuple of (float, float)
        Every delay interval of closed-loop stability in ``[0, horizon]``.
    horizon : float
        Largest delay analysed (s).
    peak_sensitivity : float
        ``||S||_inf`` at zero delay (inf when the closed loop is unstable).
    fit_error : float
        Max relative error ``|C - C_target| / |C_target|`` over the band.
    stable_at_design_delay : bool
        Closed loop stable at the design delay ``h``.
    status : str
        ``"ok"`` or a short reason (e.g. ``"unavailable"`` for a Padé order that does not exist).
    """

    order: int
    method: str
    controller: control.TransferFunction | None
    ko: float
    stable: bool
    stable_at_zero: bool
    delay_margin: float
    intervals: tuple[tuple[float, float], ...]
    horizon: float
    peak_sensitivity: float
    fit_error: float
    stable_at_design_delay: bool
    status: str = "ok"
    details: dict = field(default_factory=dict)
    gain: float = 1.0
    tuned: "ReducedController | None" = None

    def to_dict(self) -> dict:
        out = {"order": self.order, "method": self.method, "status": self.status, "ko": self.ko, "gain": self.gain}
        if self.controller is not None:
            out.update(coeffs_to_lists(self.controller))
        out.update({
            "stable": self.stable, "stable_at_zero": self.stable_at_zero, "delay_margin": self.delay_margin,
            "intervals": [list(iv) for iv in self.intervals], "horizon": self.horizon,
            "peak_sensitivity": self.peak_sensitivity, "fit_error": self.fit_error,
            "stable_at_design_delay": self.stable_at_design_delay, "details": dict(self.details),
        })
        if self.tuned is not None:
            out["tuned"] = self.tuned.to_dict()
        return out


def analyse_controller(Cr: control.TransferFunction, opt: OptimalQ, *, order: int, method: str,
                       band: tuple[float, float] = DEFAULT_BAND, tau: float | None = DEFAULT_EPS,
                       horizon: float | None = None, details: dict | None = None) -> ReducedController:
    """Exact analysis of a controller on the problem's plant (see :class:`ReducedController`)."""
    P = opt.problem
    plant = paper_plant(P.z, P.p1, P.p2, P.ko)
    Cr = control.tf(Cr) if not isinstance(Cr, control.TransferFunction) else Cr
    horizon = float(horizon if horizon is not None else 1.5 * opt.h_max)
    poles = np.roots(np.asarray(Cr.den[0][0], float))
    stable = bool(poles.size == 0 or np.max(poles.real) < 0)
    w = band_grid(band, 400)
    fit_err = float(np.max(np.abs(Cr(1j * w) - target_response(opt, w, tau)) / np.abs(target_response(opt, w, tau))))
    L = series(plant, Cr)
    try:
        dm = delay_margin(L)
        ivs = stability_intervals(L, horizon)
        ps = peak_sensitivity(L).peak if dm.stable_at_zero else math.inf
        intervals = tuple((iv.lower, iv.upper) for iv in ivs.intervals)
        at_h = ivs.is_stable(opt.h) if opt.h <= horizon else False
        status = "ok"
        margin, s0 = dm.margin, dm.stable_at_zero
    except (SynthError, ValueError, np.linalg.LinAlgError) as exc:  # e.g. |L(inf)| >= 1, improper, degenerate
        margin, s0, ps, intervals, at_h, status = 0.0, False, math.inf, (), False, f"analysis failed: {exc}"
    return ReducedController(order, method, Cr, P.ko, stable, s0, float(margin), intervals, horizon,
                             float(ps), fit_err, bool(at_h), status, dict(details or {}))


def tune_gain(Cr: control.TransferFunction, opt: OptimalQ, gains=(0.7, 1.8), points: int = 45,
              s_max: float = 100.0) -> tuple[float, float]:
    """The scalar ``k`` in ``gains`` maximizing the exact delay margin of ``k Cr`` with ``||S||_inf <= s_max``.

    A grid over ``gains`` and a bounded scalar refinement around the best
    point.  Without the sensitivity bound the maximum sits where the loop at
    zero delay is marginally stable (``||S||`` in the millions).

    Returns
    -------
    (float, float)
        ``(k, delay margin)``; ``(1.0, margin of Cr)`` if no admissible gain does better.
    """
    import scipy.optimize as sopt

    P = opt.problem
    plant = paper_plant(P.z, P.p1, P.p2, P.ko)

    def score(k):
        try:
            L = series(plant, k * Cr)
            m = delay_margin(L).margin
            if m <= 0:
                return 0.0
            return m if peak_sensitivity(L).peak <= s_max else 0.0
        except SynthError:
            return 0.0

    ks = np.linspace(gains[0], gains[1], points)
    vals = np.array([score(k) for k in ks])
    i = int(np.argmax(vals))
    best_k, best = float(ks[i]), float(vals[i])
    if best > 0:
        lo, hi = ks[max(i - 1, 0)], ks[min(i + 1, len(ks) - 1)]
        r = sopt.minimize_scalar(lambda k: -score(k), bounds=(lo, hi), method="bounded", options={"xatol": 1e-5})
        if -r.fun > best:
            best_k, best = float(r.x), float(-r.fun)
    base = score(1.0)
    return (best_k, best) if best > base else (1.0, base)


def _to_tf(sys) -> control.TransferFunction:
    tf = control.tf(sys)
    num = np.asarray(tf.num[0][0], float)
    den = np.asarray(tf.den[0][0], float)
    return control.tf(num / den[0], den / den[0])


def reduce_controller(opt: OptimalQ, order: int, method: str = DEFAULT_METHOD, *,
                      band: tuple[float, float] = DEFAULT_BAND, tau: float | None = DEFAULT_EPS,
                      pade: int = DEFAULT_PADE, points: int = 400, structure: str = "eq2",
                      _cache: dict | None = None):
    """A rational controller of ``order`` approximating ``C_target`` (``None`` if the method cannot).

    Returns
    -------
    (control.TransferFunction or None, dict)
        The controller and method details.
    """
    if method not in METHODS:
        raise SynthError(f"unknown reduction method {method!r}; choose one of {', '.join(METHODS)}")
    order = int(order)
    if order < 1:
        raise SynthError(f"controller orders must be >= 1, got {order}")
    cache = _cache if _cache is not None else {}
    if method == "fit":
        w = band_grid(band, points)
        Pb = opt.problem
        if structure == "eq2" and order >= 2:
            # fit Co = C ko (s+z)(eps s+1) / ((s+p1)(s+p2)) and rebuild C from eq. (2): order(C) = order(Co) + 2
            s = 1j * w
            co = target_response(opt, w, tau) * Pb.ko * (s + Pb.z) * (Pb.eps * s + 1) / ((s + Pb.p1) * (s + Pb.p2))
            fit = vector_fit(s, co, order - 2, band=band)
            Cr = strong_controller(fit.tf(), Pb.z, Pb.p1, Pb.p2, Pb.ko, Pb.eps)
            return _to_tf(Cr), {"iterations": fit.iterations, "band": list(band), "structure": "eq2"}
        fit = vector_fit(1j * w, target_response(opt, w, tau), order, band=band)
        return _to_tf(fit.tf()), {"iterations": fit.iterations, "band": list(band), "structure": "full"}
    if method == "balred":
        key = ("pade", pade)
        if key not in cache:
            cache[key] = pade_controller(opt, pade, tau)
        full = cache[key]
        if order >= full.nstates:
            return _to_tf(full), {"pade": pade, "full_order": full.nstates}
        return _to_tf(balanced_truncation(full, order)), {"pade": pade, "full_order": full.nstates}
    # pade alone: the largest k whose minimal realization has <= order states
    best = None
    for k in range(1, 14, 2):
        key = ("pade", k)
        if key not in cache:
            cache[key] = pade_controller(opt, k, tau)
        if cache[key].nstates <= order:
            best = (k, cache[key])
        else:
            break
    if best is None:
        return None, {"reason": f"the Padé-1 controller already has {cache[('pade', 1)].nstates} states"}
    return _to_tf(best[1]), {"pade": best[0], "full_order": best[1].nstates}


@dataclass(frozen=True)
class ReductionResult:
    """Reduced controllers of several orders for one problem.

    Attributes
    ----------
    optimal : OptimalQ
        The exact optimal Q / controller.
    method : str
    tau : float
        Roll-off time constant of the target.
    band : (float, float)
        Fit band (rad/s).
    rolled_off_level : float
        ``||R - e^{-hs} N Q_opt/(tau s + 1)^2||_inf`` of the rolled-off target.
    entries : tuple of ReducedController
    """

    optimal: OptimalQ
    method: str
    tau: float
    band: tuple[float, float]
    rolled_off_level: float
    entries: tuple[ReducedController, ...]
    status: str = "ok"

    def best(self, max_order: int | None = None) -> ReducedController | None:
        """The stable controller with the largest delay margin (up to ``max_order``)."""
        pool = [e for e in self.entries] + [e.tuned for e in self.entries if e.tuned is not None]
        c = [e for e in pool if e.stable and e.status == "ok" and (max_order is None or e.order <= max_order)]
        return max(c, key=lambda e: e.delay_margin) if c else None

    def to_dict(self) -> dict:
        return {
            "status": self.status, "method": self.method, "tau": self.tau, "band": list(self.band),
            "optimal": self.optimal.to_dict(), "rolled_off_level": self.rolled_off_level,
            "entries": [e.to_dict() for e in self.entries],
        }


def parse_orders(orders: Iterable[int] | str) -> list[int]:
    """``"1:13"`` (inclusive), ``"3,5,13"`` or an iterable of ints."""
    if isinstance(orders, str):
        text = orders.strip()
        try:
            if ":" in text:
                a, b = text.split(":")
                out = list(range(int(a), int(b) + 1))
            else:
                out = [int(t) for t in text.replace(",", " ").split()]
        except ValueError:
            raise SynthError(f"orders must look like 1:13 or 3,5,13, got {orders!r}") from None
    else:
        out = [int(o) for o in orders]
    if not out or min(out) < 1:
        raise SynthError(f"orders must be positive integers, got {orders!r}")
    return out


def reduce_optimal(z: float = 1.281, orders: Iterable[int] | str = range(1, 14), method: str = DEFAULT_METHOD, *,
                   p1: float = DEFAULT_P1, p2: float = DEFAULT_P2, ko: float = 1.0, eps: float = DEFAULT_EPS,
                   h: float | None = None, dh: float = DEFAULT_DH, level: float = 1.0,
                   tau: float = DEFAULT_EPS, band: tuple[float, float] = DEFAULT_BAND, pade: int = DEFAULT_PADE,
                   horizon: float | None = None, structure: str = "eq2", tune: bool = True,
                   s_max: float = 100.0, progress=None,
                   opt: OptimalQ | None = None) -> ReductionResult:
    """Reduced controllers of every requested order, each analysed exactly.

    Parameters
    ----------
    z, p1, p2, ko, eps : float
        The paper's plant and construction.
    orders : iterable of int or str
        Controller orders (``"1:13"`` inclusive).
    method : {"fit", "balred", "pade"}
        See the module docstring; ``"fit"`` is the default (most accurate, see
        ``benchmarks/bench_reduce.py``).
    h, dh, level
        Design delay (default ``h_max(level) - dh``).
    tau : float
        Roll-off of the target ``C_opt / (tau s + 1)^2``.
    band : (float, float)
        Band of the fit and of the reported fit error (rad/s).
    pade : int
        Padé degree of the model that ``"balred"`` truncates.
    horizon : float, optional
        Largest delay for the stability intervals (default ``1.5 h_max``).
    progress : callable, optional
        ``progress(message)`` per order.

    Returns
    -------
    ReductionResult
    """
    ords = parse_orders(orders)
    if opt is None:
        opt = optimal_q(strong_problem(z, p1, p2, ko=ko, eps=eps), h, level=level, dh=dh)
    cache: dict = {}
    entries = []
    for n in ords:
        if progress:
            progress(f"order {n} ({method})")
        Cr, det = reduce_controller(opt, n, method, band=band, tau=tau, pade=pade, structure=structure,
                                    _cache=cache)
        if Cr is None:
            entries.append(ReducedController(n, method, None, opt.problem.ko, False, False, 0.0, (), 0.0,
                                             math.inf, math.inf, False, "unavailable", det))
            continue
        actual = len(np.asarray(Cr.den[0][0])) - 1
        det = dict(det, requested_order=n)
        raw = analyse_controller(Cr, opt, order=actual, method=method, band=band, tau=tau, horizon=horizon,
                                 details=det)
        if tune:
            k, _ = tune_gain(Cr, opt, s_max=s_max)
            tuned = analyse_controller(k * Cr, opt, order=actual, method=method + "+gain", band=band, tau=tau,
                                       horizon=horizon, details=dict(det, gain=k))
            raw = replace(raw, tuned=replace(tuned, gain=k))
        entries.append(raw)
    return ReductionResult(opt, method, float(tau), tuple(band), opt.rolled_off_level(tau), tuple(entries))


def seeds_for_design(z: float = 1.281, orders: Iterable[int] = (1, 2, 3, 4, 5), *, p1: float = DEFAULT_P1,
                     p2: float = DEFAULT_P2, ko: float = 1.0, method: str = DEFAULT_METHOD,
                     stable_only: bool = True, **options) -> list[control.TransferFunction]:
    """Reduced optimal controllers as multistart seeds for the design engine.

    Parameters
    ----------
    z, p1, p2, ko : float
        The paper's plant (the controllers are for this ``ko``).
    orders : iterable of int
        Controller orders wanted; each seed has exactly its order or lower
        (a fit may return fewer states only if the method cannot give more).
    method : str
        Reduction method (default ``"fit"``).
    stable_only : bool
        Keep only controllers that are stable and stabilize the loop at zero
        delay (a seed with delay margin > 0).  For each order the gain-tuned
        controller (:func:`tune_gain`, ``||S|| <= s_max``) is returned when its
        delay margin beats the raw reduction's.
    **options
        Passed to :func:`reduce_optimal` (``h``, ``tau``, ``band``, ...).

    Returns
    -------
    list of control.TransferFunction
        In the order of ``orders`` (skipped ones left out).

    Examples
    --------
    >>> seeds = seeds_for_design(1.281, orders=[3])      # doctest: +SKIP
    >>> seeds[0].den[0][0].size - 1
    3
    """
    res = reduce_optimal(z, list(orders), method, p1=p1, p2=p2, ko=ko, **options)
    out = []
    for e in res.entries:
        if e.controller is None:
            continue
        # the gain-tuned controller when it has the larger delay margin (the raw reductions of the
        # optimal controller are typically unstable at small delays)
        pick = e.tuned if (e.tuned is not None and e.tuned.delay_margin > e.delay_margin) else e
        if stable_only and not (pick.stable and pick.stable_at_zero and pick.delay_margin > 0):
            continue
        out.append(pick.controller)
    return out
