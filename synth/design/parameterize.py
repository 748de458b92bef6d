"""Parameterizations of stable controllers: a vector ``x`` to ``C(s)``, symbolically.

Every parameterization writes the controller as

    C(s) = F(s) * n(s; x) / d(s; x)

where ``F`` is a fixed, numeric factor (``1`` except for the paper's
structure) and ``n / d`` is the *core*, whose coefficients are CasADi
expressions of the decision vector ``x``.  The denominator ``d`` is a product
of factors with positive coefficients by construction, so every ``x`` inside
the bounds gives a stable controller:

* ``(s / w)^2 + 2 zeta (s / w) + 1`` with ``w = w0 exp(x_i)`` and
  ``zeta = exp(x_j)`` (a complex pair, or two real poles when ``zeta > 1``);
* ``s / (w0 exp(x_i)) + 1`` (one real pole).

Factors are normalized to unit DC gain and the numerator is written in the
scaled variable ``s / w0`` (``w0`` is the plant's characteristic frequency,
the geometric mean of its pole and zero magnitudes), so the entries of ``x``
are of order one for controllers such as the paper's ``C3`` whose raw
coefficients span six decades.

Structures
----------
``general``  order ``k``: ``k // 2`` quadratic factors and one first-order
             factor when ``k`` is odd; numerator of degree ``k`` (proper) or
             ``k - 1`` (strictly proper), coefficients free.
``paper``    eq. (2) of the paper: ``F = D_-(s) / (ko N_-(s) (eps s + 1)^r)``
             (``D_-``, ``N_-`` the plant's monic stable pole and zero
             polynomials; ``r`` makes ``F`` proper) times a general stable
             ``Co`` of order ``k``.  For the acrobot plant this is exactly
             ``(s+p1)(s+p2) / (ko (s+z)(eps s+1)) Co``.
``pid``      ``kp + ki / (s + a) + kd s / (Tf s + 1)`` with ``a, Tf > 0``: a
             PID whose integrator is a slow stable pole (a pole at 0 is not a
             stable controller) and whose derivative is rolled off; order 2.
``leadlag``  ``K prod_i (a_i s / w0 + 1) / (s / (w0 exp(u_i)) + 1)``,
             ``k`` real stable poles, real zeros of either sign.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import control
import numpy as np

from ..core import scaling
from ..core.polynomials import cancel_common_roots
from ..errors import InvalidSystemError
from ..lti import Rational, SystemLike, as_rational
from .scaling import structural_rational
from .settings import STRUCTURES

__all__ = [
    "Parameterization",
    "make_parameterization",
    "STRUCTURES",
    "characteristic_frequency",
    "cancel_common_roots",
    "poly_mul",
]


# Bounds of the log parameters (relative to w0).
_LOG_W = (math.log(1e-3), math.log(1e5))      # pole frequency / w0
_LOG_ZETA = (math.log(0.03), math.log(200.0))  # damping of a quadratic factor


# ----------------------------------------------------------------------------
# small polynomial helpers (lists of scalars, highest power first; work for SX)
# ----------------------------------------------------------------------------

def poly_mul(a, b):
    """Product of two polynomials given as lists, highest power first (entries may be CasADi symbols).

    Parameters
    ----------
    a, b : sequence
        Coefficients (numbers or CasADi expressions).

    Returns
    -------
    list
        The coefficients of ``a * b``.
    """
    out = [0] * (len(a) + len(b) - 1)
    for i, ai in enumerate(a):
        for j, bj in enumerate(b):
            out[i + j] = out[i + j] + ai * bj
    return out


def _padd(a, b):
    n = max(len(a), len(b))
    a = [0] * (n - len(a)) + list(a)
    b = [0] * (n - len(b)) + list(b)
    return [x + y for x, y in zip(a, b)]


def characteristic_frequency(plant: SystemLike) -> float:
    """Geometric mean of the magnitudes of the plant's nonzero poles and zeros (rad/s).

    Validates ``plant`` and applies :func:`synth.core.scaling.characteristic_frequency`.

    Parameters
    ----------
    plant : SystemLike
        The plant.

    Returns
    -------
    float
    """
    return scaling.characteristic_frequency(as_rational(plant, "plant"))


# ----------------------------------------------------------------------------
# the parameterization
# ----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Parameterization:
    """A map from a decision vector ``x`` to a stable controller ``C = F n/d``.

    Attributes
    ----------
    structure : str
        One of :data:`STRUCTURES`.
    order : int
        Order of the core ``n/d`` (the controller's order is
        ``order + deg F``).
    strictly_proper : bool
        Whether the core is strictly proper.
    w0 : float
        Frequency scale (rad/s) of the numerator and of the log parameters.
    fixed_num, fixed_den : numpy.ndarray
        The fixed factor ``F`` (highest power first).
    lb, ub : numpy.ndarray
        Bounds of ``x``.
    names : tuple of str
        One name per entry of ``x``.
    """

    structure: str
    order: int
    strictly_proper: bool
    w0: float
    fixed_num: np.ndarray
    fixed_den: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    names: tuple
    _kinds: tuple = field(repr=False, default=())
    _fun: object = field(repr=False, default=None)

    @property
    def size(self) -> int:
        return len(self.lb)

    @property
    def controller_order(self) -> int:
        return self.order + len(self.fixed_den) - 1

    # -- symbolic ---------------------------------------------------------
    def core(self, x):
        """Core numerator and denominator coefficient lists (CasADi, highest power first).

        Parameters
        ----------
        x : casadi.SX or numpy.ndarray
            The decision vector (symbolic or numeric).
        """
        return _core(self.structure, self.order, self.strictly_proper, self.w0, x)

    def coefficients(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Numeric coefficients ``(num, den)`` of the full controller ``F n / d``.

        Parameters
        ----------
        x : numpy.ndarray
            The decision vector.
        """
        cn, cd = self._fun(np.asarray(x, float))
        cn = np.asarray(cn, float).ravel()
        cd = np.asarray(cd, float).ravel()
        return np.polymul(self.fixed_num, cn), np.polymul(self.fixed_den, cd)

    def controller(self, x) -> control.TransferFunction:
        """The controller as a :class:`control.TransferFunction` (monic denominator).

        Parameters
        ----------
        x : numpy.ndarray
            The decision vector.
        """
        r = self.controller_rational(x)
        return control.tf(r.num, r.den)

    def controller_rational(self, x) -> Rational:
        """The controller as a :class:`~synth.lti.Rational` whose degrees are the structure's.

        The denominator has the structure's degree however small its leading
        coefficient is relative to the others (fast poles); the numerator loses
        only exactly zero leading coefficients.

        Parameters
        ----------
        x : numpy.ndarray
            The decision vector.
        """
        num, den = self.coefficients(x)
        return structural_rational(num, den)

    def core_response(self, x, w) -> np.ndarray:
        """``n(jw)/d(jw)`` numerically (for checks).

        Parameters
        ----------
        x : numpy.ndarray
            The decision vector.
        w : numpy.ndarray
            Angular frequencies (rad/s).
        """
        cn, cd = self._fun(np.asarray(x, float))
        s = 1j * np.asarray(w, float)
        return np.polyval(np.asarray(cn).ravel(), s) / np.polyval(np.asarray(cd).ravel(), s)

    def fixed_response(self, w) -> np.ndarray:
        """``F(jw)``, the fixed factor's frequency response.

        Parameters
        ----------
        w : numpy.ndarray
            Angular frequencies (rad/s).
        """
        s = 1j * np.asarray(w, float)
        return np.polyval(self.fixed_num, s) / np.polyval(self.fixed_den, s)

    # -- seeds ------------------------------------------------------------
    def from_controller(self, C: SystemLike) -> np.ndarray | None:
        """Parameters reproducing the stable controller ``C``, or ``None`` if it is not representable.

        A controller of lower order is padded with cancelling pole/zero pairs
        at a fast frequency (outside the loop's bandwidth), so the result is
        the same controller; one whose core has higher order, unstable poles,
        or the wrong structure gives ``None``.

        Parameters
        ----------
        C : SystemLike
            The controller.
        """
        try:
            r = as_rational(C, "seed controller")
        except InvalidSystemError:
            return None
        num, den = r.num, r.den
        if len(self.fixed_den) > 1 or len(self.fixed_num) > 1:
            num, den = cancel_common_roots(np.polymul(num, self.fixed_den), np.polymul(den, self.fixed_num))
        poles = np.roots(den) if len(den) > 1 else np.zeros(0)
        if poles.size and np.max(poles.real) >= 0:
            return None
        if len(num) > len(den):
            return None
        x = _invert(self, num, den, poles)
        if x is None:
            return None
        x = np.asarray(x, float)
        if np.any(~np.isfinite(x)):
            return None
        x = np.clip(x, self.lb + 1e-9, self.ub - 1e-9)
        return x

    def random(self, rng: np.random.Generator, base: np.ndarray | None = None, scale: float = 0.3) -> np.ndarray:
        """A random point: ``base`` perturbed (log parameters additively, gains multiplicatively).

        Parameters
        ----------
        rng : numpy.random.Generator
            The random stream.
        base : numpy.ndarray, optional
            The point to perturb (default: a uniform draw within the bounds).
        scale : float
            Size of the perturbation.
        """
        if base is None:
            x = np.empty(self.size)
            for i, kind in enumerate(self._kinds):
                if kind == "log":
                    x[i] = rng.uniform(max(self.lb[i], -3.0), min(self.ub[i], 5.0))
                else:
                    x[i] = rng.normal(0.0, 3.0)
            return x
        x = np.array(base, float)
        for i, kind in enumerate(self._kinds):
            if kind == "log":
                x[i] += scale * rng.normal()
            else:
                x[i] *= math.exp(scale * rng.normal())
                x[i] += 0.05 * scale * rng.normal() * (abs(x[i]) + 1e-3)
        return np.clip(x, self.lb, self.ub)


def _quad_params(p: complex | tuple, w0: float) -> tuple[float, float]:
    """(log w/w0, log zeta) of the factor with roots p (complex) or (r1, r2) real."""
    if isinstance(p, tuple):
        a, b = -p[0].real, -p[1].real  # positive
        w = math.sqrt(a * b)
        zeta = (a + b) / (2 * w)
    else:
        w = abs(p)
        zeta = -p.real / w
    return math.log(w / w0), math.log(max(zeta, 1e-6))


def _invert(par: Parameterization, num: np.ndarray, den: np.ndarray, poles: np.ndarray):
    k, w0 = par.order, par.w0
    structure = par.structure
    n_poles = len(poles)
    # pad with cancelling pole/zero pairs at a fast frequency: the padded controller *is* the
    # given one (a bare fast pole would change it, and give the optimizer no zero to move);
    # the frequency stays inside the bounds of the log parameters, so clipping keeps it exact
    if n_poles > k:
        return None
    extra = k - n_poles
    if extra:
        fast = min(50.0 * max(np.max(np.abs(poles)) if n_poles else w0, w0), 0.5 * w0 * math.exp(_LOG_W[1]))
        m = k - 1 if (par.strictly_proper and structure in ("general", "paper")) else k
        for _ in range(extra):
            den = np.polymul(den, [1.0 / fast, 1.0])
            if len(num) <= m:  # a strictly proper core has no room for the zero of the last pair
                num = np.polymul(num, [1.0 / fast, 1.0])
            poles = np.append(poles, -fast)
    den_dc = np.polyval(den, 0.0)
    if den_dc == 0:
        return None
    num_n = np.asarray(num, float) / den_dc  # numerator over a unit-DC denominator
    real = sorted([p.real for p in poles if abs(p.imag) <= 1e-9 * max(1.0, abs(p))], reverse=True)
    cplx = [p for p in poles if p.imag > 1e-9 * max(1.0, abs(p))]
    if structure in ("general", "paper"):
        m = k - 1 if par.strictly_proper else k
        if len(num_n) - 1 > m:
            if par.strictly_proper and len(num_n) - 1 == k and abs(num_n[0]) <= 1e-12 * np.max(np.abs(num_n)):
                num_n = num_n[1:]
            else:
                return None
        coeffs = np.zeros(m + 1)
        coeffs[m + 1 - len(num_n):] = num_n
        c = [coeffs[m - j] * w0 ** j for j in range(m + 1)]  # c_j multiplies (s/w0)^j
        logs = []
        quads = list(cplx)
        while len(real) >= 2 and len(quads) < k // 2:
            quads.append((complex(real.pop(0)), complex(real.pop(0))))
        if len(quads) != k // 2 or len(real) != k % 2:
            return None
        for q in quads:
            logs.extend(_quad_params(q, w0))
        if real:
            logs.append(math.log(-real[0] / w0))
        return np.array(c + logs)
    if structure == "leadlag":
        if cplx:
            return None
        zeros = np.roots(num) if len(num) > 1 else np.zeros(0)
        if np.any(np.abs(zeros.imag) > 1e-9 * np.maximum(1.0, np.abs(zeros))) or len(zeros) > k:
            return None
        zeros = sorted(zeros.real)
        K = float(np.polyval(num, 0.0) / den_dc)
        a = []
        for zr in zeros:
            if abs(zr) < 1e-12:
                return None
            a.append(-w0 / zr)  # factor (s/(-zr) + 1)... written as a s/w0 + 1
        a += [0.0] * (k - len(a))
        u = [math.log(-p / w0) for p in real]
        return np.array([K] + a + u)
    if structure == "pid":
        if cplx or len(real) != 2:
            return None
        slow, fast = max(real), min(real)  # poles -a (slow) and -1/Tf (fast)
        a = -slow
        Tf = -1.0 / fast
        # C = num / den with den monic-at-DC replaced by (s+a)(Tf s+1)
        dd = np.polymul([1.0, a], [Tf, 1.0])
        nn = np.asarray(num, float) * (np.polyval(dd, 0.0) / den_dc)
        nn = np.concatenate([np.zeros(3 - len(nn)), nn]) if len(nn) < 3 else nn
        # kp (s+a)(Tf s+1) + ki (Tf s+1) + kd s (s+a)
        A = np.array([np.polymul([1.0, a], [Tf, 1.0]),
                      np.array([0.0, Tf, 1.0]),
                      np.array([1.0, a, 0.0])]).T
        kp, ki, kd = np.linalg.solve(A, nn)
        return np.array([kp, ki / w0, kd * w0, math.log(a / w0), math.log(Tf * w0)])
    return None


def _core(structure: str, k: int, strictly_proper: bool, w0: float, x):
    if structure in ("general", "paper"):
        m = k - 1 if strictly_proper else k
        c = [x[j] for j in range(m + 1)]
        num = [c[j] / w0 ** j for j in range(m, -1, -1)]  # highest power first
        den = [1.0]
        i = m + 1
        for _ in range(k // 2):
            w = w0 * ca.exp(x[i])
            zeta = ca.exp(x[i + 1])
            den = poly_mul(den, [1.0 / (w * w), 2.0 * zeta / w, 1.0])
            i += 2
        if k % 2:
            den = poly_mul(den, [1.0 / (w0 * ca.exp(x[i])), 1.0])
        return num, den
    if structure == "leadlag":
        K = x[0]
        num, den = [K], [1.0]
        for i in range(k):
            num = poly_mul(num, [x[1 + i] / w0, 1.0])
            den = poly_mul(den, [1.0 / (w0 * ca.exp(x[1 + k + i])), 1.0])
        return num, den
    if structure == "pid":
        kp, ki, kd = x[0], x[1] * w0, x[2] / w0
        a = w0 * ca.exp(x[3])
        Tf = ca.exp(x[4]) / w0
        den = poly_mul([1.0, a], [Tf, 1.0])
        num = _padd(_padd([kp * v for v in den], [ki * Tf, ki]), [kd, kd * a, 0.0])
        return num, den
    raise InvalidSystemError(f"unknown structure {structure!r}; choose one of {', '.join(STRUCTURES)}")


def _layout(structure: str, k: int, strictly_proper: bool):
    """Names, kinds ('lin' or 'log') and bounds of x."""
    names, kinds, lb, ub = [], [], [], []

    def lin(name):
        names.append(name); kinds.append("lin"); lb.append(-1e9); ub.append(1e9)

    def log(name, bounds):
        names.append(name); kinds.append("log"); lb.append(bounds[0]); ub.append(bounds[1])

    if structure in ("general", "paper"):
        m = k - 1 if strictly_proper else k
        for j in range(m + 1):
            lin(f"c{j}")
        for q in range(k // 2):
            log(f"logw{q}", _LOG_W)
            log(f"logzeta{q}", _LOG_ZETA)
        if k % 2:
            log("logp", _LOG_W)
    elif structure == "leadlag":
        lin("K")
        for i in range(k):
            lin(f"a{i}")
        for i in range(k):
            log(f"logp{i}", _LOG_W)
    elif structure == "pid":
        for nm in ("kp", "ki", "kd"):
            lin(nm)
        log("loga", _LOG_W)
        log("logTf", (-_LOG_W[1], -_LOG_W[0]))
    return tuple(names), tuple(kinds), np.array(lb, float), np.array(ub, float)


def _paper_factor(plant: SystemLike, eps: float):
    """``F = D_-(s) / (ko N_-(s) (eps s + 1)^r)`` for the plant's stable poles and zeros."""
    r = as_rational(plant, "plant")
    poles, zeros = r.poles(), r.zeros()
    if np.any(np.abs(poles.real) <= 1e-12 * np.maximum(1, np.abs(poles))):
        raise InvalidSystemError("the paper's structure needs a plant without imaginary-axis poles")
    ko = float(r.num[0])  # den is monic
    dm = np.real(np.poly(poles[poles.real < 0])) if np.any(poles.real < 0) else np.array([1.0])
    nm = np.real(np.poly(zeros[zeros.real < 0])) if np.any(zeros.real < 0) else np.array([1.0])
    rdeg = max(0, (len(dm) - 1) - (len(nm) - 1))
    den = ko * nm
    for _ in range(rdeg):
        den = np.polymul(den, [eps, 1.0])
    return np.asarray(dm, float), np.asarray(den, float)


def make_parameterization(
    plant: SystemLike,
    structure: str = "general",
    order: int = 3,
    strictly_proper: bool = False,
    eps: float = 1e-3,
) -> Parameterization:
    """Build the parameterization of stable controllers for ``plant``.

    Parameters
    ----------
    plant : SystemLike
        The plant ``P``.
    structure : {"general", "paper", "pid", "leadlag"}
        See the module docstring.
    order : int
        Order of the controller (``general``, ``leadlag``, ``pid`` = 2) or of
        ``Co`` in the paper's structure (``paper``: the controller's order is
        ``order`` plus the number of the plant's stable poles).
    strictly_proper : bool
        Ask for a strictly proper core (``general`` and ``paper``).
    eps : float
        Roll-off time constant of the paper's structure.

    Returns
    -------
    Parameterization
    """
    if structure not in STRUCTURES:
        raise InvalidSystemError(f"unknown structure {structure!r}; choose one of {', '.join(STRUCTURES)}")
    if structure == "pid":
        order = 2
    if not isinstance(order, (int, np.integer)) or order < (0 if structure == "paper" else 1) or order > 12:
        raise InvalidSystemError(f"controller order must be an integer in 1..12, got {order!r}")
    if strictly_proper and structure in ("general", "paper") and order == 0:
        raise InvalidSystemError("a strictly proper core needs order >= 1")
    w0 = characteristic_frequency(plant)
    if structure == "paper":
        fnum, fden = _paper_factor(plant, eps)
    else:
        fnum, fden = np.array([1.0]), np.array([1.0])
    names, kinds, lb, ub = _layout(structure, int(order), strictly_proper)
    xs = ca.SX.sym("x", len(names))
    cn, cd = _core(structure, int(order), strictly_proper, w0, xs)
    fun = ca.Function("coeffs", [xs], [ca.vertcat(*cn), ca.vertcat(*cd)])
    return Parameterization(structure, int(order), bool(strictly_proper), w0, fnum, fden, lb, ub,
                            names, kinds, fun)
