"""Padé-Nehari cross-check: ``e^{-hs}`` replaced by its diagonal Padé approximant.

The approximant ``P(-hs)/P(hs)`` is all-pass, so ``m_n = pade b`` is rational
inner and ``inf_Q ||R - m_n Q||`` is the Hankel norm of the antistable part of
``R / m_n`` (Nehari); it converges fast in the order and is independent of the
Hamiltonian machinery of :mod:`synth.hinf.exact`.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq

from ..checks import nonnegative, positive
from ..core.realization import balance_diagonal, companion
from ..core.status import SolveStatus
from ..errors import SolverError, SynthError
from ..lti import SystemLike
from .problem import OneBlockProblem, one_block_problem
from .results import GammaResult, HmaxResult

__all__ = ["DEFAULT_ORDER", "pade_coefficients", "pade_gamma", "pade_h_max"]

DEFAULT_ORDER = 8


def pade_coefficients(order: int) -> np.ndarray:
    """Coefficients ``c_k`` (ascending) of ``P(x)`` with ``e^{-x} ~ P(-x)/P(x)``.

    Parameters
    ----------
    order : int
        Degree of the diagonal approximant, ``>= 0``.

    Returns
    -------
    numpy.ndarray
        ``order + 1`` coefficients, ``c_0 = 1``.
    """
    n = int(order)
    return np.array([math.factorial(2 * n - k) * math.factorial(n) /
                     (math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k)) for k in range(n + 1)])


def pade_gamma(R: SystemLike | OneBlockProblem, h: float, *, N: SystemLike | None = None,
               zeros: Sequence[complex] | None = None, order: int = DEFAULT_ORDER) -> GammaResult:
    """``gamma_h`` with ``e^{-hs}`` replaced by its diagonal Padé approximant of ``order``.

    Parameters
    ----------
    R : SystemLike or OneBlockProblem
        Stable rational ``R`` (or a prepared problem; then ``N`` and ``zeros`` are ignored).
    h : float
        Delay ``>= 0`` (s).
    N : SystemLike, optional
        The factor whose right-half-plane zeros matter (or give ``zeros``).
    zeros : sequence of complex, optional
        The right-half-plane zeros directly.
    order : int
        Padé degree, ``>= 1``.

    Returns
    -------
    GammaResult
    """
    h = nonnegative(h, "delay h")
    order = int(order)
    if order < 1:
        raise SynthError(f"Padé order must be >= 1, got {order}")
    P = one_block_problem(R, N, zeros=zeros)
    # 1/m_n = [prod (s + conj z_i) / (s - z_i)] * [P(hs) / P(-hs)]   (signs are unimodular)
    if h > 0:
        c = pade_coefficients(order)[::-1]  # descending in x
        cm = c * np.array([(-1.0) ** (order - j) for j in range(order + 1)])  # P(-x), descending
        # in x = h s: realize P(x)/P(-x), then scale to s
        Ax, Bx, Cx, dx = companion(c / cm[0], cm / cm[0])
        Am, Bm, Cm, dm = Ax / h, Bx / h, Cx, dx
    else:
        Am, Bm, Cm, dm = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), 1.0
    if P.zeros.size:
        A2, B2, C2, d2 = companion(np.real(np.poly(-np.conj(P.zeros))), np.real(np.poly(P.zeros)))
        # series: first 1/b, then the Padé factor
        Am, Bm, Cm, dm = (np.block([[A2, np.zeros((A2.shape[0], Am.shape[0]))], [Bm @ C2, Am]]),
                          np.vstack([B2, Bm * d2]), np.hstack([dm * C2, Cm]), dm * d2)
    if Am.shape[0] == 0:
        return GammaResult(gamma=0.0, h=h, method="pade", gamma0=P.gamma0, details={"order": order})
    # balance the antistable factor for conditioning
    Am, Bm, Cm = balance_diagonal(Am, Bm, Cm)
    # R then 1/m: x_R' = A x_R + B u ; x_m' = Am x_m + Bm (C x_R + D u); y = Cm x_m + dm (C x_R + D u)
    # decouple the antistable block: Am X - X A + Bm C = 0
    A, B, C, D = P.A, P.B, P.C, P.D
    if A.shape[0]:
        X = sla.solve_sylvester(Am, -A, -Bm @ C)
        Bu = Bm * D - X @ B
    else:
        Bu = Bm * D
    Cu = Cm
    # Hankel norm of the antistable part: Gramians of (-Am)
    Pg = sla.solve_continuous_lyapunov(-Am, -Bu @ Bu.T)
    Qg = sla.solve_continuous_lyapunov(-Am.T, -Cu.T @ Cu)
    ev = np.linalg.eigvals(Pg @ Qg)
    g = float(math.sqrt(max(np.max(ev.real), 0.0)))
    return GammaResult(gamma=g, h=h, method="pade", gamma0=P.gamma0, details={"order": order})


def pade_h_max(P: OneBlockProblem, level: float, *, order: int = DEFAULT_ORDER, xtol: float = 1e-12,
               h_guess: float = 0.05) -> HmaxResult:
    """``h_max(level)`` of the Padé-Nehari ``gamma_h``: brentq on ``h``.

    Call it for a level where a finite ``h_max`` exists (:func:`synth.hinf.h_max`
    decides the infeasible and unbounded cases first).

    Parameters
    ----------
    P : OneBlockProblem
        The prepared problem.
    level : float
        Threshold ``L > 0``.
    order : int
        Padé degree.
    xtol : float
        Absolute tolerance in ``h`` (s).
    h_guess : float
        First upper end of the bracket (doubled until it brackets).

    Returns
    -------
    HmaxResult
    """
    level = positive(level, "level")
    order = int(order)
    count = [0]

    def f(h):
        count[0] += 1
        return pade_gamma(P, h, order=order).gamma - level

    lo, hi = 0.0, float(h_guess)
    while f(hi) < 0:
        lo, hi = hi, 2 * hi
        if hi > 1e4:
            raise SolverError("Padé-Nehari gamma_h stays below the level up to h = 1e4")
    root = brentq(f, lo, hi, xtol=float(xtol))
    return HmaxResult(h_max=float(root), level=level, status=SolveStatus.OK, reason=f"Padé-{order} Nehari, brentq on h",
                      method="pade", gamma0=P.gamma0, feedthrough=abs(P.D), evaluations=count[0],
                      details={"order": order})
