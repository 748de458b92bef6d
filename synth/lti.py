"""Conversions between the system types synth accepts.

Every public function of synth takes a SISO system as a
:class:`control.TransferFunction`, a :class:`control.StateSpace` or a pair
``(num, den)`` of coefficient sequences (highest power first).  This module
turns any of those into the forms the algorithms need and validates them once,
with :class:`~synth.errors.InvalidSystemError` naming what is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence, Union

import control
import numpy as np

from .errors import InvalidSystemError

__all__ = [
    "SystemLike",
    "Rational",
    "as_rational",
    "as_tf",
    "as_ss",
    "tf_from_coeffs",
    "coeffs_to_lists",
    "series",
]

SystemLike = Union[control.TransferFunction, control.StateSpace, tuple, list, "Rational"]


def _trim(c: np.ndarray) -> np.ndarray:
    """Strip leading zeros (relative to the largest coefficient) of a polynomial."""
    c = np.atleast_1d(np.asarray(c, dtype=float)).ravel()
    if c.size == 0:
        return np.zeros(1)
    scale = np.max(np.abs(c))
    if scale == 0.0:
        return np.zeros(1)
    nz = np.flatnonzero(np.abs(c) > 1e-14 * scale)
    return c[nz[0]:]


@dataclass(frozen=True, eq=False)
class Rational:
    """A validated real-rational SISO transfer function ``num(s) / den(s)``.

    Coefficients are highest power first, leading zeros removed, and the
    denominator is monic.  When the system came in as a state-space model the
    matrices are kept (``ss``) because they are numerically better than the
    coefficients for high orders.

    Attributes
    ----------
    num, den : numpy.ndarray
        Numerator and (monic) denominator coefficients.
    ss : control.StateSpace or None
        The state-space model the system was given as, if any.
    """

    num: np.ndarray
    den: np.ndarray
    ss: control.StateSpace | None = None

    @property
    def order(self) -> int:
        """Degree of the denominator."""
        return len(self.den) - 1

    @property
    def relative_degree(self) -> int:
        """``deg den - deg num`` (negative for an improper system)."""
        if not np.any(self.num):
            return self.order + 1
        return len(self.den) - len(self.num)

    @property
    def is_proper(self) -> bool:
        return self.relative_degree >= 0

    @property
    def high_frequency_gain(self) -> float:
        """``lim_{s -> inf} num(s)/den(s)`` (0 for strictly proper systems)."""
        if self.relative_degree > 0:
            return 0.0
        return float(self.num[0] / self.den[0])

    def __call__(self, s):
        """Evaluate at complex points ``s`` (array-like)."""
        s = np.asarray(s, dtype=complex)
        if self.ss is not None:
            return _ss_eval(self.ss, s)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def freqresp(self, w) -> np.ndarray:
        """Complex frequency response at the angular frequencies ``w`` (rad/s)."""
        return self(1j * np.asarray(w, dtype=float))

    def poles(self) -> np.ndarray:
        if self.ss is not None:
            return np.linalg.eigvals(self.ss.A) if self.ss.nstates else np.zeros(0, complex)
        return np.roots(self.den)

    def zeros(self) -> np.ndarray:
        return np.roots(self.num) if np.any(self.num) else np.zeros(0, complex)

    def to_tf(self) -> control.TransferFunction:
        return control.tf(self.num, self.den)

    def to_ss(self) -> control.StateSpace:
        if self.ss is not None:
            return self.ss
        if not self.is_proper:
            raise InvalidSystemError("an improper transfer function has no state-space realization")
        return control.ss(control.tf(self.num, self.den))

    def scaled(self, k: float) -> "Rational":
        """The system ``k * G``."""
        ss = None
        if self.ss is not None:
            ss = control.StateSpace(self.ss.A, self.ss.B, k * self.ss.C, k * self.ss.D)
        return Rational(k * self.num, self.den, ss)


def _ss_eval(sys: control.StateSpace, s: np.ndarray) -> np.ndarray:
    """Evaluate a SISO state-space model at complex points by Hessenberg solves."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    flat = s.ravel()
    out = np.empty(flat.shape, dtype=complex)
    if n == 0:
        out[:] = D[0, 0]
        return out.reshape(s.shape)
    # Reduce A to Hessenberg form once so each solve is O(n^2).
    import scipy.linalg as sla

    H, Q = sla.hessenberg(A, calc_q=True)
    Bh = Q.T @ B[:, 0]
    Ch = C[0, :] @ Q
    eye = np.eye(n)
    for i, si in enumerate(flat):
        x = np.linalg.solve(si * eye - H, Bh)
        out[i] = Ch @ x + D[0, 0]
    return out.reshape(s.shape)


def _check_finite(name: str, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        raise InvalidSystemError(f"{name} has NaN or infinite coefficients")


def as_rational(sys: SystemLike, name: str = "system", allow_improper: bool = False) -> Rational:
    """Validate a SISO system and return it as a :class:`Rational`.

    Parameters
    ----------
    sys : control.TransferFunction, control.StateSpace, Rational or (num, den)
        The system.  Coefficient sequences are highest power first.
    name : str
        What to call the system in error messages (``"plant"``, ``"loop"``...).
    allow_improper : bool
        Accept a numerator of higher degree than the denominator.

    Returns
    -------
    Rational

    Raises
    ------
    InvalidSystemError
        For MIMO or discrete-time systems, NaN/inf coefficients, a zero
        denominator, or an improper system unless ``allow_improper``.
    """
    if isinstance(sys, Rational):
        return sys
    ss = None
    if isinstance(sys, control.StateSpace):
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise InvalidSystemError(f"{name} must be SISO, got {sys.noutputs}x{sys.ninputs}")
        if not sys.isctime():
            raise InvalidSystemError(f"{name} must be continuous-time")
        for m, label in ((sys.A, "A"), (sys.B, "B"), (sys.C, "C"), (sys.D, "D")):
            _check_finite(f"{name} (matrix {label})", np.asarray(m, dtype=float))
        ss = sys
        tf = control.ss2tf(sys)
        num, den = tf.num[0][0], tf.den[0][0]
    elif isinstance(sys, control.TransferFunction):
        if sys.ninputs != 1 or sys.noutputs != 1:
            raise InvalidSystemError(f"{name} must be SISO, got {sys.noutputs}x{sys.ninputs}")
        if not sys.isctime():
            raise InvalidSystemError(f"{name} must be continuous-time")
        num, den = sys.num[0][0], sys.den[0][0]
    elif isinstance(sys, (tuple, list)) and len(sys) == 2:
        num, den = sys
    else:
        raise InvalidSystemError(
            f"{name} must be a control.TransferFunction, a control.StateSpace or (num, den); "
            f"got {type(sys).__name__}"
        )
    try:
        num = np.atleast_1d(np.asarray(num, dtype=float)).ravel()
        den = np.atleast_1d(np.asarray(den, dtype=float)).ravel()
    except (TypeError, ValueError) as exc:
        raise InvalidSystemError(f"{name} coefficients are not real numbers: {exc}") from None
    _check_finite(f"{name} numerator", num)
    _check_finite(f"{name} denominator", den)
    num, den = _trim(num), _trim(den)
    if not np.any(den):
        raise InvalidSystemError(f"{name} has a zero denominator")
    lead = den[0]
    num, den = num / lead, den / lead
    if not np.any(num):
        num = np.zeros(1)
    r = Rational(num, den, ss)
    if not allow_improper and not r.is_proper:
        raise InvalidSystemError(
            f"{name} is improper (numerator degree {len(num) - 1} > denominator degree {len(den) - 1})"
        )
    return r


def as_tf(sys: SystemLike, name: str = "system") -> control.TransferFunction:
    """Validate ``sys`` and return it as a :class:`control.TransferFunction`."""
    if isinstance(sys, control.TransferFunction):
        as_rational(sys, name)
        return sys
    return as_rational(sys, name).to_tf()


def as_ss(sys: SystemLike, name: str = "system") -> control.StateSpace:
    """Validate ``sys`` and return a state-space realization of it."""
    return as_rational(sys, name).to_ss()


def tf_from_coeffs(num: Sequence[float], den: Sequence[float]) -> control.TransferFunction:
    """A validated :class:`control.TransferFunction` from coefficient lists."""
    return as_rational((num, den), "controller").to_tf()


def coeffs_to_lists(sys: SystemLike) -> dict:
    """``{"num": [...], "den": [...]}`` (highest power first) for JSON output."""
    r = as_rational(sys, allow_improper=True)
    return {"num": [float(c) for c in r.num], "den": [float(c) for c in r.den]}


def series(*systems: SystemLike) -> Rational:
    """Product ``G1 G2 ...`` of SISO systems, by polynomial multiplication.

    State-space inputs are multiplied as state-space models so that their
    numerical advantages survive.
    """
    rs = [as_rational(s, allow_improper=True) for s in systems]
    if all(r.ss is not None for r in rs):
        out = rs[0].ss
        for r in rs[1:]:
            out = control.series(out, r.ss)
        return as_rational(out)
    num = np.array([1.0])
    den = np.array([1.0])
    for r in rs:
        num = np.polymul(num, r.num)
        den = np.polymul(den, r.den)
    return as_rational((num, den), allow_improper=True)
