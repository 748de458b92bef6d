"""Closed-form first and second derivatives of the NLP's grid rows.

Every grid row of :mod:`synth.design.nlp` (delay, sensitivity, roll-off and
guard rows) is one value of::

    r_i(x, tau) = |alpha_i + G_i C(j w_i; x) e^{-j rho_i tau}|^2

with ``C = N/D`` the core controller (``N, D`` polynomials in ``s`` whose
coefficients ``a(x), b(x)`` come from the parameterization), ``G_i`` the
numeric plant-times-fixed-factor response at ``w_i``, ``alpha_i`` 1 (``|1 + ...|``)
or 0 (``|L|``) and ``rho_i = w_i theta_i`` the phase rate of a delay row (0
for the others).  Writing ``E = alpha + e C``, ``e = G e^{-j rho tau}``::

    grad r        = 2 Re(conj(E) grad E)
    hess r        = 2 Re(conj(grad E) grad E^T) + 2 Re(conj(E) hess E)
    grad_x C      = (grad N - C grad D) / D
    hess_xx C     = (hess N - C hess D) / D - (grad D grad C^T + grad C grad D^T) / D

with ``grad N = P Ja`` (``P`` the powers of ``s`` at the row, ``Ja`` the
coefficient Jacobian, the same at every frequency) and ``hess N = sum_k P_k
hess a_k``.  The tuning goals' grid rows are sums of logarithms of such
magnitudes (:class:`LogRows`).  The multiplier-weighted sum over the rows then needs one small
matrix product per term instead of one automatic-differentiation sweep per
row and Hessian colour, which is where IPOPT spent most of its time
(:class:`GridHessian`, :class:`GridJacobian` are CasADi callbacks that the
NLP's Lagrangian Hessian and constraint Jacobian call).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["CoefficientDerivatives", "GridHessian", "GridJacobian", "GridRows",
           "LogRows", "grid_callbacks", "grid_hessian", "grid_jacobian", "grid_values"]


@dataclass(frozen=True, kw_only=True, eq=False)
class GridRows:
    """Rows ``|alpha + G C(jw) e^{-j rho tau}|^2`` (possibly of several plants).

    Attributes
    ----------
    w : numpy.ndarray
        Row frequencies (normalized rad/s).
    rate : numpy.ndarray
        Phase rates ``rho = w theta`` of the delay rows (0 elsewhere).
    G : numpy.ndarray
        ``P(jw) F(jw)`` at the rows (complex).
    alpha : numpy.ndarray
        1 for ``|1 + L ...|`` rows, 0 for ``|L|`` rows.
    """

    w: np.ndarray
    rate: np.ndarray
    G: np.ndarray
    alpha: np.ndarray

    @property
    def size(self) -> int:
        return len(self.w)

    @staticmethod
    def concatenate(parts: list[GridRows]) -> GridRows:
        """The rows of ``parts`` one after the other.

        Parameters
        ----------
        parts : list of GridRows
            The pieces.
        """
        return GridRows(w=np.concatenate([p.w for p in parts]), rate=np.concatenate([p.rate for p in parts]),
                        G=np.concatenate([p.G for p in parts]), alpha=np.concatenate([p.alpha for p in parts]))


class CoefficientDerivatives:
    """The core's coefficients ``a(x), b(x)`` with their Jacobians and Hessians (one CasADi SX function).

    Parameters
    ----------
    num, den : list
        The core's numerator and denominator coefficients (CasADi SX in ``x``, highest power first).
    x : casadi.SX
        The parameter symbol.
    """

    def __init__(self, num, den, x):
        a = ca.vertcat(*[ca.SX(c) for c in num])
        b = ca.vertcat(*[ca.SX(c) for c in den])
        n = x.shape[0]
        self.n, self.ma, self.mb = n, a.shape[0], b.shape[0]
        ha = [ca.densify(ca.hessian(a[k], x)[0]) for k in range(self.ma)]
        hb = [ca.densify(ca.hessian(b[k], x)[0]) for k in range(self.mb)]
        self.fun = ca.Function("coefficient_derivatives", [x],
                               [ca.densify(a), ca.densify(b), ca.densify(ca.jacobian(a, x)), ca.densify(ca.jacobian(b, x)),
                                ca.vertcat(*[ca.vec(h) for h in ha]), ca.vertcat(*[ca.vec(h) for h in hb])])

    def __call__(self, xv: np.ndarray):
        """``(a, b, Ja, Jb, Ha, Hb)`` at ``xv`` (``Ha[k]`` the Hessian of ``a_k``).

        Parameters
        ----------
        xv : numpy.ndarray
            The parameters.
        """
        return self.unpack([np.asarray(v, float).ravel(order="F") for v in self.fun(np.asarray(xv, float))])

    def unpack(self, flat):
        """``(a, b, Ja, Jb, Ha, Hb)`` from the flat (column-major) outputs of :attr:`fun`.

        Parameters
        ----------
        flat : sequence of numpy.ndarray
            The six outputs, each flattened in column-major order.
        """
        n, ma, mb = self.n, self.ma, self.mb
        a, b, ja, jb, ha, hb = flat
        # each Hessian is symmetric: row or column order alike
        return (a, b, ja.reshape(ma, n, order="F"), jb.reshape(mb, n, order="F"), ha.reshape(ma, n, n),
                hb.reshape(mb, n, n))


@dataclass(frozen=True, kw_only=True, eq=False)
class LogRows:
    """Rows ``sum_t sign_t ln |alpha_t + G_t C(jw)|^2`` (+ a constant): the bounds of the tuning goals.

    ``ln |W N_X|^2 - ln |D_X|^2`` with ``N_X`` one of ``1, L = G C, K = F C``
    and ``D_X`` one of ``1 + L, 1``: one or two terms, each a :class:`GridRows`
    of the same length.  With ``q_t`` the terms, ``grad r = sum_t sign_t grad q_t / q_t``
    and ``hess r = sum_t sign_t (hess q_t / q_t - grad q_t grad q_t^T / q_t^2)``.

    Attributes
    ----------
    terms : tuple of (GridRows, float)
        The terms and their signs.
    offset : numpy.ndarray or None
        The constant of every row (``ln |W(jw)|^2``; ``None``: 0).
    """

    terms: tuple
    offset: np.ndarray | None = None

    @property
    def size(self) -> int:
        return self.terms[0][0].size


class _Precomputed:
    """Row constants of a list of pieces (:class:`GridRows`, :class:`LogRows`) and the last first-order terms.

    The pieces' magnitude terms ``q_c`` ("components") are stacked; each
    belongs to one output row ``out[c]`` with sign ``sign[c]``, in logarithm
    (``log[c]``) or not.  IPOPT asks for the Jacobian and the Hessian at the
    same point: the first-order terms of the last point are kept and reused.
    """

    def __init__(self, pieces, ma: int, mb: int):
        comps, out, sign, log, offset = [], [], [], [], []
        m = 0
        for piece in pieces:
            constant = getattr(piece, "offset", None)
            offset.append(np.zeros(piece.size) if constant is None else np.asarray(constant, float))
            terms = [(piece, 1.0)] if isinstance(piece, GridRows) else list(piece.terms)
            for rows, sg in terms:
                comps.append(rows)
                out.append(np.arange(m, m + rows.size))
                sign.append(np.full(rows.size, float(sg)))
                log.append(np.full(rows.size, isinstance(piece, LogRows)))
            m += piece.size
        rows = GridRows.concatenate(comps) if comps else GridRows(w=np.zeros(0), rate=np.zeros(0), G=np.zeros(0, complex),
                                                                    alpha=np.zeros(0))
        self.size = m
        self.offset = np.concatenate(offset) if offset else np.zeros(0)
        self.out = np.concatenate(out) if out else np.zeros(0, int)
        self.sign = np.concatenate(sign) if sign else np.zeros(0)
        self.log = np.concatenate(log) if log else np.zeros(0, bool)
        self.plain = not self.log.any() and np.array_equal(self.out, np.arange(m))
        s = 1j * np.asarray(rows.w, float)
        self.P = s[:, None] ** np.arange(ma - 1, -1, -1)[None, :]
        self.Q = s[:, None] ** np.arange(mb - 1, -1, -1)[None, :]
        self.rate = np.asarray(rows.rate, float)
        self.G = np.asarray(rows.G, complex)
        self.alpha = np.asarray(rows.alpha, float)
        # the output rows that depend on tau (delay rows): the tau column's structural nonzeros
        self.tau_rows = np.unique(self.out[self.rate != 0]).astype(int)
        self._key, self._terms = None, None

    def first_order(self, key: bytes, derivs, tau: float):
        """:func:`_first_order` at the point ``key`` identifies (recomputed only when it changes)."""
        if key != self._key:
            # copies: ``derivs`` may view CasADi's work buffers, which later calls overwrite
            self._key, self._terms = key, _first_order(tuple(np.array(d) for d in derivs), self, tau)
        return self._terms

    def factors(self, q) -> np.ndarray:
        """``d r_out / d q_c``: the sign, divided by ``q_c`` for a logarithm row."""
        if self.plain:
            return self.sign
        return np.where(self.log, self.sign / q, self.sign)

    def gather(self, values: np.ndarray) -> np.ndarray:
        """Sum the components' ``values`` (first axis) into the output rows."""
        if self.plain:
            return values
        total = np.zeros((self.size,) + values.shape[1:])
        np.add.at(total, self.out, values)
        return total


class _Terms:
    """The first-order terms at one point, and the multiplier-free pieces of the Hessian."""

    __slots__ = (
        "B",
        "C",
        "D",
        "E",
        "cE_rate",
        "cEeC_D",
        "cEe_D",
        "dC",
        "dD",
        "dEx",
        "ha",
        "hb",
        "jq",
        "n",
        "q",
        "tau_tau",
    )


def _first_order(derivs, pre: _Precomputed, tau) -> _Terms:
    a, b, ja, jb, ha, hb = derivs
    t = _Terms()
    n = t.n = ja.shape[1]
    t.ha, t.hb = ha.reshape(len(ha), n * n), hb.reshape(len(hb), n * n)
    N, D = pre.P @ a, pre.Q @ b
    C = N / D
    dD = pre.Q @ jb
    dC = (pre.P @ ja - C[:, None] * dD) / D[:, None]
    e = pre.G * np.exp(-1j * pre.rate * tau)
    Lp = e * C
    E = pre.alpha + Lp
    dEx = e[:, None] * dC
    dEt = -1j * pre.rate * Lp
    cE = np.conj(E)
    t.D, t.C, t.dD, t.dC, t.E, t.dEx = D, C, dD, dC, E, dEx
    t.q = E.real ** 2 + E.imag ** 2
    # grad q = 2 Re(conj(E) grad E) with respect to (x, tau)
    t.jq = 2.0 * np.column_stack([(cE[:, None] * dEx).real, (cE * dEt).real])
    A = np.column_stack([dEx, dEt])
    t.B = np.concatenate([A.real, A.imag])
    t.cEe_D = cE * e / D
    t.cEeC_D = -t.cEe_D * C
    t.cE_rate = -1j * pre.rate * cE
    t.tau_tau = (cE * (-(pre.rate ** 2)) * Lp).real
    return t


def _as_pieces(rows) -> list:
    return [rows] if isinstance(rows, (GridRows, LogRows)) else list(rows)


def _values(terms, pre: _Precomputed) -> np.ndarray:
    q = terms.q
    return (q if pre.plain else pre.gather(pre.sign * np.where(pre.log, np.log(q), q))) + pre.offset


def grid_values(coef: CoefficientDerivatives, rows, xv, tau: float) -> np.ndarray:
    """The row values.

    Parameters
    ----------
    coef : CoefficientDerivatives
        The core's coefficients.
    rows : GridRows, LogRows or sequence of them
        The rows.
    xv : numpy.ndarray
        The parameters.
    tau : float
        The delay variable.
    """
    pre = _Precomputed(_as_pieces(rows), coef.ma, coef.mb)
    return _values(_first_order(coef(xv), pre, float(tau)), pre)


def _jacobian(terms, pre) -> np.ndarray:
    return terms.jq if pre.plain else pre.gather(pre.factors(terms.q)[:, None] * terms.jq)


def _hessian(terms, pre, lam) -> np.ndarray:
    t, n = terms, terms.n
    lam_out = np.asarray(lam, float)
    lam_c = lam_out if pre.plain else lam_out[pre.out]
    # sum_c w_c hess q_c with w_c = lam_out(c) d r / d q_c
    w = lam_c * pre.factors(t.q)
    # Gauss-Newton part 2 Re(A^H diag(w) A), A = [grad_x E, d E / d tau], B = [Re A; Im A]
    H = 2.0 * ((t.B.T * np.concatenate([w, w])) @ t.B)
    # second-order part 2 Re(conj(E) hess E); hess_xx E = e hess C (hess C: module docstring)
    wa, wb = (w * t.cEe_D) @ pre.P, (w * t.cEeC_D) @ pre.Q
    cross = ((t.dD.T * (w * t.cEe_D)) @ t.dC).real
    H[:n, :n] += 2.0 * ((wa @ t.ha + wb @ t.hb).real.reshape(n, n) - cross - cross.T)
    if pre.tau_rows.size:
        # d2 E / dx dtau = -j rho grad_x E, d2 E / dtau2 = -rho^2 e C
        hxt = 2.0 * ((w * t.cE_rate) @ t.dEx).real
        H[:n, n] += hxt
        H[n, :n] += hxt
        H[n, n] += 2.0 * (w @ t.tau_tau)
    if not pre.plain and pre.log.any():
        # logarithm rows: - sign grad q grad q^T / q^2
        k = np.where(pre.log, lam_c * pre.sign / t.q ** 2, 0.0)
        H -= (t.jq.T * k) @ t.jq
    return H


def grid_jacobian(coef: CoefficientDerivatives, rows, xv, tau: float) -> np.ndarray:
    """The rows' Jacobian with respect to ``(x, tau)`` (rows x ``n + 1``).

    Parameters
    ----------
    coef : CoefficientDerivatives
        The core's coefficients.
    rows : GridRows, LogRows or sequence of them
        The rows.
    xv : numpy.ndarray
        The parameters.
    tau : float
        The delay variable.
    """
    pre = _Precomputed(_as_pieces(rows), coef.ma, coef.mb)
    return _jacobian(_first_order(coef(xv), pre, float(tau)), pre)


def grid_hessian(coef: CoefficientDerivatives, rows, xv, tau: float, lam) -> np.ndarray:
    """``sum_i lam_i hess r_i`` with respect to ``(x, tau)`` (dense, symmetric, ``n + 1`` square).

    Parameters
    ----------
    coef : CoefficientDerivatives
        The core's coefficients.
    rows : GridRows, LogRows or sequence of them
        The rows.
    xv : numpy.ndarray
        The parameters.
    tau : float
        The delay variable.
    lam : numpy.ndarray
        One weight per row (IPOPT's multipliers).
    """
    pre = _Precomputed(_as_pieces(rows), coef.ma, coef.mb)
    return _hessian(_first_order(coef(xv), pre, float(tau)), pre, np.asarray(lam, float))


class _GridCallback(ca.Callback):
    """Shared plumbing: inputs ``(tau, [lam,] a, b, Ja, Jb, Ha, Hb)`` read from CasADi's buffers."""

    def __init__(self, name: str, coef: CoefficientDerivatives, rows, weighted: bool, pre: _Precomputed | None):
        ca.Callback.__init__(self)
        self._pre = _Precomputed(_as_pieces(rows), coef.ma, coef.mb) if pre is None else pre
        self._coef, self._m, self._weighted = coef, self._pre.size, weighted
        self.construct(name, {})

    def get_n_in(self):
        return 8 if self._weighted else 7

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        head = [1, self._m] if self._weighted else [1]
        return ca.Sparsity.dense([*head, *[self._coef.fun.numel_out(k) for k in range(6)]][i], 1)

    def has_eval_buffer(self):
        return True

    def _terms(self, arg):
        """The first-order terms at the point of CasADi's buffers, and the row weights."""
        flat = [np.frombuffer(v, dtype=np.float64) for v in arg]
        point = [flat[0], *flat[(2 if self._weighted else 1):]]
        terms = self._pre.first_order(b"".join(v.tobytes() for v in point), self._coef.unpack(point[1:]),
                                      float(point[0][0]))
        return terms, flat[1] if self._weighted else None

    def at(self, xs, tau, *lam):
        """Evaluate at ``x, tau`` (and the row weights ``lam`` for the Hessian).

        Parameters
        ----------
        xs, tau : casadi.MX or numpy.ndarray
            The parameters and the delay variable.
        *lam : casadi.MX or numpy.ndarray
            The row weights (Hessian only).
        """
        return self(tau, *lam, *[ca.vec(v) for v in self._coef.fun(xs)])


class GridHessian(_GridCallback):
    """CasADi callback ``(x, tau, lam) -> sum_i lam_i hess r_i`` (``n + 1`` square, dense).

    Parameters
    ----------
    coef : CoefficientDerivatives
        The core's coefficients.
    rows : GridRows, LogRows or sequence of them
        The rows (fixed for the callback's life).
    pre : _Precomputed, optional
        Row constants shared with another callback of the same rows (see :func:`grid_callbacks`).
    """

    def __init__(self, coef: CoefficientDerivatives, rows, pre: _Precomputed | None = None):
        super().__init__("grid_hessian", coef, rows, True, pre)

    def get_sparsity_out(self, i):
        """CasADi protocol: the output's sparsity (dense).

        Parameters
        ----------
        i : int
            The output.
        """
        n = self._coef.n
        if self._pre.tau_rows.size:
            return ca.Sparsity.dense(n + 1, n + 1)
        # no delay row: tau does not enter (the structure automatic differentiation gives)
        return ca.Sparsity.triplet(n + 1, n + 1, [i for _ in range(n) for i in range(n)],
                                   [j for j in range(n) for _ in range(n)])

    def eval_buffer(self, arg, res):
        """CasADi protocol: evaluate from the input buffers into the output buffers.

        Parameters
        ----------
        arg, res : list of memoryview
            CasADi's input and output buffers (``None`` for an output not asked for).
        """
        with np.errstate(all="ignore"):  # an infinite or undefined value goes to IPOPT, as CasADi's AD would
            terms, lam = self._terms(arg)
            H = _hessian(terms, self._pre, lam)
        n = self._coef.n
        np.frombuffer(res[0], dtype=np.float64)[:] = (H if self._pre.tau_rows.size else H[:n, :n]).ravel(order="F")
        return 0


class GridJacobian(_GridCallback):
    """CasADi callback ``(x, tau) -> (r, d r / d(x, tau))`` (the row values, rows x ``n + 1`` dense).

    Parameters
    ----------
    coef : CoefficientDerivatives
        The core's coefficients.
    rows : GridRows, LogRows or sequence of them
        The rows (fixed for the callback's life).
    pre : _Precomputed, optional
        Row constants shared with another callback of the same rows (see :func:`grid_callbacks`).
    """

    def __init__(self, coef: CoefficientDerivatives, rows, pre: _Precomputed | None = None):
        super().__init__("grid_jacobian", coef, rows, False, pre)

    def get_n_out(self):
        return 2

    def get_sparsity_out(self, i):
        """CasADi protocol: the output's sparsity (dense).

        Parameters
        ----------
        i : int
            The output.
        """
        if i == 0:
            return ca.Sparsity.dense(self._m, 1)
        # dense in x; the tau column only on the delay rows (the structure automatic differentiation gives)
        n, m, tau_rows = self._coef.n, self._m, self._pre.tau_rows.tolist()
        return ca.Sparsity.triplet(m, n + 1, [i for _ in range(n) for i in range(m)] + tau_rows,
                                   [j for j in range(n) for _ in range(m)] + [n] * len(tau_rows))

    def eval_buffer(self, arg, res):
        """CasADi protocol: evaluate from the input buffers into the output buffers.

        Parameters
        ----------
        arg, res : list of memoryview
            CasADi's input and output buffers (``None`` for an output not asked for).
        """
        n = self._coef.n
        with np.errstate(all="ignore"):  # an infinite or undefined value goes to IPOPT, as CasADi's AD would
            terms, _ = self._terms(arg)
            if res[0] is not None:
                np.frombuffer(res[0], dtype=np.float64)[:] = _values(terms, self._pre)
            if res[1] is not None:
                J = _jacobian(terms, self._pre)
                np.frombuffer(res[1], dtype=np.float64)[:] = np.concatenate([J[:, :n].ravel(order="F"),
                                                                              J[self._pre.tau_rows, n]])
        return 0


def grid_callbacks(coef: CoefficientDerivatives, rows) -> tuple[GridJacobian, GridHessian]:
    """The Jacobian and Hessian callbacks of ``rows``, sharing their first-order terms.

    Parameters
    ----------
    coef : CoefficientDerivatives
        The core's coefficients.
    rows : GridRows, LogRows or sequence of them
        The rows.
    """
    pre = _Precomputed(_as_pieces(rows), coef.ma, coef.mb)
    return GridJacobian(coef, rows, pre), GridHessian(coef, rows, pre)
