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
co-state ``p`` of a realization ``R = D + C (sI - A)^{-1} B`` (docs/theory/gamma_h.md,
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
Zi^T C^T C Zi`` with ``Zi = (zI - A)^{-1}``, exactly docs/theory/gamma_h.md.  Here
``gamma_0 = ||X2||_2`` (``|R(z)|`` for one zero) and ``|D| = |R(inf)|`` is the
essential norm for ``h > 0``: if ``L <= max(|D|, gamma_0)`` no ``h > 0`` works
and ``h_max = 0`` (status ``INFEASIBLE``); if ``||R||_inf < L`` every ``h``
works (``Q = 0``) and ``h_max = inf`` (status ``UNBOUNDED``).

Modules
-------
``problem``   :class:`OneBlockProblem`, :func:`one_block_problem`, :func:`gamma_zero`
``results``   :class:`HmaxResult`, :class:`GammaResult`
``exact``     ``det M``, its first root in ``h`` (sign scan + brentq), exact ``h_max`` and ``gamma_h``
``pade``      the Padé-Nehari cross-check
``convex``    the convex (SOCP) upper bound
``boundary``  :class:`BoundaryData`, :func:`boundary_data` for the optimal Q
``solve``     :func:`h_max` and :func:`gamma_h` with ``method=`` and their options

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
docs/theory/optimal_controller.md (``kappa``, ``Zi``, ``d``, ``c``, ``c'``).

References
----------
D. Sarason, "Generalized interpolation in H-infinity", Trans. AMS 127 (1967).
K. Zhou and P. P. Khargonekar, "On the weighted sensitivity minimization
problem for delay systems", Systems & Control Letters 8 (1987).
C. Foias, H. Özbay and A. Tannenbaum, Robust Control of Infinite Dimensional
Systems, LNCIS 209, Springer (1996).
"""

from __future__ import annotations

from ..core.norms import hinf_norm
from .boundary import BoundaryData, boundary_data
from .convex import convex_gamma
from .exact import det_m
from .pade import pade_gamma
from .problem import OneBlockProblem, gamma_zero, one_block_problem
from .results import GammaResult, HmaxResult
from .solve import METHODS, gamma_h, h_max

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
]
