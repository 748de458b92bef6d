"""The exact solver: ``det M(sigma, h)``, its first root in ``h`` (``h_max``) and ``gamma_h``.

The first root in ``h`` is bracketed by a sign scan of ``det M`` with a step
``0.5 / rho(H)`` (far below the spacing of successive roots), propagating the
``2n x n`` matrix ``Phi(h) [0; I]`` step by step and re-orthonormalizing it by
QR, so that ``det M`` is known as ``sign * exp(log-scale) * det(small, O(1))``
and never overflows or cancels; ``brentq`` then refines the root inside one
step from the orthonormal basis.  ``gamma_h`` is the root of the monotone
function ``sigma -> h_max(sigma) - h``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq

from ..checks import nonnegative, positive
from ..core.norms import has_imaginary_axis_eigenvalues
from ..core.status import SolveStatus
from ..errors import SolverError
from .problem import OneBlockProblem, one_block_problem
from .results import GammaResult, HmaxResult

__all__ = ["DEFAULT_MAX_STEPS", "FirstRoot", "LevelStatus", "det_m", "first_root", "level_status",
           "exact_h_max", "exact_gamma"]

DEFAULT_MAX_STEPS = 2_000_000
"""Scan steps of :func:`first_root` before it gives up (a budget, never reached on sane problems)."""


class FirstRoot(NamedTuple):
    """Outcome of the scan for the first root of ``det M(sigma, h)`` in ``h``.

    Attributes
    ----------
    h : float
        The root, or ``inf`` when none was found.
    evaluations : int
        Matrix-function evaluations.
    reached : float
        The delay up to which the scan has established that there is no root.
    exhausted : bool
        Whether the scan stopped because of its step budget (not at ``h_cap``).
    """

    h: float
    evaluations: int
    reached: float
    exhausted: bool


class LevelStatus(NamedTuple):
    """What the level alone decides (before any scan).

    Attributes
    ----------
    status : SolveStatus or None
        ``INFEASIBLE`` or ``UNBOUNDED``; ``None`` when a finite first root exists.
    reason : str
        A sentence explaining the status.
    spectrum : tuple or None
        ``(H, eigenvalues, eigenvectors)`` of ``H(level)`` when ``status is None``.
    """

    status: SolveStatus | None
    reason: str
    spectrum: tuple | None


def det_m(problem: OneBlockProblem, sigma: float, h: float) -> float:
    """``det M(sigma, h)`` evaluated directly (for plots and checks; may overflow for large ``h``).

    Parameters
    ----------
    problem : OneBlockProblem
        The prepared problem.
    sigma : float
        Level, ``> max(|D|, gamma0)``.
    h : float
        Delay (s).

    Returns
    -------
    float
    """
    P = one_block_problem(problem)
    n = P.order
    Phi = sla.expm(h * P.hamiltonian(sigma))
    return float(np.linalg.det(Phi[n:, n:] - P.kap(sigma) @ Phi[:n, n:]))


def _spectrum(P: OneBlockProblem, sigma: float):
    """``(H, eigenvalues, eigenvectors)`` of ``H(sigma)``."""
    Hm = P.hamiltonian(sigma)
    lam, V = np.linalg.eig(Hm)
    return Hm, lam, V


def first_root(P: OneBlockProblem, sigma: float, *, h_cap: float = math.inf, xtol: float = 1e-14,
               spectrum: tuple | None = None, max_steps: int = DEFAULT_MAX_STEPS) -> FirstRoot:
    """First ``h > 0`` with ``det M(sigma, h) = 0``, or ``inf`` if none up to ``h_cap``.

    Parameters
    ----------
    P : OneBlockProblem
        The prepared problem.
    sigma : float
        Level, ``> max(|D|, gamma0)``.
    h_cap : float
        Stop the scan beyond this delay (s).
    xtol : float
        Relative tolerance of the root in ``h``.
    spectrum : tuple, optional
        ``(H, eigenvalues, eigenvectors)`` of ``H(sigma)`` if already known.
    max_steps : int
        Scan step budget.

    Returns
    -------
    FirstRoot
    """
    n = P.order
    if n == 0:
        return FirstRoot(math.inf, 0, math.inf, False)
    Hm, lam, V = spectrum if spectrum is not None else _spectrum(P, sigma)
    G = np.hstack([-P.kap(sigma), np.eye(n)])  # M = G Phi [0; I]
    rho = float(np.max(np.abs(lam)))
    step = 0.5 / max(rho, 1e-12)
    if not math.isinf(h_cap):
        step = min(step, h_cap / 8.0)
    # expm(t H) Y through the eigen-decomposition when it is well conditioned (a few small products
    # per evaluation), otherwise through scipy's expm
    spectral = np.linalg.cond(V) < 1e6
    Vi = np.linalg.inv(V) if spectral else None

    def prop(t, Y):
        if spectral:
            return ((V * np.exp(lam * t)) @ (Vi @ Y)).real
        return sla.expm(t * Hm) @ Y

    E = prop(step, np.eye(2 * n))
    # Phi(h_k) [0; I] = Y_k T_k with Y_k orthonormal and T_k triangular; only sign(det T_k) = s is kept,
    # so sign(det M(h_k)) = s * sign(det(G Y_k)) without ever forming the (possibly huge) Phi.
    Y = np.vstack([np.zeros((n, n)), np.eye(n)])
    s = 1.0
    f_prev = 1.0  # s * det(G Y) at h = 0
    h0 = 0.0
    evals = 1
    for _ in range(max_steps):
        Qm, Rm = np.linalg.qr(E @ Y)
        s1 = s * float(np.sign(np.prod(np.diag(Rm))))
        f1 = s1 * float(np.linalg.det(G @ Qm))
        evals += 1
        h1 = h0 + step
        if f1 == 0.0:
            return FirstRoot(h1, evals, h1, False)
        if f1 * f_prev < 0:
            Y0, s0, sc = Y, s, abs(f_prev)
            cnt = [0]

            def f(hh):
                cnt[0] += 1
                return s0 * float(np.linalg.det(G @ prop(hh - h0, Y0))) / sc

            try:
                root = brentq(f, h0, h1, xtol=xtol * max(1.0, h1), rtol=4 * np.finfo(float).eps, maxiter=200)
                return FirstRoot(float(root), evals + cnt[0], float(root), False)
            except ValueError:
                # the refinement does not see the sign change (round-off at a double root): go on scanning
                pass
        if h1 > h_cap:
            return FirstRoot(math.inf, evals, h_cap, False)
        Y, s, f_prev, h0 = Qm, s1, f1, h1
    return FirstRoot(math.inf, evals, h0, True)


def level_status(P: OneBlockProblem, level: float) -> LevelStatus:
    """Decide infeasible / unbounded from the level alone.

    Parameters
    ----------
    P : OneBlockProblem
        The prepared problem.
    level : float
        Threshold ``L > 0``.

    Returns
    -------
    LevelStatus
    """
    if level <= abs(P.D) * (1 + 1e-14):
        return LevelStatus(SolveStatus.INFEASIBLE, f"level {level:.6g} <= |R(inf)| = {abs(P.D):.6g}: "
                           "gamma_h >= |R(inf)| for every h > 0", None)
    if level <= P.gamma0 * (1 + 1e-14):
        what = f"|R(z)| = {P.gamma0:.6g}" if P.zeros.size == 1 else f"gamma_0 = {P.gamma0:.6g}"
        return LevelStatus(SolveStatus.INFEASIBLE, f"{what} >= level {level:.6g}: the condition fails already "
                           "at h = 0", None)
    spec = _spectrum(P, level) if P.order else None
    if spec is None or not has_imaginary_axis_eigenvalues(spec[1]):
        return LevelStatus(SolveStatus.UNBOUNDED, f"||R||_inf = {P.r_norm:.6g} <= level {level:.6g}: "
                           "Q = 0 works for every delay", None)
    return LevelStatus(None, "", spec)


def exact_h_max(P: OneBlockProblem, level: float, *, h_cap: float = math.inf, xtol: float = 1e-14,
                max_steps: int = DEFAULT_MAX_STEPS, method: str = "exact",
                status: LevelStatus | None = None) -> HmaxResult:
    """``h_max(level)``: the first root in ``h`` of ``det M(level, h)``.

    Parameters
    ----------
    P : OneBlockProblem
        The prepared problem.
    level : float
        Threshold ``L > 0``.
    h_cap : float
        Report ``CAPPED`` at ``h_cap`` instead of scanning beyond it.
    xtol : float
        Relative tolerance of the root.
    max_steps : int
        Scan step budget; when it runs out the result is ``CAPPED`` at the
        delay the scan reached (whatever the budget, given or default).
    method : str
        Name recorded in the result.
    status : LevelStatus, optional
        :func:`level_status` of ``(P, level)`` if already computed.

    Returns
    -------
    HmaxResult
    """
    level = positive(level, "level")
    st = status if status is not None else level_status(P, level)
    base = dict(level=level, method=method, gamma0=P.gamma0, feedthrough=abs(P.D))
    if st.status is not None:
        hm = 0.0 if st.status == SolveStatus.INFEASIBLE else math.inf
        return HmaxResult(h_max=hm, status=st.status, reason=st.reason, **base)
    fr = first_root(P, level, h_cap=float(h_cap), xtol=float(xtol), spectrum=st.spectrum, max_steps=int(max_steps))
    if math.isinf(fr.h):
        if fr.exhausted:
            return HmaxResult(h_max=fr.reached, status=SolveStatus.CAPPED,
                              reason=f"no root of det M up to h = {fr.reached:g} s within the budget of "
                              f"{int(max_steps)} scan steps", evaluations=fr.evaluations, **base)
        if math.isfinite(h_cap):
            return HmaxResult(h_max=float(h_cap), status=SolveStatus.CAPPED,
                              reason=f"no root of det M up to h_cap = {h_cap:g} s", evaluations=fr.evaluations,
                              **base)
        raise SolverError("no root of det M found although ||R||_inf > level")
    return HmaxResult(h_max=fr.h, status=SolveStatus.OK, reason="first root of det M(level, h)",
                      evaluations=fr.evaluations, **base)


def exact_gamma(P: OneBlockProblem, h: float) -> GammaResult:
    """``gamma_h``: the largest ``sigma`` with ``det M(sigma, h) = 0``.

    Found as the root of the increasing function ``sigma -> h_max(sigma) - h``.

    Parameters
    ----------
    P : OneBlockProblem
        The prepared problem.
    h : float
        Delay ``>= 0`` (s).

    Returns
    -------
    GammaResult
    """
    h = nonnegative(h, "delay h")
    if h == 0.0:
        return GammaResult(gamma=P.gamma0, h=0.0, method="exact", gamma0=P.gamma0)
    lo = P.floor
    hi = P.r_norm
    if hi <= lo * (1 + 1e-13):
        return GammaResult(gamma=hi, h=h, method="exact", gamma0=P.gamma0,
                           details={"note": "||R||_inf equals the floor"})
    cap = 2.0 * h
    count = [0]

    def F(sig):
        count[0] += 1
        fr = first_root(P, sig, h_cap=cap)
        if fr.exhausted:
            raise SolverError("h_max scan did not terminate (step too small for the dynamics)")
        return min(fr.h, cap) - h

    # bracket: start in the middle and move towards the floor (singular values accumulate at |D|,
    # where the Hamiltonian degenerates, so the floor itself is never evaluated)
    b = hi * (1 - 1e-13)
    if F(b) <= 0:
        return GammaResult(gamma=hi, h=h, method="exact", gamma0=P.gamma0, details={"note": "at ||R||_inf"})
    a = None
    frac = 0.5
    while frac > 1e-13:
        cand = lo + (hi - lo) * frac
        if F(cand) < 0:
            a = cand
            break
        b = cand
        frac *= 0.25
    if a is None:
        return GammaResult(gamma=lo, h=h, method="exact", gamma0=P.gamma0,
                           details={"note": "at the floor max(|D|, gamma0)"})
    sig = brentq(F, a, b, xtol=1e-15, rtol=8 * np.finfo(float).eps, maxiter=300)
    return GammaResult(gamma=float(sig), h=h, method="exact", gamma0=P.gamma0, details={"evaluations": count[0]})
