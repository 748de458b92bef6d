"""Eigen-data of ``M(sigma, h)`` at ``sigma = gamma_h``: what the optimal ``Q`` is built from."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg as sla

from ..checks import nonnegative
from ..lti import SystemLike
from .exact import exact_gamma
from .problem import OneBlockProblem, one_block_problem

__all__ = ["BoundaryData", "boundary_data"]


@dataclass(frozen=True, eq=False, kw_only=True)
class BoundaryData:
    """Solution of the boundary-value problem at ``(sigma, h)``.

    At ``sigma = gamma_h`` the kernel vector ``p0`` of ``M`` gives the Schmidt
    pair of the Hankel/Sarason operator: ``x(t), p(t)`` on ``[0, h]`` from
    ``[x; p](t) = expm(t H) [0; p0]``, input ``f(t) = (D C x + sigma B^T p) / g2``
    on ``[0, h]``, and for ``t >= h`` the tail ``f(t) = Cb expm(Ab (t - h)) c``.

    Attributes
    ----------
    sigma, h : float
        Level and delay.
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
        ``c = Rz d / sigma`` and ``c_prime = sigma d`` in docs/theory/optimal_controller.md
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
        """States of the realization of ``R``."""
        return self.A.shape[0]

    @property
    def Phi11(self):
        """Upper-left ``n x n`` block of ``Phi``."""
        return self.Phi[: self.n, : self.n]

    @property
    def Phi12(self):
        """Upper-right block of ``Phi``."""
        return self.Phi[: self.n, self.n:]

    @property
    def Phi21(self):
        """Lower-left block of ``Phi``."""
        return self.Phi[self.n:, : self.n]

    @property
    def Phi22(self):
        """Lower-right block of ``Phi``."""
        return self.Phi[self.n:, self.n:]


def boundary_data(R: SystemLike | OneBlockProblem, h: float, *, N: SystemLike | None = None,
                  zeros: Sequence[complex] | None = None, sigma: float | None = None) -> BoundaryData:
    """Eigen-data of ``M(sigma, h)`` for building the optimal ``Q``.

    Parameters
    ----------
    R : SystemLike or OneBlockProblem
        Stable rational ``R`` (or a prepared problem; then ``N`` and ``zeros`` are ignored).
    h : float
        Delay (s), ``> 0``.
    N : SystemLike, optional
        The factor whose right-half-plane zeros matter (or give ``zeros``).
    zeros : sequence of complex, optional
        The right-half-plane zeros directly.
    sigma : float, optional
        Level; default ``gamma_h`` (exact), where ``M`` is singular.

    Returns
    -------
    BoundaryData
    """
    h = nonnegative(h, "delay h")
    P = one_block_problem(R, N, zeros=zeros)
    if sigma is None:
        sigma = exact_gamma(P, h).gamma
    n = P.order
    Hm = P.hamiltonian(sigma)
    Phi = sla.expm(h * Hm)
    Kap = P.kap(sigma)
    M = Phi[n:, n:] - Kap @ Phi[:n, n:]
    _, s, Vt = np.linalg.svd(M)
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
    return BoundaryData(sigma=float(sigma), h=h, A=P.A, B=P.B, C=P.C, D=P.D, H=Hm, Phi=Phi, Kap=Kap, M=M, p0=p0,
                        residual=float(s[-1] / s[0]) if s[0] > 0 else 0.0, xh=xh, c=c, Ab=P.Ab, Cb=P.Cb,
                        g2=sigma * sigma - P.D * P.D, single_zero=single)
