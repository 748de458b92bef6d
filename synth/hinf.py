"""The one-block H-infinity problem with delay: exact gamma_h and the maximal delay h_max.

Problem
-------
For a stable rational ``R`` and a stable rational ``N`` with right-half-plane
zeros ``z_1, ..., z_k`` (``k >= 0``), ::

    gamma_h = inf_{Q in H-inf} || R - e^{-hs} N Q ||_inf ,      h >= 0,

and the maximal tolerable delay at a level ``L`` (the paper's eq. 9 with the
threshold made explicit) ::

    h_max(L) = sup { h >= 0 : gamma_h < L }.

Writing ``N = b No`` with ``b`` the Blaschke product of the zeros and ``No``
outer, ``gamma_h = inf_Q ||R - m Q||`` with the inner ``m = e^{-hs} b``.  By
Sarason's theorem it is the norm of the compression of multiplication by ``R``
to the model space ``K = H2 (-) m H2``, and in the time domain ::

    K = L2[0, h]  (+)  { C_b e^{A_b (t - h)} c : t >= h, c in R^k },

where ``(A_b, C_b)`` is an observable pair whose poles are ``-z_i`` (a basis of
``H2 (-) b H2``).  The stationarity conditions of ``||P_K (r * f)|| / ||f||``
are a Hamiltonian boundary-value problem on ``[0, h]`` for the state ``x`` and
co-state ``p`` of a realization ``R = D + C (sI - A)^{-1} B`` (DESIGN 2.3,
generalized here to ``k`` zeros):  with ``g2 = sigma^2 - D^2``, ::

    H(sigma) = [[A + B D C / g2,  sigma B B^T / g2],
                [-sigma C^T C / g2, -(A + B D C / g2)^T]],
    Phi      = expm(h H) = [[Phi11, Phi12], [Phi21, Phi22]],
    x(0) = 0,  p(0) = p0,   p(h) = Kap(sigma) x(h),
    Kap(sigma) = sigma X1^T (sigma^2 I - X2 X2^T)^{-1} X1,

where, in a basis with ``A_b^T + A_b + C_b^T C_b = 0`` (orthonormal), ``X1``
(``k x n``) solves ``A_b^T X1 + X1 A + C_b^T C = 0`` and ``X2`` (``k x k``)
is the matrix of ``R`` compressed to ``H2 (-) b H2``.  Hence ::

    M(sigma, h) = Phi22 - Kap(sigma) Phi12,

``sigma > max(|D|, gamma_0)`` is a singular value iff ``det M(sigma, h) = 0``,
``gamma_h`` is the largest such ``sigma``, and ``h_max(L)`` is the *first root
in h* of ``det M(L, h)``.  For one zero ``Kap = 2 z sigma / (sigma^2 - R(z)^2)
Zi^T C^T C Zi`` with ``Zi = (zI - A)^{-1}``, exactly DESIGN 2.3.  Here
``gamma_0 = ||X2||_2`` (``|R(z)|`` for one zero) and ``|D| = |R(inf)|`` is the
essential norm for ``h > 0``: if ``L <= max(|D|, gamma_0)`` no ``h > 0`` works
and ``h_max = 0`` (status ``"infeasible"``); if ``||R||_inf < L`` every ``h``
works (``Q = 0``) and ``h_max = inf`` (status ``"unbounded"``).

Numerics
--------
The first root in ``h`` is bracketed by a sign scan of ``det M`` with a step
``0.5 / rho(H)`` (far below the spacing of successive roots), propagating the
``2n x n`` matrix ``Phi(h) [0; I]`` step by step and re-orthonormalizing it by
QR, so that ``det M`` is known as ``sign * exp(log-scale) * det(small, O(1))``
and never overflows or cancels; ``brentq`` then refines the root inside one
step from the orthonormal basis.  ``gamma_h`` is found as the root of the
monotone function ``sigma -> h_max(sigma) - h``.

Cross-checks (``method=``)
--------------------------
``"pade"``
    ``e^{-hs}`` replaced by its diagonal Padé approximant (all-pass), so
    ``m_n`` is rational inner and ``gamma_h`` is the Hankel norm of the
    antistable part of ``R / m_n`` (Nehari); converges fast in the order.
``"convex"``
    an upper bound: ``Q`` (more precisely ``No Q``) in a finite Laguerre
    basis, ``|R - e^{-jwh} b Q|`` bounded on a frequency grid (SOCP, cvxpy
    + Clarabel), then the true peak of the resulting error over a fine grid
    is reported, which bounds ``gamma_h`` from above.

For the optimal Q
-----------------
:func:`boundary_data` returns :class:`BoundaryData`: the realization of ``R``,
the Hamiltonian, the blocks of ``Phi``, ``Kap``, ``M``, the unit kernel vector
``p0`` of ``M(gamma_h, h)`` and the derived ``x(h) = Phi12 p0``, the tail
coefficients ``c`` in the ``K_b`` basis and, for one zero, the scalars of
DESIGN 2.3 (``kappa``, ``Zi``, ``d``, ``c``, ``c'``).

References
----------
D. Sarason, "Generalized interpolation in H-infinity", Trans. AMS 127 (1967).
K. Zhou and P. P. Khargonekar, "On the weighted sensitivity minimization
problem for delay systems", Systems & Control Letters 8 (1987).
C. Foias, H. Özbay and A. Tannenbaum, Robust Control of Infinite Dimensional
Systems, LNCIS 209, Springer (1996).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq

from .checks import nonnegative, positive
from .errors import InvalidSystemError, SolverError, SynthError
from .lti import SystemLike, as_rational

__all__ = [
    "OneBlockProblem",
    "GammaResult",
    "HmaxResult",
    "BoundaryData",
    "one_block_problem",
    "gamma_h",
    "h_max",
    "gamma_zero",
    "boundary_data",
    "det_m",
    "hinf_norm",
    "pade_gamma",
    "convex_gamma",
    "METHODS",
    "min_sensitivity",
]

METHODS = ("exact", "pade", "convex")


# --------------------------------------------------------------------------- realizations


def _companion(num: np.ndarray, den: np.ndarray):
    """Controllable canonical realization of a proper ``num/den`` (``den`` monic)."""
    n = len(den) - 1
    num = np.concatenate([np.zeros(n + 1 - len(num)), num]) if len(num) < n + 1 else num
    d = float(num[0]) if n >= 0 else 0.0
    r = num[1:] - d * den[1:]
    A = np.zeros((n, n))
    if n:
        A[0, :] = -den[1:]
        A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    if n:
        B[0, 0] = 1.0
    C = r.reshape(1, n).copy()
    return A, B, C, d


def _balanced(A, B, C, d, tol=1e-13):
    """Balanced (and if needed truncated) realization of a stable SISO system.

    States whose Hankel singular value is below ``tol`` times the largest are
    removed (they are numerically unobservable or uncontrollable).
    """
    n = A.shape[0]
    if n == 0:
        return A, B, C, d
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    Qo = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    P = 0.5 * (P + P.T)
    Qo = 0.5 * (Qo + Qo.T)
    # Square-root balancing through eigen-decompositions (robust to semidefinite Gramians).
    wp, Vp = np.linalg.eigh(P)
    wq, Vq = np.linalg.eigh(Qo)
    Lp = Vp * np.sqrt(np.clip(wp, 0.0, None))
    Lq = Vq * np.sqrt(np.clip(wq, 0.0, None))
    U, s, Vt = np.linalg.svd(Lq.T @ Lp)
    if s[0] == 0.0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), d
    keep = int(np.sum(s > tol * s[0]))
    U, s, Vt = U[:, :keep], s[:keep], Vt[:keep, :]
    si = 1.0 / np.sqrt(s)
    T = Lp @ Vt.T * si  # n x keep
    Ti = (si[:, None] * U.T) @ Lq.T  # keep x n
    return Ti @ A @ T, Ti @ B, C @ T, d


def _realize_stable(num: np.ndarray, den: np.ndarray, name: str):
    """Balanced minimal realization ``(A, B, C, d)`` of a stable proper rational."""
    A, B, C, d = _companion(num, den)
    if A.shape[0]:
        # Diagonal scaling first, so that the Lyapunov solves see a tame matrix.
        M = np.block([[A, B], [C, np.zeros((1, 1))]])
        _, (sca, _) = sla.matrix_balance(M, permute=False, separate=True)
        sx = sca[:-1] / sca[-1]
        A = A * sx[None, :] / sx[:, None]
        B = B / sx[:, None]
        C = C * sx[None, :]
        A, B, C, d = _balanced(A, B, C, d)
    return A, B, C, float(d)


def hinf_norm(A: np.ndarray, B: np.ndarray, C: np.ndarray, d: float, rtol: float = 1e-10) -> tuple[float, float]:
    """``(||G||_inf, peak frequency)`` of a stable SISO ``G = d + C (sI - A)^{-1} B``.

    Boyd-Balakrishnan-Bruinsma iteration on the imaginary-axis eigenvalues of
    the bounded-real Hamiltonian (quadratically convergent).
    """
    n = A.shape[0]
    if n == 0:
        return abs(d), math.inf

    def g(w):
        return abs(d + (C @ np.linalg.solve(1j * w * np.eye(n) - A, B))[0, 0])

    ev = np.linalg.eigvals(A)
    cands = [0.0] + [abs(e) for e in ev] + [abs(e.imag) for e in ev]
    vals = [g(w) for w in cands]
    lb = max(max(vals), abs(d))
    wpk = cands[int(np.argmax(vals))] if max(vals) >= abs(d) else math.inf
    for _ in range(60):
        gam = lb * (1.0 + 2.0 * rtol)
        if gam <= abs(d):
            gam = abs(d) * (1 + 2 * rtol) + 1e-300
        r = gam * gam - d * d
        Ab = A + B @ C * (d / r)
        Hm = np.block([[Ab, gam * (B @ B.T) / r], [-gam * (C.T @ C) / r, -Ab.T]])
        e = np.linalg.eigvals(Hm)
        scale = max(1.0, np.max(np.abs(e)))
        w = np.sort(np.unique(np.round(e[np.abs(e.real) < 1e-7 * scale].imag[
            e[np.abs(e.real) < 1e-7 * scale].imag > 0], 14)))
        if w.size == 0:
            return lb, wpk
        mids = np.concatenate([[0.5 * w[0]] if w.size == 1 else [], 0.5 * (w[:-1] + w[1:]), w])
        vals = [g(x) for x in mids]
        k = int(np.argmax(vals))
        if vals[k] <= lb:
            return lb, wpk
        lb, wpk = vals[k], float(mids[k])
    return lb, wpk



# Padé-13 scaling and squaring (Higham 2005) for the small dense matrices used here; scipy's expm has a
# large per-call overhead on tiny matrices of small norm.
_B13 = (64764752532480000., 32382376266240000., 7771770303897600., 1187353796428800., 129060195264000.,
        10559470521600., 670442572800., 33522128640., 1323241920., 40840800., 960960., 16380., 182., 1.)


def _has_imaginary(e: np.ndarray) -> bool:
    """Whether a Hamiltonian spectrum has eigenvalues on the imaginary axis."""
    if e.size == 0:
        return False
    scale = max(1.0, float(np.max(np.abs(e))))
    return bool(np.any(np.abs(e.real) <= 1e-8 * scale))


def _expm(X: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small dense real matrix (Padé 13, scaling and squaring)."""
    nrm = float(np.max(np.sum(np.abs(X), axis=0))) if X.size else 0.0
    s = max(0, int(math.ceil(math.log2(nrm / 5.371920351148152)))) if nrm > 5.371920351148152 else 0
    if s:
        X = X / (2.0 ** s)
    b = _B13
    I = np.eye(X.shape[0])
    X2 = X @ X
    X4 = X2 @ X2
    X6 = X4 @ X2
    U = X @ (X6 @ (b[13] * X6 + b[11] * X4 + b[9] * X2) + b[7] * X6 + b[5] * X4 + b[3] * X2 + b[1] * I)
    V = X6 @ (b[12] * X6 + b[10] * X4 + b[8] * X2) + b[6] * X6 + b[4] * X4 + b[2] * X2 + b[0] * I
    F = np.linalg.solve(V - U, V + U)
    for _ in range(s):
        F = F @ F
    return F


# --------------------------------------------------------------------------- problem data


@dataclass(frozen=True, eq=False)
class OneBlockProblem:
    """Prepared data of ``inf_Q ||R - e^{-hs} N Q||_inf``.

    Attributes
    ----------
    A, B, C : numpy.ndarray
        Balanced minimal realization of ``R`` (``n x n``, ``n x 1``, ``1 x n``).
    D : float
        Feedthrough ``R(inf)``; ``|D|`` is the essential norm for ``h > 0``.
    zeros : numpy.ndarray
        The right-half-plane zeros of ``N`` (complex array, conjugate pairs).
    Ab, Cb : numpy.ndarray
        Orthonormal basis of ``H2 (-) b H2``: ``t -> Cb expm(Ab t) c`` with
        ``Ab^T + Ab + Cb^T Cb = 0`` (``k x k``, ``1 x k``).
    X1 : numpy.ndarray
        ``k x n``, ``Ab^T X1 + X1 A + Cb^T C = 0``.
    X2 : numpy.ndarray
        ``k x k``, the compression of ``R`` to ``H2 (-) b H2`` in that basis.
    gamma0 : float
        ``gamma_h`` at ``h = 0`` (``= ||X2||``; ``|R(z)|`` for one zero).
    r_at_zeros : numpy.ndarray
        ``R(z_i)``.
    r_norm : float
        ``||R||_inf`` (the limit of ``gamma_h`` as ``h -> inf``).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    zeros: np.ndarray
    Ab: np.ndarray
    Cb: np.ndarray
    X1: np.ndarray
    X2: np.ndarray
    gamma0: float
    r_at_zeros: np.ndarray
    r_num: np.ndarray = field(repr=False, default=None)
    r_den: np.ndarray = field(repr=False, default=None)

    @functools.cached_property
    def r_norm(self) -> float:
        """``||R||_inf`` (computed on first use)."""
        return hinf_norm(self.A, self.B, self.C, self.D)[0]

    def exceeds(self, level: float) -> bool:
        """``||R||_inf > level`` (for ``level > |D|``): the Hamiltonian has imaginary-axis eigenvalues."""
        e = np.linalg.eigvals(self.hamiltonian(level)) if self.order else np.zeros(0)
        return _has_imaginary(e)

    @property
    def order(self) -> int:
        """States of the realization of ``R``."""
        return self.A.shape[0]

    @property
    def floor(self) -> float:
        """``max(|D|, gamma0)``: no level at or below it is reachable for ``h > 0``."""
        return max(abs(self.D), self.gamma0)

    def R(self, s) -> np.ndarray:
        """Evaluate ``R`` at complex points."""
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.r_num, s) / np.polyval(self.r_den, s)

    def blaschke(self, s) -> np.ndarray:
        """Evaluate ``b(s) = prod (s - z_i) / (s + conj(z_i))``."""
        s = np.asarray(s, dtype=complex)
        out = np.ones_like(s)
        for z in self.zeros:
            out = out * (s - z) / (s + np.conj(z))
        return out

    def hamiltonian(self, sigma: float) -> np.ndarray:
        """``H(sigma)`` of the boundary-value problem (``2n x 2n``)."""
        g2 = sigma * sigma - self.D * self.D
        Ab = self.A + self.B @ self.C * (self.D / g2)
        return np.block([[Ab, (sigma / g2) * (self.B @ self.B.T)],
                         [-(sigma / g2) * (self.C.T @ self.C), -Ab.T]])

    def kap(self, sigma: float) -> np.ndarray:
        """Terminal coupling ``Kap(sigma) = sigma X1^T (sigma^2 I - X2 X2^T)^{-1} X1``."""
        k = self.X1.shape[0]
        if k == 0:
            return np.zeros((self.order, self.order))
        S = sigma * sigma * np.eye(k) - self.X2 @ self.X2.T
        return sigma * self.X1.T @ np.linalg.solve(S, self.X1)

    def to_dict(self) -> dict:
        return {
            "order": self.order,
            "feedthrough": self.D,
            "zeros": [[float(z.real), float(z.imag)] for z in self.zeros],
            "gamma0": self.gamma0,
            "r_norm": self.r_norm,
        }


def _rhp_zeros(N: SystemLike) -> np.ndarray:
    rn = as_rational(N, "N")
    poles = rn.poles()
    if poles.size and np.max(poles.real) >= 0:
        raise InvalidSystemError(f"N must be stable; it has a pole at {poles[np.argmax(poles.real)]:.6g}")
    zs = rn.zeros()
    if not np.any(rn.num):
        raise InvalidSystemError("N is identically zero")
    scale = max(1.0, float(np.max(np.abs(zs), initial=1.0)))
    on_axis = zs[np.abs(zs.real) <= 1e-10 * scale]
    if on_axis.size:
        raise InvalidSystemError(
            f"N has a zero on the imaginary axis at s = {on_axis[0].real:.3g}{on_axis[0].imag:+.6g}j; "
            "the one-block problem needs zeros off the axis"
        )
    return zs[zs.real > 0]


def one_block_problem(R: SystemLike, N: SystemLike | None = None, *, zeros: Sequence[complex] | None = None) -> OneBlockProblem:
    """Validate ``R`` and ``N`` and prepare the data the solvers share.

    Parameters
    ----------
    R : SystemLike
        Stable proper rational.
    N : SystemLike, optional
        Stable rational whose right-half-plane zeros define ``b``.  Its outer
        part does not change ``gamma_h``.
    zeros : sequence of complex, optional
        The right-half-plane zeros directly, instead of ``N`` (conjugate pairs
        for complex zeros).

    Returns
    -------
    OneBlockProblem

    Raises
    ------
    InvalidSystemError
        For an unstable or improper ``R``, an unstable ``N``, zeros on the
        imaginary axis, non-conjugate complex zeros, or repeated zeros.
    """
    if isinstance(R, OneBlockProblem):
        return R
    r = as_rational(R, "R")
    if r.order and np.max(np.roots(r.den).real) >= 0:
        p = np.roots(r.den)
        raise InvalidSystemError(f"R must be stable; it has a pole at {p[np.argmax(p.real)]:.6g}")
    if (N is None) == (zeros is None):
        raise SynthError("give exactly one of N and zeros")
    if N is not None:
        zs = _rhp_zeros(N)
    else:
        zs = np.asarray(list(zeros), dtype=complex).ravel()
        if zs.size and (not np.all(np.isfinite(zs)) or np.min(zs.real) <= 0):
            raise InvalidSystemError(f"the zeros must be finite with positive real part, got {list(zs)}")
    q = np.poly(zs) if zs.size else np.ones(1)
    if zs.size and np.max(np.abs(q.imag)) > 1e-9 * np.max(np.abs(q)):
        raise InvalidSystemError("complex zeros must come in conjugate pairs")
    if zs.size > 1:
        dmin = min(abs(a - b) for i, a in enumerate(zs) for b in zs[i + 1:])
        if dmin <= 1e-8 * max(1.0, np.max(np.abs(zs))):
            raise InvalidSystemError("repeated right-half-plane zeros are not supported")
    A, B, C, d = _realize_stable(r.num, r.den, "R")
    n, k = A.shape[0], zs.size
    # Basis of H2 (-) b H2: poles at -z_i, made orthonormal.
    if k == 1 and zs[0].imag == 0:
        z = float(zs[0].real)
        Ab, Cb = np.array([[-z]]), np.array([[math.sqrt(2 * z)]])
        X1 = Cb[0, 0] * np.linalg.solve((z * np.eye(n) - A).T, C.T).T if n else np.zeros((1, 0))
        rz1 = float(np.polyval(r.num, z) / np.polyval(r.den, z))
        X2 = np.array([[rz1]])
        gamma0 = abs(rz1)
    elif k:
        qt = np.real(np.poly(-zs))
        Ab0 = np.zeros((k, k))
        Ab0[0, :] = -qt[1:]
        Ab0[1:, :-1] = np.eye(k - 1)
        Cb0 = np.zeros((1, k))
        Cb0[0, 0] = 1.0
        W = sla.solve_continuous_lyapunov(Ab0.T, -Cb0.T @ Cb0)
        L = np.linalg.cholesky(0.5 * (W + W.T))
        Li = np.linalg.inv(L)
        Ab = L.T @ Ab0 @ Li.T
        Cb = Cb0 @ Li.T
        X1 = sla.solve_sylvester(Ab.T, A, -Cb.T @ C) if n else np.zeros((k, 0))
        Acas = np.block([[A, B @ Cb], [np.zeros((k, n)), Ab]])
        Ccas = np.hstack([C, d * Cb])
        Xc = sla.solve_sylvester(Ab.T, Acas, -Cb.T @ Ccas)
        X2 = Xc[:, n:]
        gamma0 = float(np.linalg.norm(X2, 2))
    else:
        Ab, Cb = np.zeros((0, 0)), np.zeros((1, 0))
        X1, X2 = np.zeros((0, n)), np.zeros((0, 0))
        gamma0 = 0.0
    rz = np.polyval(r.num, zs) / np.polyval(r.den, zs) if k else np.zeros(0, complex)
    return OneBlockProblem(A, B, C, d, zs, Ab, Cb, X1, X2, gamma0, rz, r.num, r.den)


def gamma_zero(R: SystemLike, N: SystemLike | None = None, *, zeros=None) -> float:
    """``gamma_0 = inf_Q ||R - N Q||_inf`` (no delay): the norm of ``R`` compressed to ``H2 (-) b H2``.

    For one zero ``z`` this is ``|R(z)|``; the paper's weight makes it 0.
    """
    return one_block_problem(R, N, zeros=zeros).gamma0


# --------------------------------------------------------------------------- exact solver


def det_m(problem: OneBlockProblem, sigma: float, h: float) -> float:
    """``det M(sigma, h)`` evaluated directly (for plots and checks; may overflow for large ``h``)."""
    P = one_block_problem(problem) if not isinstance(problem, OneBlockProblem) else problem
    n = P.order
    Phi = sla.expm(h * P.hamiltonian(sigma))
    return float(np.linalg.det(Phi[n:, n:] - P.kap(sigma) @ Phi[:n, n:]))


def _spectrum(P: OneBlockProblem, sigma: float):
    """``(H, eigenvalues, eigenvectors)`` of ``H(sigma)``."""
    Hm = P.hamiltonian(sigma)
    lam, V = np.linalg.eig(Hm)
    return Hm, lam, V


def _first_root(P: OneBlockProblem, sigma: float, h_cap: float = math.inf, xtol: float = 1e-14, spectrum=None,
                max_steps: int = 2_000_000):
    """First ``h > 0`` with ``det M(sigma, h) = 0``, or ``inf`` if none up to ``h_cap``.

    Returns ``(h, evaluations)``.
    """
    n = P.order
    if n == 0:
        return math.inf, 0
    Hm, lam, V = spectrum if spectrum is not None else _spectrum(P, sigma)
    G = np.hstack([-P.kap(sigma), np.eye(n)])  # M = G Phi [0; I]
    rho = float(np.max(np.abs(lam)))
    step = 0.5 / max(rho, 1e-12)
    if not math.isinf(h_cap):
        step = min(step, h_cap / 8.0)
    # expm(t H) Y through the eigen-decomposition when it is well conditioned (a few small products
    # per evaluation), otherwise through Padé-13 scaling and squaring.
    spectral = np.linalg.cond(V) < 1e6
    Vi = np.linalg.inv(V) if spectral else None

    def prop(t, Y):
        if spectral:
            return ((V * np.exp(lam * t)) @ (Vi @ Y)).real
        return _expm(t * Hm) @ Y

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
            return h1, evals
        if f1 * f_prev < 0:
            Y0, s0, sc = Y, s, abs(f_prev)
            cnt = [0]

            def f(hh):
                cnt[0] += 1
                return s0 * float(np.linalg.det(G @ prop(hh - h0, Y0))) / sc

            try:
                root = brentq(f, h0, h1, xtol=xtol * max(1.0, h1), rtol=4 * np.finfo(float).eps, maxiter=200)
                return float(root), evals + cnt[0]
            except ValueError:
                # the refinement does not see the sign change (round-off at a double root): go on scanning
                pass
        if h1 > h_cap:
            return math.inf, evals
        Y, s, f_prev, h0 = Qm, s1, f1, h1
    if max_steps < 2_000_000:
        return math.inf, evals
    raise SolverError("h_max scan did not terminate (step too small for the dynamics)")


@dataclass(frozen=True)
class HmaxResult:
    """Maximal tolerable delay at a level.

    Attributes
    ----------
    h_max : float
        Seconds.  ``0.0`` when infeasible, ``inf`` when unbounded.
    level : float
        The threshold ``L`` in ``gamma_h < L`` (the paper's small-gain bound is 1).
    status : str
        ``"ok"``, ``"infeasible"`` (``L <= max(|R(inf)|, gamma_0)``: no ``h > 0``),
        ``"unbounded"`` (``||R||_inf < L``: every delay) or ``"capped"`` (no root
        up to the requested ``h_cap``; ``h_max >= h_cap``).
    reason : str
        A sentence explaining the status.
    method : str
        ``"exact"``, ``"pade"`` or ``"convex"``.
    gamma0 : float
        ``gamma_h`` at ``h = 0``.
    feedthrough : float
        ``|R(inf)|``, the essential norm for ``h > 0``.
    evaluations : int
        Matrix-function evaluations (exact) or solves (cross-checks).
    details : dict
        Method-specific extras (Padé order, basis size, ...).
    """

    h_max: float
    level: float
    status: str
    reason: str
    method: str
    gamma0: float
    feedthrough: float
    evaluations: int = 0
    details: dict = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        return self.status != "infeasible"

    def to_dict(self) -> dict:
        return {
            "h_max": self.h_max,
            "level": self.level,
            "status": self.status,
            "reason": self.reason,
            "method": self.method,
            "gamma0": self.gamma0,
            "feedthrough": self.feedthrough,
            "evaluations": self.evaluations,
            "details": dict(self.details),
        }


@dataclass(frozen=True)
class GammaResult:
    """``gamma_h`` for one delay.

    Attributes
    ----------
    gamma : float
        ``inf_Q ||R - e^{-hs} N Q||_inf``.
    h : float
        Delay (s).
    method : str
        ``"exact"``, ``"pade"`` or ``"convex"`` (the last is an upper bound).
    gamma0 : float
        Value at ``h = 0``.
    status : str
        ``"ok"``; ``"upper_bound"`` for the convex method.
    details : dict
        Method-specific extras.
    """

    gamma: float
    h: float
    method: str
    gamma0: float
    status: str = "ok"
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"gamma": self.gamma, "h": self.h, "method": self.method, "gamma0": self.gamma0,
                "status": self.status, "details": dict(self.details)}


def _check_level(level: float) -> float:
    return positive(level, "level")


def _check_h(h: float) -> float:
    return nonnegative(h, "delay h")


def _status(P: OneBlockProblem, level: float):
    """``(status, reason, spectrum)``; status ``None`` when a finite first root exists."""
    if level <= abs(P.D) * (1 + 1e-14):
        return ("infeasible", f"level {level:.6g} <= |R(inf)| = {abs(P.D):.6g}: gamma_h >= |R(inf)| for every h > 0",
                None)
    if level <= P.gamma0 * (1 + 1e-14):
        what = f"|R(z)| = {P.gamma0:.6g}" if P.zeros.size == 1 else f"gamma_0 = {P.gamma0:.6g}"
        return ("infeasible", f"{what} >= level {level:.6g}: the condition fails already at h = 0", None)
    spec = _spectrum(P, level) if P.order else None
    if spec is None or not _has_imaginary(spec[1]):
        return ("unbounded", f"||R||_inf = {P.r_norm:.6g} <= level {level:.6g}: Q = 0 works for every delay", None)
    return (None, "", spec)


def h_max(
    R: SystemLike | OneBlockProblem,
    N: SystemLike | None = None,
    level: float = 1.0,
    *,
    zeros=None,
    method: str = "exact",
    **options: Any,
) -> HmaxResult:
    """Maximal delay ``h_max(level) = sup {h : gamma_h < level}``.

    Parameters
    ----------
    R : SystemLike or OneBlockProblem
        Stable rational ``R`` (or a prepared :class:`OneBlockProblem`, then
        ``N`` and ``zeros`` are ignored).
    N : SystemLike, optional
        The factor whose right-half-plane zeros matter (or give ``zeros``).
    level : float
        Threshold ``L > 0`` (1 for the small-gain condition; the paper's
        printed numbers match 0.95, see DESIGN 2.3).
    method : {"exact", "pade", "convex"}
        ``"exact"``: first root in ``h`` of ``det M(level, h)`` (sign scan +
        brentq; no bisection on gamma).  ``"pade"``: brentq on ``h`` of the
        Padé-Nehari ``gamma_h`` (option ``order``, default 8).  ``"convex"``:
        bisection on ``h`` of the convex upper bound (a lower bound on
        ``h_max``; options ``basis``, ``pole``, ``grid``, ``xtol``; slow).

    Returns
    -------
    HmaxResult
        ``h_max = 0`` with status ``"infeasible"`` when ``level <= max(|R(inf)|,
        gamma_0)`` (e.g. a weight with ``|R(z)| >= level``), never ``inf``
        there; ``inf`` with status ``"unbounded"`` only when ``||R||_inf < level``.

    Raises
    ------
    SynthError
        For ``level <= 0`` or an unknown method; InvalidSystemError for bad systems.
    """
    level = _check_level(level)
    if method not in METHODS:
        raise SynthError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    P = R if isinstance(R, OneBlockProblem) else one_block_problem(R, N, zeros=zeros)
    st = _status(P, level)
    base = dict(level=level, method=method, gamma0=P.gamma0, feedthrough=abs(P.D))
    spec = st[2]
    if st[0] is not None:
        hm = 0.0 if st[0] == "infeasible" else math.inf
        return HmaxResult(h_max=hm, status=st[0], reason=st[1], **base)
    if method == "exact":
        cap = float(options.get("h_cap", math.inf))
        root, ev = _first_root(P, level, h_cap=cap, xtol=options.get("xtol", 1e-14), spectrum=spec,
                               max_steps=int(options.get("max_steps", 2_000_000)))
        if math.isinf(root):
            if math.isfinite(cap) or "max_steps" in options:
                return HmaxResult(h_max=cap, status="capped", reason=f"no root of det M up to h_cap = {cap:g} s "
                                  "(or within the step budget)",
                                  evaluations=ev, **base)
            raise SolverError("no root of det M found although ||R||_inf > level")
        return HmaxResult(h_max=root, status="ok", reason="first root of det M(level, h)", evaluations=ev, **base)
    if method == "pade":
        order = int(options.get("order", 8))
        xtol = float(options.get("xtol", 1e-12))
        count = [0]

        def f(h):
            count[0] += 1
            return pade_gamma(P, h, order=order).gamma - level

        lo, hi = 0.0, float(options.get("h_guess", 0.05))
        while f(hi) < 0:
            lo, hi = hi, 2 * hi
            if hi > 1e4:
                raise SolverError("Padé-Nehari gamma_h stays below the level up to h = 1e4")
        root = brentq(f, lo, hi, xtol=xtol)
        return HmaxResult(h_max=float(root), status="ok", reason=f"Padé-{order} Nehari, brentq on h",
                          evaluations=count[0], details={"order": order}, **base)
    # convex: lower bound on h_max from the upper bound on gamma_h
    xtol = float(options.pop("xtol", 2e-4))
    lo = 0.0
    hi = float(options.pop("h_hi", 0.0)) or _first_root(P, level)[0] * 1.2  # exact root only brackets
    count = 0
    while hi - lo > xtol:
        mid = 0.5 * (lo + hi)
        count += 1
        if convex_gamma(P, mid, **options).gamma < level:
            lo = mid
        else:
            hi = mid
    return HmaxResult(h_max=lo, status="ok", reason="bisection on the convex upper bound (a lower bound on h_max)",
                      evaluations=count, details=dict(options), **base)


def gamma_h(
    R: SystemLike | OneBlockProblem,
    N: SystemLike | None = None,
    h: float = 0.0,
    *,
    zeros=None,
    method: str = "exact",
    **options: Any,
) -> GammaResult:
    """``gamma_h = inf_Q ||R - e^{-hs} N Q||_inf`` for one delay.

    Parameters
    ----------
    R, N, zeros
        As in :func:`h_max`.
    h : float
        Delay ``>= 0`` (s).
    method : {"exact", "pade", "convex"}
        ``"exact"``: the largest ``sigma`` with ``det M(sigma, h) = 0``, found
        as the root of the increasing function ``sigma -> h_max(sigma) - h``.
        ``"pade"``: Padé-Nehari (option ``order``, default 8).  ``"convex"``:
        upper bound (options ``basis``, ``pole``, ``grid``).

    Returns
    -------
    GammaResult
    """
    h = _check_h(h)
    if method not in METHODS:
        raise SynthError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    P = R if isinstance(R, OneBlockProblem) else one_block_problem(R, N, zeros=zeros)
    if method == "pade":
        return pade_gamma(P, h, **options)
    if method == "convex":
        return convex_gamma(P, h, **options)
    if h == 0.0:
        return GammaResult(P.gamma0, 0.0, "exact", P.gamma0)
    lo = P.floor
    hi = P.r_norm
    if hi <= lo * (1 + 1e-13):
        return GammaResult(hi, h, "exact", P.gamma0, details={"note": "||R||_inf equals the floor"})
    cap = 2.0 * h
    count = [0]

    def F(sig):
        count[0] += 1
        r, _ = _first_root(P, sig, h_cap=cap)
        return min(r, cap) - h

    # bracket: start in the middle and move towards the floor (singular values accumulate at |D|,
    # where the Hamiltonian degenerates, so the floor itself is never evaluated)
    b = hi * (1 - 1e-13)
    if F(b) <= 0:
        return GammaResult(hi, h, "exact", P.gamma0, details={"note": "at ||R||_inf"})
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
        return GammaResult(lo, h, "exact", P.gamma0, details={"note": "at the floor max(|D|, gamma0)"})
    sig = brentq(F, a, b, xtol=1e-15, rtol=8 * np.finfo(float).eps, maxiter=300)
    return GammaResult(float(sig), h, "exact", P.gamma0, details={"evaluations": count[0]})


# --------------------------------------------------------------------------- eigen-data for the optimal Q


@dataclass(frozen=True, eq=False)
class BoundaryData:
    """Solution of the boundary-value problem at ``(sigma, h)``: what the optimal Q is built from.

    At ``sigma = gamma_h`` the kernel vector ``p0`` of ``M`` gives the Schmidt
    pair of the Hankel/Sarason operator: ``x(t), p(t)`` on ``[0, h]`` from
    ``[x; p](t) = expm(t H) [0; p0]``, input ``f(t) = (D C x + sigma B^T p) / g2``
    on ``[0, h]``, and for ``t >= h`` the tail ``f(t) = Cb expm(Ab (t - h)) c``.

    Attributes
    ----------
    sigma, h : float
    A, B, C, D
        Realization of ``R`` (the one the Hamiltonian uses).
    H : numpy.ndarray
        ``H(sigma)``, ``2n x 2n``.
    Phi : numpy.ndarray
        ``expm(h H)``; blocks via :attr:`Phi11`, :attr:`Phi12`, :attr:`Phi21`, :attr:`Phi22`.
    Kap : numpy.ndarray
        Terminal coupling ``p(h) = Kap x(h)``.
    M : numpy.ndarray
        ``Phi22 - Kap Phi12``.
    p0 : numpy.ndarray
        Unit vector minimizing ``|M p0|`` (the kernel at ``sigma = gamma_h``).
    residual : float
        ``sigma_min(M) / sigma_max(M)`` (about 1e-15 at a true singular value).
    xh : numpy.ndarray
        ``x(h) = Phi12 p0``.
    c : numpy.ndarray
        Tail coefficients in the orthonormal ``Ab, Cb`` basis,
        ``c = (sigma^2 I - X2^T X2)^{-1} X2^T X1 xh``.
    Ab, Cb : numpy.ndarray
        Basis of ``H2 (-) b H2``.
    g2 : float
        ``sigma^2 - D^2``.
    single_zero : dict or None
        For one real zero ``z``: ``z``, ``Rz`` (R(z)), ``kappa = 2 z sigma /
        (sigma^2 - Rz^2)``, ``Zi = (zI - A)^{-1}``, ``d = kappa C Zi xh``,
        ``c = Rz d / sigma`` and ``c_prime = sigma d`` in DESIGN 2.3's
        normalization (tail ``c e^{-hs}/(s+z)``).
    """

    sigma: float
    h: float
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    H: np.ndarray
    Phi: np.ndarray
    Kap: np.ndarray
    M: np.ndarray
    p0: np.ndarray
    residual: float
    xh: np.ndarray
    c: np.ndarray
    Ab: np.ndarray
    Cb: np.ndarray
    g2: float
    single_zero: dict | None

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def Phi11(self):
        return self.Phi[: self.n, : self.n]

    @property
    def Phi12(self):
        return self.Phi[: self.n, self.n:]

    @property
    def Phi21(self):
        return self.Phi[self.n:, : self.n]

    @property
    def Phi22(self):
        return self.Phi[self.n:, self.n:]


def boundary_data(R: SystemLike | OneBlockProblem, N: SystemLike | None = None, h: float = 0.0, *,
                  zeros=None, sigma: float | None = None) -> BoundaryData:
    """Eigen-data of ``M(sigma, h)`` for building the optimal ``Q`` (issue 4).

    Parameters
    ----------
    R, N, zeros
        As in :func:`h_max`.
    h : float
        Delay (s), ``> 0``.
    sigma : float, optional
        Level; default ``gamma_h`` (exact), where ``M`` is singular.

    Returns
    -------
    BoundaryData
    """
    h = _check_h(h)
    P = R if isinstance(R, OneBlockProblem) else one_block_problem(R, N, zeros=zeros)
    if sigma is None:
        sigma = gamma_h(P, h=h).gamma
    n = P.order
    Hm = P.hamiltonian(sigma)
    Phi = sla.expm(h * Hm)
    Kap = P.kap(sigma)
    M = Phi[n:, n:] - Kap @ Phi[:n, n:]
    U, s, Vt = np.linalg.svd(M)
    p0 = Vt[-1].copy()
    xh = Phi[:n, n:] @ p0
    k = P.X1.shape[0]
    if k:
        S = sigma * sigma * np.eye(k) - P.X2.T @ P.X2
        c = np.linalg.solve(S, P.X2.T @ (P.X1 @ xh))
    else:
        c = np.zeros(0)
    single = None
    if P.zeros.size == 1:
        z = float(P.zeros[0].real)
        Rz = float(P.r_at_zeros[0].real)
        kappa = 2 * z * sigma / (sigma * sigma - Rz * Rz)
        Zi = np.linalg.inv(z * np.eye(n) - P.A)
        d = float(kappa * (P.C @ Zi @ xh)[0])
        single = {"z": z, "Rz": Rz, "kappa": kappa, "Zi": Zi, "d": d, "c": Rz * d / sigma, "c_prime": sigma * d}
    return BoundaryData(float(sigma), h, P.A, P.B, P.C, P.D, Hm, Phi, Kap, M, p0,
                        float(s[-1] / s[0]) if s[0] > 0 else 0.0, xh, c, P.Ab, P.Cb,
                        sigma * sigma - P.D * P.D, single)


# --------------------------------------------------------------------------- Padé-Nehari


def _pade_coeffs(order: int) -> np.ndarray:
    """Coefficients ``c_k`` (ascending) of ``P(x)`` with ``e^{-x} ~ P(-x)/P(x)``."""
    n = order
    return np.array([math.factorial(2 * n - k) * math.factorial(n) /
                     (math.factorial(2 * n) * math.factorial(k) * math.factorial(n - k)) for k in range(n + 1)])


def pade_gamma(R: SystemLike | OneBlockProblem, h: float, *, N: SystemLike | None = None, zeros=None,
               order: int = 8) -> GammaResult:
    """``gamma_h`` with ``e^{-hs}`` replaced by its diagonal Padé approximant of ``order``.

    The approximant ``P(-hs)/P(hs)`` is all-pass, so ``m_n = pade b`` is
    inner and ``inf_Q ||R - m_n Q||`` is the Hankel norm of the antistable part
    of ``R / m_n`` (Nehari).  Independent of the Hamiltonian machinery.
    """
    h = _check_h(h)
    order = int(order)
    if order < 1:
        raise SynthError(f"Padé order must be >= 1, got {order}")
    P = R if isinstance(R, OneBlockProblem) else one_block_problem(R, N, zeros=zeros)
    # 1/m_n = [prod (s + conj z_i) / (s - z_i)] * [P(hs) / P(-hs)]   (signs are unimodular)
    if h > 0:
        c = _pade_coeffs(order)[::-1]  # descending in x
        cm = c * np.array([(-1.0) ** (order - j) for j in range(order + 1)])  # P(-x), descending
        # in x = h s: realize P(x)/P(-x), then scale to s
        numx, denx = c / cm[0], cm / cm[0]
        Ax, Bx, Cx, dx = _companion(numx, denx)
        Am, Bm, Cm, dm = Ax / h, Bx / h, Cx, dx
    else:
        Am, Bm, Cm, dm = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), 1.0
    if P.zeros.size:
        qn = np.real(np.poly(-np.conj(P.zeros)))
        qd = np.real(np.poly(P.zeros))
        A2, B2, C2, d2 = _companion(qn, qd)
        # series: first 1/b, then the Padé factor
        Am, Bm, Cm, dm = (np.block([[A2, np.zeros((A2.shape[0], Am.shape[0]))], [Bm @ C2, Am]]),
                          np.vstack([B2, Bm * d2]), np.hstack([dm * C2, Cm]), dm * d2)
    if Am.shape[0] == 0:
        return GammaResult(0.0, h, "pade", P.gamma0, details={"order": order})
    # balance the antistable factor for conditioning
    Mb = np.block([[Am, Bm], [Cm, np.zeros((1, 1))]])
    _, (sca, _) = sla.matrix_balance(Mb, permute=False, separate=True)
    sx = sca[:-1] / sca[-1]
    Am = Am * sx[None, :] / sx[:, None]
    Bm = Bm / sx[:, None]
    Cm = Cm * sx[None, :]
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
    return GammaResult(g, h, "pade", P.gamma0, details={"order": order})


# --------------------------------------------------------------------------- convex upper bound


def convex_gamma(R: SystemLike | OneBlockProblem, h: float, *, N: SystemLike | None = None, zeros=None,
                 basis: int = 40, pole: float | None = None, grid: int = 2000, w_max: float | None = None,
                 check_grid: int = 40000) -> GammaResult:
    """Upper bound on ``gamma_h`` by convex optimization (cvxpy + Clarabel).

    ``Qt = No Q`` is searched in the span of ``1`` and the Laguerre functions
    ``sqrt(2a)/(s+a) ((s-a)/(s+a))^j``, ``j < basis - 1``, minimizing ``t``
    with ``|R(jw) - e^{-jwh} b(jw) Qt(jw)| <= t`` on a frequency grid and the
    high-frequency limit ``|R(inf)| + |Qt(inf)| <= t``.  The returned value is
    the peak of the error of that ``Qt`` over a much finer grid (``check_grid``
    points), which is an upper bound on ``gamma_h`` because ``Qt / No`` is
    admissible in the infimum (``No`` outer).

    Parameters
    ----------
    basis : int
        Number of basis functions (the constant included).
    pole : float, optional
        Laguerre pole ``a`` (rad/s); default ``max(2/h, 2 max|pole of R|)``.
    grid : int
        Frequencies in the SOCP.
    w_max : float, optional
        Largest grid frequency; default ``max(200/h, 50 a)``.
    """
    import cvxpy as cp

    h = _check_h(h)
    P = R if isinstance(R, OneBlockProblem) else one_block_problem(R, N, zeros=zeros)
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
    return GammaResult(peak, h, "convex", P.gamma0, status="upper_bound",
                       details={"basis": basis, "pole": a, "grid": grid, "grid_value": float(t.value),
                                "q": qv.tolist()})


def min_sensitivity(plant: SystemLike, **kwargs):
    """Nevanlinna-Pick optimum of ``||S||_inf`` over all stabilizing controllers.

    Re-exported from :func:`synth.sensitivity_bound.min_sensitivity` (Pick-matrix
    SDP in cvxpy + Clarabel), where the parameters are documented.
    """
    from .sensitivity_bound import min_sensitivity as _min_sensitivity

    return _min_sensitivity(plant, **kwargs)
