"""The Padé controller: ``e^{-h(sI - H)}`` inside the optimal controller's formula made rational.

The diagonal matrix Padé approximant of degree ``k`` keeps the removable
singularities removable (``(sI-H)^{-1}(I - P_k)`` is rational with no poles at
the eigenvalues of ``H``); the order is ``6k + 8`` before cancellations.
"""

from __future__ import annotations

import control
import numpy as np

from ..core.realization import balance_diagonal, companion
from ..errors import SolverError, SynthError
from ..hinf.pade import pade_coefficients
from ..optimal import OptimalQ
from ..strong import DEFAULT_EPS
from .balred import minimal_realization

__all__ = ["DEFAULT_PADE", "pade_controller"]

DEFAULT_PADE = 3
"""Padé degree of the model that ``"balred"`` truncates."""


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

    Parameters
    ----------
    opt : OptimalQ
        The exact optimal Q / controller.
    k : int
        Padé degree, odd and ``>= 1``.
    tau : float
        Roll-off time constant of the target (required: ``C_opt`` is improper).
    alpha : float
        The auxiliary pole ``s + alpha`` that makes ``(s + alpha) f`` invertible.

    Returns
    -------
    control.StateSpace

    Raises
    ------
    SynthError
        For an even or non-positive degree or ``tau=None``.
    SolverError
        When the Padé ``f`` has a vanishing high-frequency gain.
    """
    if k < 1 or k % 2 == 0:
        raise SynthError(f"Padé degree must be odd and >= 1, got {k}: an even-degree approximant of e^{{-x}} "
                         "tends to +1 at infinity, which cancels the 1/s decay of f and makes Qm improper")
    bd = opt.boundary
    P = opt.problem
    h = opt.h
    n = bd.n
    Pk = pade_coefficients(k)[::-1]  # P(x), descending
    Pm = Pk * np.array([(-1.0) ** (k - j) for j in range(k + 1)])  # P(-x)
    # t(y) in x = h y:  (P(x) - P(-x)) / (x P(x)) * h ; the numerator is odd, divide by x exactly
    diff = np.polysub(Pk, Pm)
    tnum, rem = np.polydiv(diff, [1.0, 0.0])
    # scale to y: x = h y -> polynomials in y
    sc = lambda p: p * h ** np.arange(len(p) - 1, -1, -1)  # noqa: E731
    tn_y = sc(tnum) * h  # t(y) = h * tnum(hy)/P(hy)
    td_y = sc(Pk)
    At, Bt, Ct, _ = companion(tn_y, td_y)  # t_k is strictly proper
    At, Bt, Ct = balance_diagonal(At, Bt, Ct)
    m2 = 2 * n
    row = np.hstack([bd.D * bd.C.ravel(), opt.gamma * bd.B.ravel()]) / bd.g2
    v = np.concatenate([np.zeros(n), bd.p0])
    Af = np.kron(np.eye(k), bd.H) + np.kron(At, np.eye(m2))
    Bf = np.kron(Bt, v.reshape(-1, 1))
    Cf = np.kron(Ct, row.reshape(1, -1))
    fsys = control.ss(Af, Bf, Cf, np.zeros((1, 1)))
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
    return minimal_realization(sys)
