"""Convex cross-check: an upper bound on ``gamma_h`` (and a lower bound on ``h_max``) by an SOCP.

``Qt = No Q`` is searched in the span of ``1`` and the Laguerre functions
``sqrt(2a)/(s+a) ((s-a)/(s+a))^j``, minimizing ``t`` with
``|R(jw) - e^{-jwh} b(jw) Qt(jw)| <= t`` on a frequency grid (cvxpy + Clarabel);
the true peak of the resulting error over a much finer grid is reported, which
bounds ``gamma_h`` from above because ``Qt / No`` is admissible (``No`` outer).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..checks import nonnegative, positive
from ..core.status import SolveStatus
from ..errors import SolverError
from ..lti import SystemLike
from .exact import first_root
from .problem import OneBlockProblem, one_block_problem
from .results import GammaResult, HmaxResult

__all__ = ["convex_gamma", "convex_h_max"]


def convex_gamma(R: SystemLike | OneBlockProblem, h: float, *, N: SystemLike | None = None,
                 zeros: Sequence[complex] | None = None, basis: int = 40, pole: float | None = None,
                 grid: int = 2000, w_max: float | None = None, check_grid: int = 40000) -> GammaResult:
    """Upper bound on ``gamma_h`` by convex optimization (cvxpy + Clarabel).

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
    basis : int
        Number of basis functions (the constant included).
    pole : float, optional
        Laguerre pole ``a`` (rad/s); default ``max(2/h, 2 max|pole of R|)``.
    grid : int
        Frequencies in the SOCP.
    w_max : float, optional
        Largest grid frequency; default ``max(200/h, 50 a)``.
    check_grid : int
        Frequencies of the grid on which the error of the optimal ``Qt`` is evaluated.

    Returns
    -------
    GammaResult
        Status ``UPPER_BOUND``.
    """
    import cvxpy as cp  # deferred: importing cvxpy costs most of a second, and only this solver needs it

    h = nonnegative(h, "delay h")
    P = one_block_problem(R, N, zeros=zeros)
    rp = np.abs(np.linalg.eigvals(P.A)) if P.order else np.array([1.0])
    hh = max(h, 1e-3)
    a = float(pole) if pole else float(max(2.0 / hh, 2.0 * np.max(rp)))
    wmax = float(w_max) if w_max else float(max(200.0 / hh, 50 * a))

    def basis_at(w):
        s = 1j * w
        cols = [np.ones_like(s)]
        lag = np.sqrt(2 * a) / (s + a)
        ap = (s - a) / (s + a)
        for _ in range(basis - 1):
            cols.append(lag)
            lag = lag * ap
        return np.stack(cols, axis=1)

    w = np.unique(np.concatenate([[0.0], np.geomspace(1e-3, wmax, grid - 1)]))
    Phi = basis_at(w) * (np.exp(-1j * w * h) * P.blaschke(1j * w))[:, None]
    r = P.R(1j * w)
    q = cp.Variable(basis)
    t = cp.Variable()
    re = r.real - Phi.real @ q
    im = r.imag - Phi.imag @ q
    cons = [cp.norm(cp.vstack([re, im]), axis=0) <= t, abs(P.D) + cp.abs(q[0]) <= t]
    prob = cp.Problem(cp.Minimize(t), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:  # pragma: no cover - solver failure
        raise SolverError(f"convex bound: Clarabel failed: {exc}") from None
    if q.value is None:
        raise SolverError(f"convex bound: solver status {prob.status}")
    qv = np.asarray(q.value)
    # true peak of the error of this Q on a fine grid (plus the high-frequency limit)
    wf = np.concatenate([[0.0], np.geomspace(1e-4, 20 * wmax, check_grid)])
    peak = 0.0
    for chunk in np.array_split(wf, 8):
        e = P.R(1j * chunk) - (basis_at(chunk) @ qv) * np.exp(-1j * chunk * h) * P.blaschke(1j * chunk)
        peak = max(peak, float(np.max(np.abs(e))))
    peak = max(peak, abs(P.D) + abs(qv[0]))
    return GammaResult(gamma=peak, h=h, method="convex", gamma0=P.gamma0, status=SolveStatus.UPPER_BOUND,
                       details={"basis": basis, "pole": a, "grid": grid, "grid_value": float(t.value),
                                "q": qv.tolist()})


def convex_h_max(P: OneBlockProblem, level: float, *, xtol: float = 2e-4, h_hi: float | None = None,
                 **bound_options) -> HmaxResult:
    """A lower bound on ``h_max(level)``: bisection on ``h`` of the convex upper bound on ``gamma_h``.

    Call it for a level where a finite ``h_max`` exists (:func:`synth.hinf.h_max`
    decides the infeasible and unbounded cases first).

    Parameters
    ----------
    P : OneBlockProblem
        The prepared problem.
    level : float
        Threshold ``L > 0``.
    xtol : float
        Width of the final bisection interval (s).
    h_hi : float, optional
        Upper end of the bisection; default 1.2 times the exact first root (which only brackets).
    **bound_options
        ``basis``, ``pole``, ``grid``, ``w_max``, ``check_grid`` of :func:`convex_gamma`.

    Returns
    -------
    HmaxResult
    """
    level = positive(level, "level")
    lo = 0.0
    hi = float(h_hi) if h_hi else first_root(P, level).h * 1.2
    count = 0
    while hi - lo > xtol:
        mid = 0.5 * (lo + hi)
        count += 1
        if convex_gamma(P, mid, **bound_options).gamma < level:
            lo = mid
        else:
            hi = mid
    return HmaxResult(h_max=lo, level=level, status=SolveStatus.OK,
                      reason="bisection on the convex upper bound (a lower bound on h_max)", method="convex",
                      gamma0=P.gamma0, feedthrough=abs(P.D), evaluations=count, details=dict(bound_options))
