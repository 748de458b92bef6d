"""The one-block problem ``inf_Q ||R - e^{-hs} N Q||_inf``: validated data shared by every solver."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import scipy.linalg as sla

from ..core.balance import balanced_truncation
from ..core.norms import bounded_real_hamiltonian, has_imaginary_axis_eigenvalues, hinf_norm
from ..core.realization import balance_diagonal, companion
from ..errors import InvalidSystemError, SynthError
from ..loop import is_stable
from ..lti import SystemLike, as_rational

__all__ = ["OneBlockProblem", "one_block_problem", "gamma_zero"]

_MINIMAL_RTOL = 1e-13  # Hankel singular values below this (relative) are numerically uncontrollable/unobservable


@dataclass(frozen=True, eq=False, kw_only=True)
class OneBlockProblem:
    """Prepared data of ``inf_Q ||R - e^{-hs} N Q||_inf``.

    Build one with :func:`one_block_problem`.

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
    r_num, r_den : numpy.ndarray
        Coefficients of ``R`` (for evaluation on the imaginary axis).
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
        """``||R||_inf`` (the limit of ``gamma_h`` as ``h -> inf``; computed on first use)."""
        return hinf_norm(self.A, self.B, self.C, self.D)[0]

    def exceeds(self, level: float) -> bool:
        """``||R||_inf > level`` (for ``level > |D|``): the Hamiltonian has imaginary-axis eigenvalues.

        Parameters
        ----------
        level : float
            A level above ``|D|``.
        """
        e = np.linalg.eigvals(self.hamiltonian(level)) if self.order else np.zeros(0)
        return has_imaginary_axis_eigenvalues(e)

    @property
    def order(self) -> int:
        """States of the realization of ``R``."""
        return self.A.shape[0]

    @property
    def floor(self) -> float:
        """``max(|D|, gamma0)``: no level at or below it is reachable for ``h > 0``."""
        return max(abs(self.D), self.gamma0)

    def R(self, s) -> np.ndarray:
        """Evaluate ``R`` at complex points ``s``.

        Parameters
        ----------
        s : array_like of complex
            Points.
        """
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.r_num, s) / np.polyval(self.r_den, s)

    def blaschke(self, s) -> np.ndarray:
        """Evaluate ``b(s) = prod (s - z_i) / (s + conj(z_i))``.

        Parameters
        ----------
        s : array_like of complex
            Points.
        """
        s = np.asarray(s, dtype=complex)
        out = np.ones_like(s)
        for z in self.zeros:
            out = out * (s - z) / (s + np.conj(z))
        return out

    def hamiltonian(self, sigma: float) -> np.ndarray:
        """``H(sigma)`` of the boundary-value problem (``2n x 2n``), the bounded-real Hamiltonian of ``R``.

        Parameters
        ----------
        sigma : float
            Level, ``> |D|``.
        """
        return bounded_real_hamiltonian(self.A, self.B, self.C, self.D, sigma)

    def kap(self, sigma: float) -> np.ndarray:
        """Terminal coupling ``Kap(sigma) = sigma X1^T (sigma^2 I - X2 X2^T)^{-1} X1``.

        Parameters
        ----------
        sigma : float
            Level, ``> gamma0``.
        """
        k = self.X1.shape[0]
        if k == 0:
            return np.zeros((self.order, self.order))
        S = sigma * sigma * np.eye(k) - self.X2 @ self.X2.T
        return sigma * self.X1.T @ np.linalg.solve(S, self.X1)

    def to_dict(self) -> dict:
        """Order, feedthrough, zeros, ``gamma0`` and ``||R||_inf`` as plain values."""
        return {
            "order": self.order,
            "feedthrough": self.D,
            "zeros": [[float(z.real), float(z.imag)] for z in self.zeros],
            "gamma0": self.gamma0,
            "r_norm": self.r_norm,
        }


def _realize_stable(num: np.ndarray, den: np.ndarray):
    """Balanced minimal realization ``(A, B, C, d)`` of a stable proper rational."""
    A, B, C, d = companion(num, den)
    if A.shape[0]:
        # diagonal scaling first, so that the Lyapunov solves see a tame matrix
        A, B, C = balance_diagonal(A, B, C)
        A, B, C, _ = balanced_truncation(A, B, C, rtol=_MINIMAL_RTOL)
    return A, B, C, float(d)


def _rhp_zeros(N: SystemLike) -> np.ndarray:
    rn = as_rational(N, "N")
    poles = rn.poles()
    if not is_stable(rn, "N"):  # exact on N's data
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


def one_block_problem(R: SystemLike | OneBlockProblem, N: SystemLike | None = None, *,
                      zeros: Sequence[complex] | None = None) -> OneBlockProblem:
    """Validate ``R`` and ``N`` and prepare the data the solvers share.

    Parameters
    ----------
    R : SystemLike or OneBlockProblem
        Stable proper rational (a prepared problem is returned as it is).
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
    SynthError
        When both or neither of ``N`` and ``zeros`` are given.
    """
    if isinstance(R, OneBlockProblem):
        return R
    r = as_rational(R, "R")
    if not is_stable(r, "R"):  # exact on R's data
        p = r.poles()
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
    A, B, C, d = _realize_stable(r.num, r.den)
    n, k = A.shape[0], zs.size
    # basis of H2 (-) b H2: poles at -z_i, made orthonormal
    if k == 1 and zs[0].imag == 0:
        z = float(zs[0].real)
        Ab, Cb = np.array([[-z]]), np.array([[math.sqrt(2 * z)]])
        X1 = Cb[0, 0] * np.linalg.solve((z * np.eye(n) - A).T, C.T).T if n else np.zeros((1, 0))
        rz1 = float(np.polyval(r.num, z) / np.polyval(r.den, z))
        X2 = np.array([[rz1]])
        gamma0 = abs(rz1)
    elif k:
        Ab0, _, _, _ = companion(np.zeros(1), np.real(np.poly(-zs)))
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
    return OneBlockProblem(A=A, B=B, C=C, D=d, zeros=zs, Ab=Ab, Cb=Cb, X1=X1, X2=X2, gamma0=gamma0,
                           r_at_zeros=rz, r_num=r.num, r_den=r.den)


def gamma_zero(R: SystemLike | OneBlockProblem, *, N: SystemLike | None = None,
               zeros: Sequence[complex] | None = None) -> float:
    """``gamma_0 = inf_Q ||R - N Q||_inf`` (no delay): the norm of ``R`` compressed to ``H2 (-) b H2``.

    For one zero ``z`` this is ``|R(z)|``; the paper's weight makes it 0.

    Parameters
    ----------
    R : SystemLike or OneBlockProblem
        Stable proper rational (or a prepared problem).
    N : SystemLike, optional
        As in :func:`one_block_problem`.
    zeros : sequence of complex, optional
        As in :func:`one_block_problem`.

    Returns
    -------
    float
    """
    return one_block_problem(R, N, zeros=zeros).gamma0
