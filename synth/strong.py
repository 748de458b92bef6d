"""The paper's strong-stabilization construction (Section 2, eqs. 2-4 and 10-12).

For the plant ``P = ko (s-z)(s+z) / ((s-p1)(s-p2)(s+p1)(s+p2))`` the controller
is taken as (eq. 2) ::

    C(s) = (s+p1)(s+p2) / (ko (s+z)(eps s+1)) * Co(s),

so that ``P C = Po Co`` with the core plant ``Po = (s-z) / ((s-p1)(s-p2)(eps s+1))``
(eq. 3).  With the coprime factors ``N = (s-z)/((s+p1)(s+p2)(eps s+1))`` and
``D = (s-p1)(s-p2)/((s+p1)(s+p2))`` and a weight ``Wo`` that is stable with a
stable inverse, ``R = 1 - Wo D`` and ``Co = Q / Wo`` is strongly stabilizing
whenever ``||R - N Q||_inf < 1`` (eq. 4), and through a delay ``h`` whenever
``||R - e^{-hs} N Q||_inf < 1`` (eq. 6).  The paper's weight (eqs. 10-12) ::

    Wo = (s+a)/(s+b),  b = 1 + 20 e^{-1.7 z},
    a = (z+b)(z+p1)(z+p2)/((z-p1)(z-p2)) - z

makes ``R(z) = 0``, hence ``gamma_0 = 0`` (docs/theory/plant.md#the-papers-construction).

Functions take numbers and return :class:`control.TransferFunction` objects;
:class:`StrongProblem` bundles everything and hands the one-block problem to
:mod:`synth.hinf`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np

from .core.display import Display
from .core.exact import hurwitz_polynomial
from . import hinf
from .errors import InvalidSystemError, NotStronglyStabilizableError
from .lti import SystemLike, as_rational, coeffs_to_lists
from .plants import DEFAULT_P1, DEFAULT_P2

__all__ = [
    "Weight",
    "CoprimeFactors",
    "StrongProblem",
    "check_zero",
    "paper_weight",
    "first_order_weight",
    "validate_weight",
    "core_plant",
    "coprime_factors",
    "residual",
    "strong_problem",
    "gamma_zero",
    "residual_coeffs",
    "core_controller",
    "controller",
]

DEFAULT_EPS = 1e-3


def _num(name: str, v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise InvalidSystemError(f"{name} must be a number, got {v!r}") from None
    if not math.isfinite(f):
        raise InvalidSystemError(f"{name} must be finite, got {v!r}")
    return f


def check_zero(z: float, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2) -> tuple[float, float, float]:
    """Validate ``(z, p1, p2)`` for the paper's family and return them as floats.

    Parameters
    ----------
    z : float
        The plant's right-half-plane zero (1/s); must be positive, off the poles and outside
        ``[p1, p2]``.
    p1, p2 : float
        The plant's unstable poles (1/s), ``0 < p1 < p2`` (default: the paper's 2.24 and 6.101).

    Raises
    ------
    InvalidSystemError
        For non-finite values, ``not 0 < p1 < p2``, ``z <= 0`` or ``z`` on a pole.
    NotStronglyStabilizableError
        For ``p1 < z < p2`` (parity interlacing fails: no stable controller exists).
    """
    z, p1, p2 = _num("z", z), _num("p1", p1), _num("p2", p2)
    if not 0 < p1 < p2:
        raise InvalidSystemError(f"the poles need 0 < p1 < p2, got p1 = {p1:g}, p2 = {p2:g}")
    if z <= 0:
        raise InvalidSystemError(f"the zero z must be positive (the right-half-plane zero), got z = {z:g}")
    for pname, p in (("p1", p1), ("p2", p2)):
        if abs(z - p) <= 1e-12 * p:
            raise InvalidSystemError(f"z = {z:g} equals the pole {pname} = {p:g}: the zero cancels the pole")
    if p1 < z < p2:
        raise NotStronglyStabilizableError(
            f"z = {z:g} lies between the poles p1 = {p1:g} and p2 = {p2:g}: parity interlacing fails, "
            "no stable controller stabilizes the plant (need 0 < z < p1 or z > p2)"
        )
    return z, p1, p2


@dataclass(frozen=True, eq=False)
class Weight(Display):
    """A weight ``Wo = num/den``, stable with a stable inverse (validated on construction).

    Attributes
    ----------
    num, den : numpy.ndarray
        Coefficients, highest power first (``den`` monic, same degree as ``num``).
    label : str
        How the weight was made (``"paper eqs. 10-12"``, ``"(s+A)/(s+B)"``, ...).
    params : dict
        The parameters it was made from (``a``, ``b`` for first-order weights).
    """

    _headline = ("label", "order", "params")

    num: np.ndarray
    den: np.ndarray
    label: str = "user"
    params: dict = field(default_factory=dict)

    def __post_init__(self):
        _validate_coeffs(self.num, self.den)

    @property
    def order(self) -> int:
        return len(self.den) - 1

    @property
    def tf(self) -> control.TransferFunction:
        return control.tf(self.num, self.den)

    def __call__(self, s):
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def to_dict(self) -> dict:
        out = coeffs_to_lists((self.num, self.den))
        out.update({"label": self.label, "params": dict(self.params)})
        return out


def _validate_coeffs(num: np.ndarray, den: np.ndarray) -> None:
    if len(num) != len(den):
        raise InvalidSystemError(
            f"the weight Wo must be biproper (stable inverse needs deg num = deg den), "
            f"got degrees {len(num) - 1} and {len(den) - 1}"
        )
    if num[0] == 0:
        raise InvalidSystemError("the weight Wo has a zero leading numerator coefficient (not biproper)")
    poles = np.roots(den) if len(den) > 1 else np.zeros(0)
    zeros = np.roots(num) if len(num) > 1 else np.zeros(0)
    if not hurwitz_polynomial(den):
        p = poles[np.argmax(poles.real)]
        raise InvalidSystemError(f"the weight Wo is unstable: pole at s = {p.real:.6g}{p.imag:+.6g}j")
    if not hurwitz_polynomial(num):
        q = zeros[np.argmax(zeros.real)]
        raise InvalidSystemError(
            f"the weight Wo is not minimum phase (its inverse is unstable): zero at s = {q.real:.6g}{q.imag:+.6g}j"
        )


def validate_weight(Wo: SystemLike | Weight, label: str = "user") -> Weight:
    """Check that ``Wo`` and ``1/Wo`` are in H-inf and return it as a :class:`Weight`.

    Parameters
    ----------
    Wo : SystemLike or Weight
        The weight: a transfer function (or anything :func:`synth.lti.as_rational` accepts),
        biproper, stable and minimum phase; a :class:`Weight` is returned unchanged.
    label : str
        Label stored in the returned :class:`Weight` (how it was made).

    Raises
    ------
    InvalidSystemError
        If ``Wo`` is improper or strictly proper, unstable, or not minimum phase.
    """
    if isinstance(Wo, Weight):
        return Wo
    r = as_rational(Wo, "weight Wo")
    if r.relative_degree > 0:
        raise InvalidSystemError(
            f"the weight Wo is strictly proper (relative degree {r.relative_degree}): "
            "its inverse is improper, so 1/Wo is not in H-inf"
        )
    num = np.concatenate([np.zeros(len(r.den) - len(r.num)), r.num])
    return Weight(num, r.den.copy(), label)


def first_order_weight(a: float, b: float, k: float = 1.0) -> Weight:
    """``Wo = k (s + a) / (s + b)`` (``a, b > 0``, ``k != 0``).

    Parameters
    ----------
    a : float
        Zero of the weight at ``s = -a`` (1/s), ``> 0``.
    b : float
        Pole of the weight at ``s = -b`` (1/s), ``> 0``.
    k : float
        Gain, nonzero.
    """
    a, b, k = _num("a", a), _num("b", b), _num("k", k)
    if k == 0:
        raise InvalidSystemError("the weight gain k must not be zero")
    label = "(s+A)/(s+B)" if k == 1.0 else "k (s+A)/(s+B)"
    return Weight(np.array([k, k * a]), np.array([1.0, b]), label, {"a": a, "b": b, "k": k})


def paper_weight(z: float, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2) -> Weight:
    """The paper's first-order weight, eqs. (10)-(12); it makes ``R(z) = 0``.

    ``b = 1 + 20 e^{-1.7 z}``, ``a = (z+b)(z+p1)(z+p2)/((z-p1)(z-p2)) - z``.

    Parameters
    ----------
    z : float
        The plant's right-half-plane zero (1/s), ``0 < z < p1`` or ``z > p2``.
    p1, p2 : float
        The plant's unstable poles (1/s), ``0 < p1 < p2`` (default: the paper's 2.24 and 6.101).
    """
    z, p1, p2 = check_zero(z, p1, p2)
    b = 1.0 + 20.0 * math.exp(-1.7 * z)
    a = (z + b) * (z + p1) * (z + p2) / ((z - p1) * (z - p2)) - z
    w = first_order_weight(a, b)
    return Weight(w.num, w.den, "paper eqs. 10-12", {"a": a, "b": b, "k": 1.0})


def _factor_polys(z: float, p1: float, p2: float, eps: float):
    plus = np.polymul([1.0, p1], [1.0, p2])
    minus = np.polymul([1.0, -p1], [1.0, -p2])
    return plus, minus, np.array([eps, 1.0])


def core_plant(z: float, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2, eps: float = DEFAULT_EPS) -> control.TransferFunction:
    """``Po = (s - z) / ((s - p1)(s - p2)(eps s + 1))`` (eq. 3).

    Parameters
    ----------
    z : float
        The plant's right-half-plane zero (1/s), ``0 < z < p1`` or ``z > p2``.
    p1, p2 : float
        The plant's unstable poles (1/s), ``0 < p1 < p2`` (default: the paper's 2.24 and 6.101).
    eps : float
        Roll-off time constant (s) of the factor ``1 / (eps s + 1)`` of eq. (3), ``> 0``.
    """
    z, p1, p2 = check_zero(z, p1, p2)
    eps = _check_eps(eps)
    _, minus, lag = _factor_polys(z, p1, p2, eps)
    return control.tf([1.0, -z], np.polymul(minus, lag))


@dataclass(frozen=True)
class CoprimeFactors:
    """``Po = N / D`` with ``N, D`` stable (the paper's choice).

    Attributes
    ----------
    N : control.TransferFunction
        ``(s - z) / ((s + p1)(s + p2)(eps s + 1))``.
    D : control.TransferFunction
        ``(s - p1)(s - p2) / ((s + p1)(s + p2))``.
    """

    N: control.TransferFunction
    D: control.TransferFunction


def _check_eps(eps: float) -> float:
    eps = _num("eps", eps)
    if eps <= 0:
        raise InvalidSystemError(f"eps must be positive (the roll-off pole at -1/eps), got {eps:g}")
    return eps


def coprime_factors(z: float, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2, eps: float = DEFAULT_EPS) -> CoprimeFactors:
    """The coprime factors ``N`` and ``D`` of the core plant.

    Parameters
    ----------
    z : float
        The plant's right-half-plane zero (1/s), ``0 < z < p1`` or ``z > p2``.
    p1, p2 : float
        The plant's unstable poles (1/s), ``0 < p1 < p2`` (default: the paper's 2.24 and 6.101).
    eps : float
        Roll-off time constant (s) of the factor ``1 / (eps s + 1)`` of eq. (3), ``> 0``.
    """
    z, p1, p2 = check_zero(z, p1, p2)
    eps = _check_eps(eps)
    plus, minus, lag = _factor_polys(z, p1, p2, eps)
    return CoprimeFactors(control.tf([1.0, -z], np.polymul(plus, lag)), control.tf(minus, plus))


def residual_coeffs(w: Weight, p1: float, p2: float) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients ``(num, den)`` of ``R = 1 - Wo (s-p1)(s-p2)/((s+p1)(s+p2))`` (no validation).

    Parameters
    ----------
    w : Weight
        A validated weight ``Wo``.
    p1, p2 : float
        The plant's unstable poles.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
    """
    plus = np.polymul([1.0, p1], [1.0, p2])
    minus = np.polymul([1.0, -p1], [1.0, -p2])
    den = np.polymul(w.den, plus)
    num = np.polysub(den, np.polymul(w.num, minus))
    return num, den


def residual(Wo: SystemLike | Weight, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2) -> control.TransferFunction:
    """``R = 1 - Wo D`` with ``D = (s-p1)(s-p2)/((s+p1)(s+p2))``.

    Parameters
    ----------
    Wo : SystemLike or Weight
        The weight ``Wo``, validated by :func:`validate_weight`.
    p1, p2 : float
        The plant's unstable poles (1/s), ``0 < p1 < p2`` (default: the paper's 2.24 and 6.101).
    """
    w = validate_weight(Wo)
    p1, p2 = _num("p1", p1), _num("p2", p2)
    num, den = residual_coeffs(w, p1, p2)
    return control.tf(num, den)


@dataclass(frozen=True, eq=False)
class StrongProblem(Display):
    """The paper's construction for one zero and one weight.

    Attributes
    ----------
    z, p1, p2, ko, eps : float
        Plant data (eq. 1) and the roll-off parameter of eq. (2).
    weight : Weight
        ``Wo`` (validated).
    one_block : synth.hinf.OneBlockProblem
        ``inf_Q ||R - e^{-hs} N Q||`` prepared for :mod:`synth.hinf`.
    """

    _headline = ("z", "ko", "eps", "weight")

    z: float
    p1: float
    p2: float
    ko: float
    eps: float
    weight: Weight
    one_block: hinf.OneBlockProblem

    @property
    def Po(self) -> control.TransferFunction:
        return core_plant(self.z, self.p1, self.p2, self.eps)

    @property
    def factors(self) -> CoprimeFactors:
        return coprime_factors(self.z, self.p1, self.p2, self.eps)

    @property
    def N(self) -> control.TransferFunction:
        return self.factors.N

    @property
    def D(self) -> control.TransferFunction:
        return self.factors.D

    @property
    def Wo(self) -> control.TransferFunction:
        return self.weight.tf

    @property
    def R(self) -> control.TransferFunction:
        return control.tf(self.one_block.r_num, self.one_block.r_den)

    @property
    def gamma0(self) -> float:
        """``inf_Q ||R - N Q||_inf = |R(z)|`` (0 for the paper's weight)."""
        return self.one_block.gamma0

    @property
    def r_at_z(self) -> float:
        return float(self.one_block.r_at_zeros[0].real)

    def h_max(self, level: float = 1.0, method: str = "exact", **options) -> hinf.HmaxResult:
        """Maximal delay ``sup {h : gamma_h < level}`` (see :func:`synth.hinf.h_max`).

        Parameters
        ----------
        level : float
            Threshold ``L > 0``.
        method : {"exact", "pade", "convex"}
            Solver.
        **options
            The method's options (:data:`synth.hinf.solve.H_MAX_OPTIONS`); unknown ones raise.
        """
        return hinf.h_max(self.one_block, level=level, method=method, **options)

    def gamma_h(self, h: float, method: str = "exact", **options) -> hinf.GammaResult:
        """``gamma_h`` (see :func:`synth.hinf.gamma_h`).

        Parameters
        ----------
        h : float
            Delay ``>= 0`` (s).
        method : {"exact", "pade", "convex"}
            Solver.
        **options
            The method's options (:data:`synth.hinf.solve.GAMMA_OPTIONS`); unknown ones raise.
        """
        return hinf.gamma_h(self.one_block, h=h, method=method, **options)

    def core_controller(self, Q: SystemLike) -> control.TransferFunction:
        """``Co = Q / Wo``.

        Parameters
        ----------
        Q : SystemLike
            The free parameter ``Q`` of the one-block problem (stable; may be improper).
        """
        return core_controller(Q, self.weight)

    def controller(self, Q: SystemLike) -> control.TransferFunction:
        """The full controller of eq. (2) for this ``Q``: ``C = (s+p1)(s+p2)/(ko (s+z)(eps s+1)) Q/Wo``.

        Parameters
        ----------
        Q : SystemLike
            The free parameter ``Q`` of the one-block problem (stable; may be improper).
        """
        return controller(self.core_controller(Q), self.z, self.p1, self.p2, self.ko, self.eps)

    def to_dict(self) -> dict:
        return {
            "z": self.z, "p1": self.p1, "p2": self.p2, "ko": self.ko, "eps": self.eps,
            "weight": self.weight.to_dict(),
            "R": coeffs_to_lists((self.one_block.r_num, self.one_block.r_den)),
            "R_at_z": self.r_at_z,
            "gamma0": self.gamma0,
        }


def strong_problem(
    z: float,
    p1: float = DEFAULT_P1,
    p2: float = DEFAULT_P2,
    weight: SystemLike | Weight | None = None,
    ko: float = 1.0,
    eps: float = DEFAULT_EPS,
) -> StrongProblem:
    """Build the paper's construction for zero ``z`` (default weight: eqs. 10-12).

    Parameters
    ----------
    z, p1, p2 : float
        Zero and poles of eq. (1); ``0 < z < p1`` or ``z > p2``.
    weight : SystemLike or Weight, optional
        ``Wo``, stable with a stable inverse; default :func:`paper_weight`.
    ko : float
        Plant gain (only the controller of eq. 2 depends on it).
    eps : float
        Roll-off of eq. (2); ``gamma_h`` does not depend on it.

    Raises
    ------
    InvalidSystemError, NotStronglyStabilizableError
        See :func:`check_zero` and :func:`validate_weight`.
    """
    z, p1, p2 = check_zero(z, p1, p2)
    ko = _num("ko", ko)
    if ko == 0:
        raise InvalidSystemError("the plant gain ko must not be zero")
    eps = _check_eps(eps)
    w = paper_weight(z, p1, p2) if weight is None else validate_weight(weight)
    num, den = residual_coeffs(w, p1, p2)
    ob = hinf.one_block_problem((num, den), zeros=[z])
    return StrongProblem(z, p1, p2, ko, eps, w, ob)


def gamma_zero(z: float, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2,
               weight: SystemLike | Weight | None = None) -> float:
    """``gamma_0 = inf_Q ||R - N Q||_inf`` (eq. 4) ``= |R(z)|``; 0 for the paper's weight.

    Parameters
    ----------
    z : float
        The plant's right-half-plane zero.
    p1, p2 : float
        The plant's unstable poles.
    weight : SystemLike or Weight, optional
        ``Wo`` (default: the paper's weight, eqs. 10-12).

    Returns
    -------
    float
    """
    return strong_problem(z, p1, p2, weight).gamma0


def core_controller(Q: SystemLike, Wo: SystemLike | Weight) -> control.TransferFunction:
    """``Co = Q / Wo`` as a transfer function.

    Parameters
    ----------
    Q : SystemLike
        The free parameter ``Q`` of the one-block problem (stable; may be improper).
    Wo : SystemLike or Weight
        The weight ``Wo``, validated by :func:`validate_weight`.
    """
    w = validate_weight(Wo)
    q = as_rational(Q, "Q", allow_improper=True)
    return control.tf(np.polymul(q.num, w.den), np.polymul(q.den, w.num))


def controller(Co: SystemLike, z: float, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2, ko: float = 1.0,
               eps: float = DEFAULT_EPS) -> control.TransferFunction:
    """The controller of eq. (2): ``C = (s+p1)(s+p2) / (ko (s+z)(eps s+1)) Co``.

    Parameters
    ----------
    Co : SystemLike
        The core controller ``Co = Q / Wo`` (may be improper).
    z : float
        The plant's right-half-plane zero (1/s), ``0 < z < p1`` or ``z > p2``.
    p1, p2 : float
        The plant's unstable poles (1/s), ``0 < p1 < p2`` (default: the paper's 2.24 and 6.101).
    ko : float
        Plant gain of eq. (1), nonzero.
    eps : float
        Roll-off time constant (s) of the factor ``1 / (eps s + 1)`` of eq. (3), ``> 0``.
    """
    z, p1, p2 = check_zero(z, p1, p2)
    ko = _num("ko", ko)
    if ko == 0:
        raise InvalidSystemError("the plant gain ko must not be zero")
    eps = _check_eps(eps)
    c = as_rational(Co, "Co", allow_improper=True)
    plus = np.polymul([1.0, p1], [1.0, p2])
    den = ko * np.polymul(np.polymul([1.0, z], [eps, 1.0]), c.den)
    return control.tf(np.polymul(plus, c.num), den)
