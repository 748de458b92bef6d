"""The smallest achievable peak sensitivity: Nevanlinna-Pick by a Pick-matrix SDP.

For a plant with distinct open right-half-plane poles ``p_i`` and zeros
``z_j``, every stabilizing controller gives ``S(p_i) = 0`` and
``S(z_j) = 1``, and ``S`` is stable.  An ``S`` with ``||S||_inf <= g`` and these
values exists iff the Pick matrix of ``S / g`` is positive semidefinite:

    Pi_kl(t) = (1 - v_k conj(v_l) t) / (s_k + conj(s_l)) >= 0,   t = 1 / g^2,

with ``v_k = 0`` at poles and ``1`` at zeros.  ``Pi(t) = A - t B`` is affine in
``t``, so ``1 / g_min^2`` is the largest ``t`` with ``A - t B >= 0``: a
one-variable SDP (cvxpy + Clarabel, complex points through the real
embedding ``[[Re, -Im], [Im, Re]]``), cross-checked by the generalized
eigenvalue ``1 / lambda_max(B, A)``.  For one zero and the acrobot plant the
optimum is ``|(z + p1)(z + p2) / ((z - p1)(z - p2))|`` (5.6231 at z = 1.281).

The extremal ``S`` is ``g_min`` times a real Blaschke product of degree
``n - 1``, ``S = +-g q(-s) / q(s)``; its coefficients are the null vector of
the linear conditions ``+-g q(-s_k) - v_k q(s_k) = 0``.  The controller
``C = (1 - S) / (P S)`` is improper; rolled off by ``1 / (eps s + 1)^r`` with
``eps`` chosen by bisection so that ``||S|| <= g_min (1 + rtol)``, it is a
proper controller close to the optimum.  With one right-half-plane zero it is
stable (its poles are the plant's stable zeros and the roll-off); with more
zeros it may not be, and ``controller_stable`` says so.

A strictly proper plant has ``|S(j inf)| = 1``, so the bound is at least 1;
the boundary condition does not change the infimum otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla

from .core.display import Display
from .core.exact import hurwitz_polynomial
from .core.polynomials import cancel_common_roots
from .errors import InvalidSystemError, SolverError
from .core.serialize import controller_dict
from .lti import SystemLike, as_rational, coeffs_to_lists, series

__all__ = ["SensitivityBound", "min_sensitivity", "pick_closed_form"]


@dataclass(frozen=True)
class SensitivityBound(Display):
    """Nevanlinna-Pick lower bound on ``||S||_inf`` over all stabilizing controllers.

    Attributes
    ----------
    bound : float
        ``inf ||S||_inf`` over stabilizing controllers (SDP value).
    bound_eig : float
        The same from the generalized eigenvalue problem (cross-check).
    rhp_poles, rhp_zeros : tuple of complex
        Interpolation points.
    controller : control.TransferFunction or None
        Proper controller near the optimum (``None`` when none was built).
    controller_peak : float
        Its exact ``||S||_inf``.
    controller_stable : bool
        Whether that controller is itself stable.
    status : str
        ``"optimal"``, ``"trivial"`` (no right-half-plane poles or zeros) or
        ``"no-controller"``.
    """

    _headline = ("bound", "controller_peak", "controller_stable", "status")

    bound: float
    bound_eig: float
    rhp_poles: tuple
    rhp_zeros: tuple
    controller: control.TransferFunction | None
    controller_peak: float
    controller_stable: bool
    status: str

    def to_dict(self) -> dict:
        return {
            "bound": self.bound,
            "bound_eig": self.bound_eig,
            "rhp_poles": [[float(p.real), float(p.imag)] for p in self.rhp_poles],
            "rhp_zeros": [[float(p.real), float(p.imag)] for p in self.rhp_zeros],
            # the JSON schema's controller (docs/json.md); the plant gain is not part of this result
            "controller": controller_dict(coeffs_to_lists(self.controller), None) if self.controller is not None else None,
            "controller_peak": self.controller_peak,
            "controller_stable": self.controller_stable,
            "status": self.status,
        }


def pick_closed_form(z: float, p1: float, p2: float) -> float:
    """``|(z + p1)(z + p2) / ((z - p1)(z - p2))|``: the bound for one zero and two poles.

    Parameters
    ----------
    z : float
        The plant's right-half-plane zero (1/s), not equal to ``p1`` or ``p2``.
    p1, p2 : float
        The plant's two right-half-plane poles (1/s).
    """
    return abs((z + p1) * (z + p2) / ((z - p1) * (z - p2)))


def _rhp(roots: np.ndarray, scale: float, what: str) -> list[complex]:
    out = []
    for r in roots:
        if abs(r.real) <= 1e-9 * max(1.0, abs(r)):
            raise InvalidSystemError(f"the plant has a {what} on the imaginary axis at {r:.6g}; "
                                     "the Nevanlinna-Pick bound needs none there")
        if r.real > 0:
            out.append(complex(r))
    for i in range(len(out)):
        for j in range(i):
            if abs(out[i] - out[j]) <= 1e-7 * max(1.0, abs(out[i])):
                raise InvalidSystemError(f"repeated right-half-plane {what} at {out[i]:.6g} "
                                         "(derivative interpolation is not supported)")
    return out


def _pick_parts(points, values):
    s = np.asarray(points, complex)
    v = np.asarray(values, complex)
    K = 1.0 / (s[:, None] + np.conj(s)[None, :])
    d = np.sqrt(2.0 * s.real)
    A = K * d[:, None] * d[None, :]
    B = A * (v[:, None] * np.conj(v)[None, :])
    return A, B


def _real_embed(H):
    return np.block([[H.real, -H.imag], [H.imag, H.real]])


def _sdp_tmax(A, B) -> float:
    import cvxpy as cp

    t = cp.Variable()
    Ar, Br = _real_embed(A), _real_embed(B)
    Ar, Br = 0.5 * (Ar + Ar.T), 0.5 * (Br + Br.T)
    Z = cp.Variable(Ar.shape, symmetric=True)
    cons = [Z == Ar - t * Br, Z >> 0, t >= 0]
    prob = cp.Problem(cp.Maximize(t), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.SolverError as exc:  # pragma: no cover - solver failure
        raise SolverError(f"Pick-matrix SDP failed: {exc}") from None
    if prob.status not in ("optimal", "optimal_inaccurate") or t.value is None:
        raise SolverError(f"Pick-matrix SDP ended with status {prob.status}")
    return float(t.value)


def _extremal_S(points, values, gamma):
    """``S = sign g q(-s)/q(s)`` interpolating ``values`` (real q of degree n - 1)."""
    s = np.asarray(points, complex)
    v = np.asarray(values, float)
    n = len(s)
    best = None
    for sign in (1.0, -1.0):
        rows = []
        for sk, vk in zip(s, v):
            rows.append([sign * gamma * (-sk) ** k - vk * sk ** k for k in range(n)])
        Mx = np.array(rows)
        Mr = np.vstack([Mx.real, Mx.imag])
        _, sv, vh = np.linalg.svd(Mr)
        q = vh[-1][::-1]  # highest power first
        res = sv[-1] / max(sv[0], 1e-300)
        if best is None or res < best[0]:
            best = (res, sign, q)
    _, sign, q = best
    q = np.trim_zeros(q, "f")
    qm = q * np.array([(-1.0) ** (len(q) - 1 - i) for i in range(len(q))])  # q(-s)
    return sign * gamma * qm, q


def _peak(P, C) -> float:
    from .analysis import peak_sensitivity

    return float(peak_sensitivity(series(P, C)).peak)


def min_sensitivity(plant: SystemLike, rtol: float = 1e-3, build_controller: bool = True) -> SensitivityBound:
    """Smallest ``||S||_inf`` any stabilizing controller can reach, and a controller close to it.

    Parameters
    ----------
    plant : SystemLike
        The plant; its open right-half-plane poles and zeros must be
        distinct, and none may lie on the imaginary axis.
    rtol : float
        The roll-off of the returned controller is chosen so that its
        ``||S||_inf <= bound (1 + rtol)`` when possible.
    build_controller : bool
        Skip the controller construction when False.

    Returns
    -------
    SensitivityBound

    Examples
    --------
    >>> from synth.plants import paper_plant
    >>> round(min_sensitivity(paper_plant(1.281)).bound, 4)
    5.6231
    """
    P = as_rational(plant, "plant")
    poles = _rhp(P.poles(), 1.0, "pole")
    zeros = _rhp(P.zeros(), 1.0, "zero")
    floor = 1.0 if P.relative_degree > 0 else 0.0
    if not poles and not zeros:
        return SensitivityBound(floor, floor, (), (), None, math.nan, True, "trivial")
    for p in poles:
        for zz in zeros:
            if abs(p - zz) <= 1e-9 * max(1.0, abs(p)):
                raise InvalidSystemError(f"the plant has a pole and a zero at {p:.6g} (unstable cancellation)")
    points = poles + zeros
    values = [0.0] * len(poles) + [1.0] * len(zeros)
    if not zeros:
        return SensitivityBound(floor, floor, tuple(poles), (), None, math.nan, True, "trivial")
    A, B = _pick_parts(points, values)
    lam = sla.eigh(_real_embed(B), _real_embed(A), eigvals_only=True)
    t_eig = 1.0 / float(np.max(lam))
    t_sdp = _sdp_tmax(A, B)
    g_sdp = max(1.0 / math.sqrt(t_sdp), floor)
    g_eig = max(1.0 / math.sqrt(t_eig), floor)
    if not build_controller:
        return SensitivityBound(g_sdp, g_eig, tuple(poles), tuple(zeros), None, math.nan, False, "optimal")
    gamma = 1.0 / math.sqrt(t_eig)
    Sn, Sd = _extremal_S(points, values, gamma)
    # C = (1 - S) / (P S) = (Sd - Sn) Pden / (Pnum Sn)
    cn = np.polymul(np.polysub(Sd, Sn), P.den)
    cd = np.polymul(P.num, Sn)
    cn, cd = cancel_common_roots(cn, cd, rtol=1e-5)
    r = (len(cn) - 1) - (len(cd) - 1)
    stable_core = hurwitz_polynomial(cd)

    def rolled(eps):
        den = cd
        for _ in range(max(r, 0)):
            den = np.polymul(den, [eps, 1.0])
        return control.tf(cn / den[0], den / den[0])

    target = gamma * (1 + rtol)
    scale = max(np.max(np.abs(np.concatenate([P.poles(), P.zeros()]))), 1.0)
    C, peak = None, math.inf
    if r <= 0:
        C = rolled(1.0)
        peak = _peak(P, C)
    else:
        lo, hi = -12.0, math.log10(1.0 / scale)  # log10 eps
        best = None
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            Cm = rolled(10 ** mid)
            pk = _peak(P, Cm)
            if pk <= target:
                best = (Cm, pk)
                lo = mid
            else:
                hi = mid
            if hi - lo < 0.02:
                break
        if best is None:
            Cm = rolled(10 ** lo)
            best = (Cm, _peak(P, Cm))
        C, peak = best
    return SensitivityBound(g_sdp, g_eig, tuple(poles), tuple(zeros), C, float(peak),
                            stable_core, "optimal" if math.isfinite(peak) else "no-controller")
