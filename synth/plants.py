"""Plants: the linearized acrobot, the paper's plant family, parity interlacing.

The acrobot (Spong 1995) is a two-link pendulum actuated at the elbow.  Angles
are measured from the upright equilibrium: ``theta1`` of link 1 from the
vertical, ``theta2`` of link 2 relative to link 1.  A sensor at distance
``lr`` along link 2 measures the (small-angle) horizontal position
``y = (l1 + lr) theta1 + lr theta2``.  Linearized at the top,

    D theta'' = K theta + [0, 1]^T tau,

with ``D`` the mass matrix at ``theta = 0`` and ``K`` the negated Hessian of the
potential energy, so ``P(s) = c^T (D s^2 - K)^{-1} [0, 1]^T`` with
``c = [l1 + lr, lr]``.  The poles (roots of ``det(D s^2 - K)``) do not depend on
``lr``; the zeros ``+-z`` do (docs/theory/plant.md, paper Fig. 3).

References
----------
M. W. Spong, "The swing up control problem for the Acrobot", IEEE Control
Systems Magazine, 15(1), 1995.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .core.exact import CommonRootError, nonnegative_real_root_signs
from .errors import InvalidSystemError
from .lti import SystemLike, as_rational

if TYPE_CHECKING:  # pragma: no cover
    import control

DEFAULT_P1 = 2.24
"""The paper's first unstable plant pole (rad/s), the default of every ``p1`` in synth."""
DEFAULT_P2 = 6.101
"""The paper's second unstable plant pole (rad/s), the default of every ``p2`` in synth."""

__all__ = [
    "AcrobotParams",
    "acrobot",
    "acrobot_coeffs",
    "acrobot_matrices",
    "acrobot_poles",
    "acrobot_zero",
    "sensor_positions_for_zero",
    "paper_plant",
    "paper_plant_coeffs",
    "PIPResult",
    "parity_interlacing",
]


@dataclass(frozen=True)
class AcrobotParams:
    """Physical parameters of the acrobot (SI units), Spong's values by default.

    Attributes
    ----------
    m1, m2 : float
        Link masses (kg).
    l1, l2 : float
        Link lengths (m).
    lc1, lc2 : float
        Distances from each joint to its link's centre of mass (m).
    I1, I2 : float
        Link moments of inertia about their centres of mass (kg m^2).
    g : float
        Gravitational acceleration (m/s^2).
    """

    m1: float = 1.0
    m2: float = 1.0
    l1: float = 1.0
    l2: float = 2.0
    lc1: float = 0.5
    lc2: float = 1.0
    I1: float = 0.083
    I2: float = 0.33
    g: float = 9.81

    def __post_init__(self):
        for name in ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidSystemError(f"acrobot parameter {name} must be a positive finite number, got {v!r}")


def acrobot_matrices(params: AcrobotParams = AcrobotParams()) -> tuple[np.ndarray, np.ndarray]:
    """Mass matrix ``D`` and gravity stiffness ``K`` of the linearization at the top.

    Parameters
    ----------
    params : AcrobotParams
        Physical parameters.

    Returns
    -------
    D, K : numpy.ndarray
        2x2 symmetric matrices with ``D theta'' = K theta + [0, 1]^T tau``.
    """
    p = params
    d11 = p.m1 * p.lc1**2 + p.m2 * (p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2) + p.I1 + p.I2
    d12 = p.m2 * (p.lc2**2 + p.l1 * p.lc2) + p.I2
    d22 = p.m2 * p.lc2**2 + p.I2
    k22 = p.m2 * p.lc2 * p.g
    k11 = (p.m1 * p.lc1 + p.m2 * p.l1) * p.g + k22
    D = np.array([[d11, d12], [d12, d22]])
    K = np.array([[k11, k22], [k22, k22]])
    return D, K


def _check_lr(lr: float, params: AcrobotParams) -> float:
    try:
        lr = float(lr)
    except (TypeError, ValueError):
        raise InvalidSystemError(f"sensor position lr must be a number, got {lr!r}") from None
    if not math.isfinite(lr) or lr < 0 or lr > params.l2:
        raise InvalidSystemError(f"sensor position lr = {lr!r} is outside link 2 (0 <= lr <= l2 = {params.l2})")
    return lr


def _numerator(lr: float, params: AcrobotParams) -> tuple[float, float]:
    """Coefficients ``(c2, c0)`` of the numerator ``c2 s^2 + c0`` of ``P`` (before dividing by det D)."""
    D, K = acrobot_matrices(params)
    l1 = params.l1
    c2 = lr * D[0, 0] - (l1 + lr) * D[0, 1]
    c0 = (l1 + lr) * K[0, 1] - lr * K[0, 0]
    return c2, c0


def acrobot(lr: float, params: AcrobotParams = AcrobotParams()) -> control.TransferFunction:
    """Linearized acrobot from elbow torque to the sensor position ``y``.

    Parameters
    ----------
    lr : float
        Sensor position along link 2 (m), ``0 <= lr <= params.l2``.
    params : AcrobotParams
        Physical parameters.

    Returns
    -------
    control.TransferFunction
        ``P(s) = (c2 s^2 + c0) / det(D s^2 - K)``: poles ``+-p1, +-p2``
        independent of ``lr``, zeros ``+-z`` depending on it.

    Raises
    ------
    InvalidSystemError
        If ``lr`` is not on the link.
    """
    import control

    return control.tf(*acrobot_coeffs(lr, params))


def acrobot_coeffs(lr: float, params: AcrobotParams = AcrobotParams()) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients ``(num, den)`` of :func:`acrobot` (highest power first, ``den`` monic).

    Parameters
    ----------
    lr : float
        Sensor position along link 2 (m), ``0 <= lr <= params.l2``.
    params : AcrobotParams
        Physical parameters.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        What :func:`acrobot` builds its transfer function from (no python-control needed).

    Raises
    ------
    InvalidSystemError
        If ``lr`` is not on the link.
    """
    lr = _check_lr(lr, params)
    D, K = acrobot_matrices(params)
    c2, c0 = _numerator(lr, params)
    # det(D s^2 - K) = det(D) s^4 - (d11 k22 + d22 k11 - 2 d12 k12) s^2 + det(K)
    a4 = np.linalg.det(D)
    a2 = -(D[0, 0] * K[1, 1] + D[1, 1] * K[0, 0] - 2 * D[0, 1] * K[0, 1])
    a0 = np.linalg.det(K)
    num = np.array([c2, 0.0, c0]) / a4
    den = np.array([1.0, 0.0, a2 / a4, 0.0, a0 / a4])
    return num, den


def acrobot_poles(params: AcrobotParams = AcrobotParams()) -> tuple[float, float]:
    """The unstable poles ``(p1, p2)``, ``p1 < p2``, of the linearized acrobot.

    They are the square roots of the eigenvalues of ``D^{-1} K``.

    Parameters
    ----------
    params : AcrobotParams
        Physical parameters.
    """
    D, K = acrobot_matrices(params)
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(D, K)).real)
    if lam[0] <= 0:
        raise InvalidSystemError("these acrobot parameters do not give two real unstable pole pairs")
    return float(np.sqrt(lam[0])), float(np.sqrt(lam[1]))


def acrobot_zero(lr: float, params: AcrobotParams = AcrobotParams()) -> float | None:
    """The right-half-plane zero ``z`` of the acrobot with the sensor at ``lr``.

    Parameters
    ----------
    lr : float
        Sensor position along link 2 (m).
    params : AcrobotParams
        Physical parameters.

    Returns
    -------
    float or None
        ``z > 0`` when the zeros ``+-z`` are real; ``0.0`` at the position where
        they meet at the origin; ``math.inf`` where they are at infinity (the
        numerator loses its ``s^2`` term); ``None`` where they are imaginary.
    """
    lr = _check_lr(lr, params)
    c2, c0 = _numerator(lr, params)
    scale = max(abs(c0), 1.0)
    if abs(c2) <= 1e-14 * scale:
        return math.inf
    z2 = -c0 / c2
    if z2 < 0:
        return None
    return float(math.sqrt(z2))


def sensor_positions_for_zero(z: float, params: AcrobotParams = AcrobotParams()) -> tuple[float, ...]:
    """Sensor positions ``lr`` on link 2 that put the plant's zero at ``+-z``.

    The condition ``c2(lr) z^2 + c0(lr) = 0`` is linear in ``lr``, so there is at
    most one position; the tuple is empty when it lies off the link.

    Parameters
    ----------
    z : float
        Desired right-half-plane zero (``z > 0``; ``math.inf`` allowed).
    params : AcrobotParams
        Physical parameters.
    """
    try:
        z = float(z)
    except (TypeError, ValueError):
        raise InvalidSystemError(f"zero z must be a number, got {z!r}") from None
    if math.isnan(z) or z <= 0:
        raise InvalidSystemError(f"zero z must be positive, got {z!r}")
    D, K = acrobot_matrices(params)
    l1 = params.l1
    if math.isinf(z):
        # c2(lr) = 0:  lr (d11 - d12) = l1 d12
        lr = l1 * D[0, 1] / (D[0, 0] - D[0, 1])
    else:
        z2 = z * z
        # z2 (lr d11 - (l1 + lr) d12) + (l1 + lr) k12 - lr k11 = 0
        slope = z2 * (D[0, 0] - D[0, 1]) + K[0, 1] - K[0, 0]
        const = -z2 * l1 * D[0, 1] + l1 * K[0, 1]
        if slope == 0:
            return ()
        lr = -const / slope
    tol = 1e-12 * params.l2
    if -tol <= lr <= params.l2 + tol:
        return (float(min(max(lr, 0.0), params.l2)),)
    return ()


def paper_plant(z: float, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2, ko: float = 1.0) -> control.TransferFunction:
    """The paper's plant ``ko (s - z)(s + z) / ((s - p1)(s - p2)(s + p1)(s + p2))`` (eq. 1).

    Parameters
    ----------
    z : float
        The zeros ``+-z``.
    p1, p2 : float
        The unstable poles, ``0 < p1 < p2`` (their mirror images are poles too).
    ko : float
        The gain, nonzero.

    Returns
    -------
    control.TransferFunction

    Raises
    ------
    InvalidSystemError
        As :func:`paper_plant_coeffs`.
    """
    import control

    return control.tf(*paper_plant_coeffs(z, p1, p2, ko))


def paper_plant_coeffs(z: float, p1: float = DEFAULT_P1, p2: float = DEFAULT_P2,
                       ko: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients ``(num, den)`` of :func:`paper_plant` (no python-control needed).

    Parameters
    ----------
    z : float
        The zeros ``+-z``.
    p1, p2 : float
        The unstable poles, ``0 < p1 < p2``.
    ko : float
        The gain, nonzero.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``ko [1, 0, -z^2]`` and ``(s^2 - p1^2)(s^2 - p2^2)``, highest power first.

    Raises
    ------
    InvalidSystemError
        For non-finite values, ``p1`` not in ``(0, p2)``, ``ko = 0``, or ``z``
        on a pole (``|z| = p1`` or ``|z| = p2``: the zero cancels the pole).
    """
    vals = {"z": z, "p1": p1, "p2": p2, "ko": ko}
    for name, v in vals.items():
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise InvalidSystemError(f"{name} must be a number, got {v!r}") from None
        if not math.isfinite(fv):
            raise InvalidSystemError(f"{name} must be finite, got {v!r}")
    z, p1, p2, ko = float(z), float(p1), float(p2), float(ko)
    if not 0 < p1 < p2:
        raise InvalidSystemError(f"the poles need 0 < p1 < p2, got p1 = {p1}, p2 = {p2}")
    if ko == 0:
        raise InvalidSystemError("the plant gain ko must not be zero")
    for pname, p in (("p1", p1), ("p2", p2)):
        if abs(abs(z) - p) <= 1e-12 * p:
            raise InvalidSystemError(f"z = {z} equals the pole {pname} = {p}: the zero cancels the pole")
    num = ko * np.array([1.0, 0.0, -z * z])
    den = np.polymul([1.0, 0.0, -p1 * p1], [1.0, 0.0, -p2 * p2])
    return num, den


@dataclass(frozen=True)
class PIPResult:
    """Outcome of the parity interlacing test.

    Attributes
    ----------
    holds : bool
        True when a stable controller that stabilizes the plant exists.
    real_rhp_zeros : tuple of float
        Real zeros in the closed right half plane, ``inf`` included when the
        plant is strictly proper, sorted.
    real_rhp_poles : tuple of float
        Real poles in the closed right half plane, sorted.
    violations : tuple of (float, float, tuple of float)
        Each pair of consecutive real RHP zeros with an odd number of real RHP
        poles between them, and those poles.
    """

    holds: bool
    real_rhp_zeros: tuple[float, ...]
    real_rhp_poles: tuple[float, ...]
    violations: tuple[tuple[float, float, tuple[float, ...]], ...] = field(default=())

    @property
    def reason(self) -> str:
        """A sentence saying why the property holds or fails."""
        if self.holds:
            return "parity interlacing holds: a stable stabilizing controller exists"
        parts = [
            f"{len(p)} real unstable pole(s) {', '.join(f'{x:.6g}' for x in p)} between the zeros "
            f"{a:.6g} and {b:.6g}"
            for a, b, p in self.violations
        ]
        return "parity interlacing fails (no stable controller stabilizes this plant): " + "; ".join(parts)

    def to_dict(self) -> dict:
        return {
            "holds": self.holds,
            "real_rhp_zeros": list(self.real_rhp_zeros),
            "real_rhp_poles": list(self.real_rhp_poles),
            "violations": [{"between": [a, b], "poles": list(p)} for a, b, p in self.violations],
            "reason": self.reason,
        }


def _zero_on_pole(zz: complex) -> InvalidSystemError:
    return InvalidSystemError(
        f"plant has a zero on a pole near s = {zz.real:.6g}{zz.imag:+.6g}j: cancel it or perturb it")


def parity_interlacing(plant: SystemLike) -> PIPResult:
    """Test the parity interlacing property (Youla, Bongiorno and Lu, 1974).

    A SISO plant is strongly stabilizable (stabilizable by a stable controller)
    if and only if between every pair of real zeros in the closed right half
    plane, infinity included, lies an even number of real unstable poles
    (counted with multiplicity).

    Parameters
    ----------
    plant : SystemLike
        The plant.

    Returns
    -------
    PIPResult

    Raises
    ------
    InvalidSystemError
        When a zero sits on a pole (the transfer function is not coprime).
    """
    r = as_rational(plant, "plant", allow_improper=True)
    poles = r.poles()  # the given poles of a zpk or state-space plant, as its zeros below
    for zz in r.zeros():
        # a zero within 1e-8 (relative) of a pole: not coprime in any useful sense
        d = np.min(np.abs(poles - zz), initial=np.inf)
        if d <= 1e-8 * abs(zz):
            raise _zero_on_pole(zz)
    # the real zeros in [0, inf) and the sign of the denominator at each, exactly: the number of
    # real poles between two of them (with multiplicity) is even iff the signs agree
    try:
        rs = nonnegative_real_root_signs(r.exact_factors())
    except CommonRootError as exc:
        raise _zero_on_pole(complex(exc.where)) from None
    rz, signs = list(rs.roots), list(rs.den_signs)
    if r.relative_degree > 0:
        rz.append(math.inf)
        signs.append(rs.den_sign_at_infinity)
    rp = list(rs.den_roots)
    violations = [(a, b, tuple(p for p in rp if a < p < b))
                  for a, b, sa, sb in zip(rz[:-1], rz[1:], signs[:-1], signs[1:]) if sa != sb]
    return PIPResult(not violations, tuple(rz), tuple(rp), tuple(violations))
