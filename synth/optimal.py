"""The delay-maximizing optimal Q and controller (paper, Section 3; docs/theory/optimal_controller.md).

For the paper's construction (:mod:`synth.strong`) and a delay ``h`` below
``h_max``, the one-block problem ``inf_Q ||R - e^{-hs} N Q||_inf = gamma_h``
has an optimal ``Q`` built from the same eigen-data as ``gamma_h``
(:func:`synth.hinf.boundary_data`): with the kernel vector ``p0`` of
``M(gamma_h, h)``, ``xh = Phi12 p0`` and the scalars ``c, c'`` of docs/theory/optimal_controller.md, ::

    f(s) = [D C, gamma B^T] (sI - H)^{-1} (I - e^{-sh} Phi) [0; p0] / g2 + c e^{-hs}/(s+z)
    q(s) = [ (s+z) C (sI - A)^{-1} xh + R(s) c - c' ] / (s - z)
    Qm   = q / f          (optimal for the inner factor m = e^{-hs} b,  b = (s-z)/(s+z))

``f`` is entire apart from the pole at ``-z``: in the eigenbasis ``H = V Lam V^-1``
it is ``sum_i w_i h phi1(h (s - lam_i))`` with ``phi1(x) = (1 - e^{-x}) / x``,
evaluated here with ``expm1`` so that the removable singularities at the
eigenvalues of ``H`` (some on the imaginary axis) cost nothing.

With ``N = b No``, ``No = (s+z)/((s+p1)(s+p2)(eps s+1))``, the paper's ``Q`` is
``Qm / No`` and eq. (2) gives (``eps`` cancels) ::

    C_opt(s) = (s+p1)^2 (s+p2)^2 Qm(s) / (ko (s+z)^2 Wo(s)),
    P C_opt  = b Qm / (D Wo),      1 + P C_opt e^{-hs} = (1 - E) / (D Wo),
    E        = R - e^{-hs} b Qm,   |E(jw)| = gamma_h  for every w  (all-pass error).

``Qm`` does not roll off (``|Qm(j inf)| = gamma_h`` because ``R(inf) = 0``), so
``C_opt`` grows like ``s^2``: a proper controller needs a rolled-off,
suboptimal ``Q``; :meth:`OptimalQ.rolled_off_level` measures the level
``||R - e^{-hs} b Qm F||_inf`` reached with ``F = 1/(tau s + 1)^2``.

Validation: :meth:`OptimalQ.allpass_residual` (``max | |E(jw)| - gamma |`` on a
grid) and :meth:`OptimalQ.rhp_zeros_of_f` (argument principle on the imaginary
axis: ``f`` has no right-half-plane zeros, so ``Qm`` has no RHP poles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from .core.display import Display
from . import hinf
from .checks import nonnegative
from .errors import InvalidSystemError, SolverError, SynthError
from .strong import StrongProblem, strong_problem

__all__ = ["OptimalQ", "optimal_q", "rhp_zero_count", "DEFAULT_DH"]

DEFAULT_DH = 1e-3


def rhp_zero_count(g, limit: complex, w_max: float = 1e6, max_step: float = 0.2) -> int:
    """Zeros in the open right half plane of a function ``g`` analytic there, real-symmetric.

    ``g`` must tend to the nonzero constant ``limit`` uniformly as ``|s| -> inf``
    in the closed right half plane; then the count is ``-Delta arg g(jw) / pi``
    for ``w`` from 0 to infinity.  The grid (``[0] + logspace(-4, log10 w_max)``)
    is bisected until every phase step is below ``max_step`` rad.

    Parameters
    ----------
    g : callable
        Vectorised function of complex ``s`` (array in, array out), analytic in the closed right
        half plane and real-symmetric (``g(conj s) = conj g(s)``).
    limit : complex
        The nonzero constant ``g(s)`` tends to as ``|s| -> inf`` in the closed right half plane.
    w_max : float
        Largest frequency (rad/s) of the initial grid; the phase from there to infinity is taken
        from ``limit``.
    max_step : float
        Largest phase step (rad) allowed between neighbouring grid points before bisecting.

    Raises
    ------
    SolverError
        If the phase cannot be resolved (a zero on or extremely near the axis).
    """
    w = np.concatenate([[0.0], np.logspace(-4, math.log10(w_max), 4000)])
    vals = g(1j * w)
    for _ in range(40):
        if np.min(np.abs(vals)) == 0.0:
            raise SolverError("the function vanishes on the imaginary axis")
        d = np.abs(np.angle(vals[1:] / vals[:-1]))
        bad = np.nonzero(d > max_step)[0]
        if bad.size == 0:
            break
        mids = 0.5 * (w[bad] + w[bad + 1])
        order = np.argsort(np.concatenate([w, mids]))
        w = np.concatenate([w, mids])[order]
        vals = np.concatenate([vals, g(1j * mids)])[order]
    else:
        raise SolverError("argument principle: phase not resolved (a zero near the imaginary axis?)")
    total = float(np.sum(np.angle(vals[1:] / vals[:-1])))
    total += float(np.angle(limit / vals[-1]))  # the rest of the way to the limit at infinity
    return int(round(-total / math.pi))


def _phi1(x: np.ndarray) -> np.ndarray:
    """``(1 - e^{-x}) / x``, entire, accurate near ``x = 0``."""
    x = np.asarray(x, dtype=complex)
    out = np.empty_like(x)
    small = np.abs(x) < 1e-8
    xs = x[~small]
    out[~small] = -np.expm1(-xs) / xs
    out[small] = 1.0 - 0.5 * x[small]
    return out


@dataclass(frozen=True, eq=False)
class OptimalQ(Display):
    """The optimal ``Q`` of the one-block problem at delay ``h`` and its controller.

    Evaluate with the methods (all take complex points ``s``, arrays welcome);
    nothing here is approximated: the ``e^{-hs}`` terms are kept exactly.

    Attributes
    ----------
    problem : synth.strong.StrongProblem
        The paper's construction (plant, weight, ``R``).
    h : float
        Design delay (s), ``h_max(level) - dh`` by default.
    dh : float
        ``h_max - h`` (s) when ``h`` was defaulted, else ``nan`` if ``h`` was given.
    h_max : float
        ``h_max(level)`` (exact).
    level : float
        Threshold of ``h_max`` (1: the small-gain bound).
    gamma : float
        ``gamma_h`` at the design delay: ``|R - e^{-hs} N Q_opt| = gamma`` on the axis.
    boundary : synth.hinf.BoundaryData
        The eigen-data the formula is built from.
    modes : numpy.ndarray
        Eigenvalues ``lam_i`` of the Hamiltonian ``H(gamma)``.
    mode_weights : numpy.ndarray
        ``w_i`` with ``f(s) = sum_i w_i h phi1(h (s - lam_i)) + tail``.
    q_num, q_den : numpy.ndarray
        ``q = q_num / q_den`` (rational, the removable factor ``s - z`` divided out).
    tail : float
        ``c`` of the tail ``c e^{-hs}/(s+z)`` of ``f`` (0 for the paper's weight).
    division_remainder : float
        Relative remainder of the exact division by ``s - z`` that gives ``q``
        (at most 1e-8, else :func:`optimal_q` raises): how removable the factor was.
    """

    _headline = (("h", "s"), ("h_max", "s"), "level", "gamma")

    problem: StrongProblem
    h: float
    dh: float
    h_max: float
    level: float
    gamma: float
    boundary: hinf.BoundaryData = field(repr=False)
    modes: np.ndarray = field(repr=False)
    mode_weights: np.ndarray = field(repr=False)
    q_num: np.ndarray = field(repr=False)
    q_den: np.ndarray = field(repr=False)
    tail: float = 0.0
    division_remainder: float = 0.0

    # ------------------------------------------------------------------ the pieces
    @property
    def z(self) -> float:
        return self.problem.z

    def f(self, s) -> np.ndarray:
        """The denominator function ``f(s)`` of ``Qm = q / f`` (entire but for ``-z``).

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane (rad/s) at which to evaluate; any shape.
        """
        s = np.asarray(s, dtype=complex)
        h = self.h
        out = np.zeros(s.shape, dtype=complex)
        for lam, wt in zip(self.modes, self.mode_weights):
            out += wt * h * _phi1(h * (s - lam))
        if self.tail != 0.0:
            out += self.tail * np.exp(-h * s) / (s + self.z)
        return out

    def q(self, s) -> np.ndarray:
        """The rational numerator ``q(s)``.

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane (rad/s) at which to evaluate; any shape.
        """
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.q_num, s) / np.polyval(self.q_den, s)

    def q_inner(self, s) -> np.ndarray:
        """``Qm = q / f``: optimal ``Q`` for the inner factor ``m = e^{-hs} b``.

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane (rad/s) at which to evaluate; any shape.
        """
        return self.q(s) / self.f(s)

    def outer(self, s) -> np.ndarray:
        """``No = N / b = (s+z) / ((s+p1)(s+p2)(eps s+1))``.

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane (rad/s) at which to evaluate; any shape.
        """
        P = self.problem
        s = np.asarray(s, dtype=complex)
        return (s + P.z) / ((s + P.p1) * (s + P.p2) * (P.eps * s + 1.0))

    def Q(self, s) -> np.ndarray:
        """The paper's ``Q_opt = Qm / No`` (for ``N`` with the ``eps`` roll-off).

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane (rad/s) at which to evaluate; any shape.
        """
        return self.q_inner(s) / self.outer(s)

    def Co(self, s) -> np.ndarray:
        """``Co = Q_opt / Wo``.

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane (rad/s) at which to evaluate; any shape.
        """
        return self.Q(s) / self.problem.weight(s)

    def C(self, s, tau: float | None = None) -> np.ndarray:
        """Controller of eq. (2), ``(s+p1)^2 (s+p2)^2 Qm / (ko (s+z)^2 Wo)``.

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane (rad/s) at which to evaluate; any shape.
        tau : float, optional
            If given, the rolled-off controller ``C_opt / (tau s + 1)^2`` (proper).
        """
        P = self.problem
        s = np.asarray(s, dtype=complex)
        c = ((s + P.p1) * (s + P.p2)) ** 2 * self.q_inner(s) / (P.ko * (s + P.z) ** 2 * P.weight(s))
        if tau is not None:
            c = c / (tau * s + 1.0) ** 2
        return c

    def plant(self, s) -> np.ndarray:
        """The plant of eq. (1) at ``s``.

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane (rad/s) at which to evaluate; any shape.
        """
        P = self.problem
        s = np.asarray(s, dtype=complex)
        return P.ko * (s - P.z) * (s + P.z) / ((s - P.p1) * (s - P.p2) * (s + P.p1) * (s + P.p2))

    def loop(self, s, tau: float | None = None) -> np.ndarray:
        """``P C`` (without the delay).

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane (rad/s) at which to evaluate; any shape.
        tau : float, optional
            Roll-off time constant (s): if given, the controller is ``C_opt / (tau s + 1)^2``.
        """
        return self.plant(s) * self.C(s, tau)

    def error(self, s, tau: float | None = None, delay: float | None = None) -> np.ndarray:
        """``E = R - e^{-hs} N Q`` (``= R - e^{-hs} b Qm``; with ``tau``: the rolled-off Q).

        ``delay`` evaluates the error with another loop delay than the design
        delay ``h`` (the controller stays the one designed for ``h``).

        Parameters
        ----------
        s : complex or array_like of complex
            Points of the complex plane (rad/s) at which to evaluate; any shape.
        tau : float, optional
            Roll-off time constant (s): if given, ``Qm`` is replaced by ``Qm / (tau s + 1)^2``.
        delay : float, optional
            Loop delay (s) in ``e^{-hs}``; the design delay ``h`` when omitted.
        """
        ob = self.problem.one_block
        s = np.asarray(s, dtype=complex)
        qm = self.q_inner(s)
        if tau is not None:
            qm = qm / (tau * s + 1.0) ** 2
        hd = self.h if delay is None else float(delay)
        return ob.R(s) - np.exp(-hd * s) * ob.blaschke(s) * qm

    def closed_loop_unstable_count(self, delay: float, tau: float = 1e-3) -> int:
        """Closed-loop poles in the right half plane of the plant with the rolled-off optimal controller.

        With the coprime factors, ``1 + Po Co e^{-h's} = (1 - E_{h'}(s)) / (Wo D)``
        where ``E_{h'} = R - e^{-h's} N Q`` and ``Wo``, ``D`` have no zeros in
        the right half plane other than ``D``'s zeros at the plant's poles, which
        cancel.  So the unstable closed-loop poles at delay ``h'`` are the right-half-
        plane zeros of ``1 - E_{h'}``, counted exactly by the argument principle
        (:func:`rhp_zero_count`; ``1 - E -> 1 - R(inf)`` uniformly there because
        the roll-off makes ``Q`` strictly proper).

        Parameters
        ----------
        delay : float
            Loop delay ``h' >= 0`` (s).
        tau : float
            Roll-off of the controller, ``C_opt / (tau s + 1)^2`` (the target of the reductions).
        """
        hd = nonnegative(delay, "delay")
        limit = complex(1.0 - self.problem.one_block.R(np.array([1e12j]))[0])
        return rhp_zero_count(lambda s: 1.0 - self.error(s, tau=tau, delay=hd), limit)

    # ------------------------------------------------------------------ validation
    def default_grid(self, points: int = 4000) -> np.ndarray:
        """Frequencies (rad/s) spanning the dynamics: 1e-4 .. 1e5 plus the Hamiltonian's modes.

        Parameters
        ----------
        points : int
            Number of log-spaced frequencies between 1e-4 and 1e5 rad/s.
        """
        extra = np.abs(self.modes.imag[self.modes.imag > 0])
        return np.unique(np.concatenate([np.logspace(-4, 5, points), extra]))

    def allpass_residual(self, w=None) -> float:
        """``max_w | |E(jw)| - gamma |`` on a grid (the defining property of the optimum).

        Parameters
        ----------
        w : array_like of float, optional
            Frequencies (rad/s) to check; :meth:`default_grid` when omitted.
        """
        w = self.default_grid() if w is None else np.asarray(w, dtype=float)
        return float(np.max(np.abs(np.abs(self.error(1j * w)) - self.gamma)))

    def rhp_zeros_of_f(self, w_max: float = 1e6, max_step: float = 0.2) -> int:
        """Zeros of ``f`` in the open right half plane, by the argument principle.

        ``g(s) = (s + 1) f(s)`` tends to the real constant ``[D C, gamma B^T] [0; p0] / g2``
        uniformly in the closed right half plane (the ``e^{-hs}`` part of
        ``s f`` vanishes there), and ``f`` has no poles in it, so the number of
        RHP zeros is ``-Delta arg g(jw) / pi`` over ``w in [0, inf)`` (real
        symmetry).  The grid is refined until every phase step is below
        ``max_step`` rad.

        Parameters
        ----------
        w_max : float
            Largest frequency (rad/s) of the phase grid (see :func:`rhp_zero_count`).
        max_step : float
            Largest phase step (rad) allowed between grid points.

        Raises
        ------
        SolverError
            If the phase cannot be resolved (a zero on or extremely near the axis).
        """
        return rhp_zero_count(lambda s: (s + 1.0) * self.f(s), self.f_limit(), w_max=w_max, max_step=max_step)

    def f_limit(self) -> complex:
        """``lim_{s -> inf, Re s >= 0} s f(s) = [D C, gamma B^T] [0; p0] / g2``."""
        bd = self.boundary
        return complex(self.gamma * float((bd.B.T @ bd.p0).ravel()[0]) / bd.g2)

    def rolled_off_level(self, tau: float, w=None) -> float:
        """``||R - e^{-hs} b Qm / (tau s + 1)^2||_inf`` (grid peak): the suboptimal level after roll-off.

        Parameters
        ----------
        tau : float
            Roll-off time constant (s) of ``1 / (tau s + 1)^2``.
        w : array_like of float, optional
            Frequencies (rad/s) of the peak search; ``default_grid(8000)`` when omitted.
        """
        w = self.default_grid(8000) if w is None else np.asarray(w, dtype=float)
        return float(np.max(np.abs(self.error(1j * w, tau=tau))))

    def to_dict(self) -> dict:
        return {
            "z": self.problem.z, "p1": self.problem.p1, "p2": self.problem.p2, "ko": self.problem.ko,
            "eps": self.problem.eps, "h": self.h, "dh": self.dh, "h_max": self.h_max, "level": self.level,
            "gamma": self.gamma, "kernel_residual": self.boundary.residual,
            "q_num": self.q_num.tolist(), "q_den": self.q_den.tolist(),
            "f_limit": self.f_limit().real, "q_inner_at_infinity": self.q_at_infinity(),
        }

    def q_at_infinity(self) -> float:
        """``lim Qm(jw)`` as ``w -> inf`` (``= gamma`` up to sign when ``R(inf) = 0``)."""
        qn = self.q_num
        lead = qn[0] if len(qn) == len(self.q_den) - 1 else 0.0
        return float(lead / self.f_limit().real)


def optimal_q(problem: StrongProblem | float, h: float | None = None, *, level: float = 1.0,
              dh: float = DEFAULT_DH) -> OptimalQ:
    """The optimal ``Q`` (and controller) of the one-block delay problem.

    Parameters
    ----------
    problem : StrongProblem or float
        The paper's construction, or a zero ``z`` (then ``strong_problem(z)``
        with the paper's poles and weight).
    h : float, optional
        Design delay (s), ``0 < h``.  Default ``h_max(level) - dh``.
    level : float
        Level for ``h_max`` (1: small gain).
    dh : float
        Distance below ``h_max`` when ``h`` is defaulted (reported as ``dh``).

    Returns
    -------
    OptimalQ

    Raises
    ------
    SynthError
        If ``h_max`` is 0 or infinite at ``level``, if ``h <= 0``, or if
        ``gamma_h`` at ``h`` is not below ``||R||_inf`` (no optimum with a
        finite-dimensional kernel).
    """
    P = strong_problem(problem) if not isinstance(problem, StrongProblem) else problem
    ob = P.one_block
    hm = hinf.h_max(ob, level=level)
    if hm.status != "ok":
        raise SynthError(f"h_max at level {level:g} is {hm.h_max:g} ({hm.status}): {hm.reason}")
    if h is None:
        if not 0 < dh < hm.h_max:
            raise SynthError(f"dh = {dh:g} must lie in (0, h_max = {hm.h_max:.6g})")
        h, dh_used = hm.h_max - dh, float(dh)
    else:
        h = float(h)
        if not (math.isfinite(h) and h > 0):
            raise SynthError(f"the design delay h must be positive and finite, got {h!r}")
        dh_used = float(hm.h_max - h)
    if ob.zeros.size != 1:
        raise InvalidSystemError("optimal_q handles one right-half-plane zero (the paper's plant)")
    g = hinf.gamma_h(ob, h=h)
    if g.gamma >= ob.r_norm * (1 - 1e-12):
        raise SynthError(f"gamma_h = {g.gamma:.6g} reaches ||R||_inf at h = {h:g}: Q = 0 is optimal")
    bd = hinf.boundary_data(ob, h=h, sigma=g.gamma)
    if bd.residual > 1e-8:
        raise SolverError(f"M(gamma_h, h) is not singular (relative sigma_min {bd.residual:.2e})")
    sz = bd.single_zero
    n = bd.n
    sigma = g.gamma
    lam, V = np.linalg.eig(bd.H)
    v = np.concatenate([np.zeros(n), bd.p0])
    row = np.hstack([bd.D * bd.C.ravel(), sigma * bd.B.ravel()]) / bd.g2
    weights = (row @ V) * np.linalg.solve(V, v)
    if np.linalg.cond(V) > 1e8:
        raise SolverError("the Hamiltonian is nearly defective at gamma_h; the modal formula for f is unreliable")
    # q as a rational function: (s+z) C (sI-A)^{-1} xh + R c - c' over (s - z), divided exactly
    tfx = control.ss2tf(bd.A, bd.xh.reshape(-1, 1), bd.C, np.zeros((1, 1)))
    nx = np.atleast_1d(np.asarray(tfx.num[0][0], float))
    dx = np.atleast_1d(np.asarray(tfx.den[0][0], float))
    nx, dx = nx / dx[0], dx / dx[0]
    z = sz["z"]
    # R = r_num / r_den over the same (monic) denominator as C (sI - A)^{-1} xh
    rn2 = np.asarray(ob.r_num, float) * (dx[0] / float(ob.r_den[0]))
    full = np.polyadd(np.polyadd(np.polymul([1.0, z], nx), sz["c"] * rn2), -sz["c_prime"] * dx)
    quot, rem = np.polydiv(full, np.array([1.0, -z]))
    rel_rem = float(np.max(np.abs(rem)) / max(np.max(np.abs(full)), 1e-300))
    if rel_rem > 1e-8:
        raise SolverError(f"q(s) is not removable at s = z (relative remainder {rel_rem:.2e})")
    return OptimalQ(P, float(h), dh_used, float(hm.h_max), float(level), float(sigma), bd, lam, weights,
                    np.asarray(quot, float), np.asarray(dx, float), float(sz["c"]), rel_rem)
