"""Conversions between the system types synth accepts.

Every public function of synth takes a SISO system as a
:class:`control.TransferFunction`, a :class:`control.StateSpace` or a pair
``(num, den)`` of coefficient sequences (highest power first).  This module
turns any of those into the forms the algorithms need and validates them once,
with :class:`~synth.errors.InvalidSystemError` naming what is wrong.

Every public function that returns a system returns a python-control object:
a :class:`control.TransferFunction` when the system is known by its
coefficients, a :class:`control.StateSpace` when it came in as state space or
in factored form (:func:`zpk`, and products with a factored part).  A factored
system's ``StateSpace`` (a cascade of first/second-order sections) carries its
exact zeros, poles and gain as the attribute ``synth_zpk``, which every
analysis of synth uses instead of the realization.  :class:`Rational` is the
internal validated form; no public function returns it.

python-control is imported only when a control object is built or was given
(``sys.modules``), so the command-line analysis of coefficient systems never
loads it (its import costs a second: it loads matplotlib and scipy.signal).
"""

from __future__ import annotations

import sys as _sys
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Sequence, Union

import numpy as np

from .core.realization import companion
from .errors import InvalidSystemError

if TYPE_CHECKING:  # pragma: no cover
    import control

__all__ = [
    "SystemLike",
    "Rational",
    "as_rational",
    "as_tf",
    "as_ss",
    "as_control",
    "tf_from_coeffs",
    "coeffs_to_lists",
    "series",
    "zpk",
    "zpk_eval",
    "magnitude_ordered",
    "zpk_realization",
    "ss_relative_degree",
]

SystemLike = Union["control.TransferFunction", "control.StateSpace", tuple, list, "Rational"]

#: Attribute of a :class:`control.StateSpace` built by synth from factors: ``(zeros, poles, gain)``.
ZPK_ATTRIBUTE = "synth_zpk"
# a product built by :func:`series` carries its factors (Rationals) under this name, so the
# exact decisions of the analyses see the factors' data, not the rounded product
FACTORS_ATTRIBUTE = "synth_factors"


def _control_class(name: str):
    """``control.<name>`` if python-control is already imported, else ``None`` (never imports it)."""
    mod = _sys.modules.get("control")
    return getattr(mod, name, None) if mod is not None else None


def _is_instance(obj: Any, name: str) -> bool:
    cls = _control_class(name)
    return cls is not None and isinstance(obj, cls)


def _trim(c: np.ndarray) -> np.ndarray:
    """Strip the leading coefficients that are exactly zero (never by magnitude)."""
    c = np.atleast_1d(np.asarray(c, dtype=float)).ravel()
    nz = np.flatnonzero(c != 0.0)
    if nz.size == 0:
        return np.zeros(1)
    return c[nz[0]:]


def _real_array(values, what: str) -> np.ndarray:
    """A finite real float array; complex input only if every imaginary part is exactly zero."""
    try:
        arr = np.atleast_1d(np.asarray(values))
        if arr.dtype == object:
            arr = arr.astype(complex)
    except (TypeError, ValueError) as exc:
        raise InvalidSystemError(f"{what} are not real numbers: {exc}") from None
    if np.iscomplexobj(arr):
        if np.any(arr.imag != 0.0):
            raise InvalidSystemError(f"{what} are complex (a real system has real coefficients)")
        arr = arr.real
    try:
        arr = arr.astype(float)
    except (TypeError, ValueError) as exc:
        raise InvalidSystemError(f"{what} are not real numbers: {exc}") from None
    if not np.all(np.isfinite(arr)):
        raise InvalidSystemError(f"{what} have NaN or infinite entries")
    return arr


def _conjugate_closed(roots: np.ndarray) -> bool:
    """Whether a set of roots is closed under conjugation (exactly, after pairing)."""
    cplx = roots[roots.imag != 0.0]
    upper = np.sort_complex(cplx[cplx.imag > 0])
    lower = np.sort_complex(np.conj(cplx[cplx.imag < 0]))
    return upper.shape == lower.shape and bool(np.all(upper == lower))


def _realify(roots: np.ndarray) -> np.ndarray:
    """Roots as a conjugate-symmetric array: exact pairs ``(r, conj r)`` for every complex root."""
    real = roots[roots.imag == 0.0].real.astype(complex)
    upper = roots[roots.imag > 0]
    return np.concatenate([real, upper, np.conj(upper)])


@dataclass(frozen=True, eq=False)
class Rational:
    """A validated real-rational SISO transfer function ``num(s) / den(s)`` (internal).

    synth's algorithms work on this form; no public function returns it (they
    return python-control objects: :meth:`to_control`).

    Coefficients are highest power first, exactly-zero leading coefficients
    removed, and the denominator is monic.  When the system came in as a
    state-space model the matrices are kept (``ss``), and when it came in as
    zeros, poles and gain (:func:`zpk`) those are kept (``zpk``): both are
    numerically better than the coefficients for high orders and far poles,
    and every computation uses them when present.

    Attributes
    ----------
    num, den : numpy.ndarray
        Numerator and (monic) denominator coefficients.
    ss : control.StateSpace or None
        The state-space model the system was given as, if any.
    zpk : tuple of (numpy.ndarray, numpy.ndarray, float) or None
        ``(zeros, poles, gain)`` the system was given as, if any.
    factors : tuple of Rational
        For a product formed by synth (:meth:`series`, :meth:`scaled`): the factors as given,
        whose exact product the system is (the float product above is rounded); empty otherwise.
        The exact decisions of the analyses (:meth:`exact_factors`) read them.
    """

    num: np.ndarray
    den: np.ndarray
    ss: control.StateSpace | None = None
    zpk: tuple | None = None
    factors: tuple = ()

    @property
    def order(self) -> int:
        """Degree of the denominator (number of poles)."""
        if self.zpk is not None:
            return len(self.zpk[1])
        return len(self.den) - 1

    @property
    def relative_degree(self) -> int:
        """``deg den - deg num`` (negative for an improper system), decided structurally."""
        if self.zpk is not None:
            z, p, k = self.zpk
            return len(p) + 1 if k == 0.0 else len(p) - len(z)
        if not np.any(self.num):
            return self.order + 1
        return len(self.den) - len(self.num)

    @property
    def is_proper(self) -> bool:
        """Whether ``deg num <= deg den``."""
        return self.relative_degree >= 0

    @property
    def high_frequency_gain(self) -> float:
        """``lim_{s -> inf} num(s)/den(s)`` (0 for strictly proper systems)."""
        if self.relative_degree > 0:
            return 0.0
        if self.ss is not None:
            return float(np.asarray(self.ss.D, dtype=float)[0, 0])
        if self.zpk is not None:
            return float(self.zpk[2])
        return float(self.num[0] / self.den[0])

    def __call__(self, s):
        """Evaluate at complex points ``s`` (array-like)."""
        s = np.asarray(s, dtype=complex)
        if self.zpk is not None:
            return zpk_eval(*self.zpk, s)
        if self.ss is not None:
            return _ss_eval(self.ss, s)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def freqresp(self, w) -> np.ndarray:
        """Complex frequency response at the angular frequencies ``w`` (rad/s).

        Parameters
        ----------
        w : array_like
            Angular frequencies (rad/s).
        """
        return self(1j * np.asarray(w, dtype=float))

    def poles(self) -> np.ndarray:
        """Poles (eigenvalues of the state matrix, the given poles, or roots of ``den``)."""
        if self.zpk is not None:
            return self.zpk[1].copy()
        if self.ss is not None:
            return np.linalg.eigvals(self.ss.A) if self.ss.nstates else np.zeros(0, complex)
        return np.roots(self.den) if len(self.den) > 1 else np.zeros(0, complex)

    def zeros(self) -> np.ndarray:
        """Finite zeros (the given zeros, or roots of ``num``)."""
        if self.zpk is not None:
            return self.zpk[0].copy() if self.zpk[2] != 0.0 else np.zeros(0, complex)
        return np.roots(self.num) if np.any(self.num) and len(self.num) > 1 else np.zeros(0, complex)

    def gain(self) -> float:
        """``k`` in ``k prod(s - z) / prod(s - p)`` (the leading numerator coefficient)."""
        if self.zpk is not None:
            return float(self.zpk[2])
        return float(self.num[0]) if np.any(self.num) else 0.0

    def exact_factors(self) -> tuple[tuple, ...]:
        """The system's own data as factors for :mod:`synth.core.exact` (every float taken exactly).

        A product formed by synth gives its factors' data (not the rounded product); otherwise the
        form the system was given in: ``("zpk", zeros, poles, gain)``, ``("ss", A, B, C, D)`` or
        ``("coefficients", num, den)``.
        """
        if self.factors:
            return tuple(f for r in self.factors for f in r.exact_factors())
        if self.zpk is not None:
            return (("zpk", *self.zpk),)
        if self.ss is not None:
            return (("ss", self.ss.A, self.ss.B, self.ss.C, self.ss.D),)
        return (("coefficients", self.num, self.den),)

    def to_tf(self) -> control.TransferFunction:
        """A :class:`control.TransferFunction` (coefficients: may lose digits at high order)."""
        import control

        return control.tf(self.num, self.den)

    def to_ss(self) -> control.StateSpace:
        """A state-space realization (a cascade of first/second-order sections for zpk input).

        For a factored system the ``StateSpace`` carries ``(zeros, poles, gain)`` as its
        ``synth_zpk`` attribute, so converting it back loses nothing.
        """
        import control

        if self.ss is not None:
            return self.ss
        if not self.is_proper:
            raise InvalidSystemError("an improper transfer function has no state-space realization")
        if self.zpk is not None:
            A, B, C, D = zpk_realization(*self.zpk)
            out = control.StateSpace(A, B.reshape(-1, 1), C.reshape(1, -1), D)
            z, p, k = self.zpk
            setattr(out, ZPK_ATTRIBUTE, (z.copy(), p.copy(), float(k)))
            return out
        return control.ss(control.tf(self.num, self.den))

    def to_control(self) -> control.TransferFunction | control.StateSpace:
        """The python-control object for this system: ``StateSpace`` for state-space or factored
        systems (:meth:`to_ss`, exact factors attached), ``TransferFunction`` otherwise."""
        if self.ss is not None or (self.zpk is not None and self.is_proper):
            return self.to_ss()
        return self.to_tf()

    @classmethod
    def from_zpk(cls, zeros: np.ndarray, poles: np.ndarray, gain: float) -> Rational:
        """Validated factored system (see :func:`zpk`, which returns its python-control form).

        Parameters
        ----------
        zeros, poles : numpy.ndarray
            Zeros and poles (rad/s; complex ones in conjugate pairs).
        gain : float
            ``k`` in ``k prod(s - z) / prod(s - p)``.
        """
        return _zpk_rational(zeros, poles, gain)

    @classmethod
    def series(cls, *systems: SystemLike) -> Rational:
        """The product ``G1 G2 ...`` in the numerically best form of its factors (see :func:`series`).

        Parameters
        ----------
        *systems : SystemLike
            The factors (improper ones allowed).
        """
        return _series_rational(systems)

    def scaled(self, k: float) -> Rational:
        """The system ``k * G``.

        Parameters
        ----------
        k : float
            The gain.
        """
        ss = None
        if self.ss is not None:
            ss = type(self.ss)(self.ss.A, self.ss.B, k * self.ss.C, k * self.ss.D)
        zpk_ = None
        if self.zpk is not None:
            zpk_ = (self.zpk[0], self.zpk[1], float(k * self.zpk[2]))
        gain = Rational(np.array([float(k)]), np.array([1.0]))
        return Rational(k * self.num, self.den, ss, zpk_, product_factors((self, gain)))


def zpk_eval(zeros: np.ndarray, poles: np.ndarray, gain: float, s, *, ordered: bool = False) -> np.ndarray:
    """``k prod(s - z) / prod(s - p)`` at complex points, factored (no overflow at high order).

    Zeros and poles are paired by magnitude so that the running products
    neither overflow nor underflow for high orders and far poles.

    Parameters
    ----------
    zeros, poles : numpy.ndarray
        Finite zeros and poles.
    gain : float
        The gain ``k``.
    s : array_like
        Complex points.
    ordered : bool
        Whether ``zeros`` and ``poles`` are already sorted by magnitude (as
        :func:`magnitude_ordered` returns them): then they are not sorted again.
    """
    s = np.asarray(s, dtype=complex)
    flat = s.ravel()
    if gain == 0.0:
        return np.zeros(s.shape, dtype=complex)
    z, p = (zeros, poles) if ordered else magnitude_ordered(zeros, poles)
    m = min(z.size, p.size)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = np.full(flat.shape, gain, dtype=complex)
        if m:
            out *= np.prod((flat[:, None] - z[None, :m]) / (flat[:, None] - p[None, :m]), axis=1)
        if p.size > m:
            out /= np.prod(flat[:, None] - p[None, m:], axis=1)
        if z.size > m:
            out *= np.prod(flat[:, None] - z[None, m:], axis=1)
    return out.reshape(s.shape)


def magnitude_ordered(zeros: np.ndarray, poles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(zeros, poles)`` each sorted by magnitude: the pairing :func:`zpk_eval` evaluates.

    Parameters
    ----------
    zeros, poles : numpy.ndarray
        Finite zeros and poles.
    """
    return zeros[np.argsort(np.abs(zeros))], poles[np.argsort(np.abs(poles))]


def _sections(roots: np.ndarray) -> list[np.ndarray]:
    """Real monic factors of degree 2 (complex pairs, then real pairs) and at most one of degree 1."""
    cplx = np.sort_complex(roots[roots.imag > 0])
    real = np.sort(roots[roots.imag == 0.0].real)
    out = [np.array([1.0, -2.0 * r.real, abs(r) ** 2]) for r in cplx]
    for i in range(0, len(real) - 1, 2):
        out.append(np.array([1.0, -(real[i] + real[i + 1]), real[i] * real[i + 1]]))
    if len(real) % 2:
        out.append(np.array([1.0, -real[-1]]))
    return out


def zpk_realization(zeros: np.ndarray, poles: np.ndarray, gain: float):
    """A real state-space realization ``(A, B, C, d)`` of a proper zpk system as a cascade.

    Each section is a first- or second-order factor of the denominator with at
    most as many zeros; sections are matched by natural frequency and chained,
    so no polynomial of high degree is ever formed.

    Parameters
    ----------
    zeros, poles : numpy.ndarray
        Finite zeros and poles (conjugate pairs exact), at most as many zeros as poles.
    gain : float
        The gain.
    """
    den_s = sorted(_sections(poles), key=lambda c: abs(c[-1]) ** (1.0 / (len(c) - 1)))
    num_s = sorted(_sections(zeros), key=lambda c: abs(c[-1]) ** (1.0 / (len(c) - 1)))
    # assign numerator sections to denominator sections of enough degree, in order of frequency
    slots = [[] for _ in den_s]
    room = [len(c) - 1 for c in den_s]
    for ns in sorted(num_s, key=lambda c: -(len(c) - 1)):
        deg = len(ns) - 1
        j = next((j for j in range(len(den_s)) if room[j] >= deg), None)
        if j is None:
            raise InvalidSystemError("improper zpk system: more zeros than poles")
        slots[j].append(ns)
        room[j] -= deg
    n = len(poles)
    A = np.zeros((n, n))
    B = np.zeros(n)
    C = np.zeros(n)
    if n == 0:
        return A, B, C, float(gain)
    m = len(den_s)
    g = abs(gain) ** (1.0 / m) if gain != 0.0 else 0.0
    pos = 0
    first = True
    d_prev = 1.0  # feedthrough of the sections chained so far
    for den, nums in zip(den_s, slots):
        num = np.array([1.0])
        for ns in nums:
            num = np.polymul(num, ns)
        k = g * (np.sign(gain) if first else 1.0)
        first = False
        num = k * np.concatenate([np.zeros(len(den) - len(num)), num])
        a, b, c, dd = companion(num, den)
        q = a.shape[0]
        b, c, dd = b[:, 0], c[0, :], float(dd)
        # x' = A x + B u ; chain: new section input = previous output y = C x + d u
        sl = slice(pos, pos + q)
        A[sl, sl] = a
        if pos:
            A[sl, :pos] = np.outer(b, C[:pos])
            B[sl] = b * d_prev
            C[:pos] = dd * C[:pos]
        else:
            B[sl] = b
        C[sl] = c
        d_prev = dd * d_prev
        pos += q
    return A, B, C, float(d_prev)


def zpk(zeros: Sequence[complex], poles: Sequence[complex], gain: float) -> control.StateSpace:
    """A validated system ``gain * prod(s - z) / prod(s - p)`` kept in factored form.

    Parameters
    ----------
    zeros, poles : sequence of complex
        Finite zeros and poles; complex ones in exactly conjugate pairs.
    gain : float
        Real gain ``k`` (the leading coefficient of the numerator).

    Returns
    -------
    control.StateSpace
        A cascade of first/second-order sections (no polynomial of high degree is
        formed) carrying the exact ``(zeros, poles, gain)`` as its ``synth_zpk``
        attribute: evaluation, poles, zeros and every analysis of synth use the
        factors, never the realization or expanded coefficients.

    Raises
    ------
    InvalidSystemError
        For NaN/inf entries, complex roots without their conjugate, a complex
        gain, or more zeros than poles.
    """
    return _zpk_rational(zeros, poles, gain).to_ss()


def _zpk_rational(zeros, poles, gain: float) -> Rational:
    try:
        z = np.atleast_1d(np.asarray(zeros, dtype=complex)).ravel()
        p = np.atleast_1d(np.asarray(poles, dtype=complex)).ravel()
    except (TypeError, ValueError) as exc:
        raise InvalidSystemError(f"zeros and poles must be numbers: {exc}") from None
    if not (np.all(np.isfinite(z)) and np.all(np.isfinite(p))):
        raise InvalidSystemError("zeros and poles must be finite (no NaN or inf)")
    k = _real_array([gain], "the gain")[0]
    for roots, what in ((z, "zeros"), (p, "poles")):
        if not _conjugate_closed(roots):
            raise InvalidSystemError(f"the complex {what} must come in exact conjugate pairs")
    z, p = _realify(z), _realify(p)
    if k == 0.0:
        z = np.zeros(0, complex)
    if len(z) > len(p):
        raise InvalidSystemError(f"system is improper ({len(z)} zeros > {len(p)} poles)")
    with np.errstate(over="ignore", invalid="ignore"):
        num = (k * np.real(np.poly(z))) if len(z) else np.array([k])
        den = np.real(np.poly(p)) if len(p) else np.array([1.0])
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        # every later step reads the coefficients too: a system they cannot hold is refused, not guessed
        raise InvalidSystemError(
            f"the expanded coefficients of this zero-pole-gain system overflow the floating-point range "
            f"({len(p)} poles up to |p| = {np.max(np.abs(p)) if len(p) else 0:.3g}, gain {k:.3g}): "
            "express it in other time units (s / alpha) or split it into a series of smaller blocks")
    return Rational(np.atleast_1d(num), np.atleast_1d(den), None, (z, p, float(k)))


def _ss_eval(sys: control.StateSpace, s: np.ndarray) -> np.ndarray:
    """Evaluate a SISO state-space model at complex points by Hessenberg solves."""
    import scipy.linalg as sla

    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    flat = s.ravel()
    out = np.empty(flat.shape, dtype=complex)
    if n == 0:
        out[:] = D[0, 0]
        return out.reshape(s.shape)
    H, Q = sla.hessenberg(A, calc_q=True)
    Bh = Q.T @ B[:, 0]
    Ch = C[0, :] @ Q
    eye = np.eye(n)
    for i, si in enumerate(flat):
        x = np.linalg.solve(si * eye - H, Bh)
        out[i] = Ch @ x + D[0, 0]
    return out.reshape(s.shape)


def ss_relative_degree(A: np.ndarray, B: np.ndarray, C: np.ndarray, d: float) -> int:
    """Relative degree of ``C (sI - A)^{-1} B + d`` from its structure.

    ``0`` when ``d != 0``; otherwise the index of the first Markov parameter
    ``C A^{k-1} B`` that is not zero relative to ``|C| |A|^{k-1} |B|``, computed
    on the realization scaled to unit frequency (so the test does not depend
    on the time unit); ``n + 1`` for the zero system.

    Parameters
    ----------
    A : numpy.ndarray
        ``n x n`` state matrix.
    B, C : numpy.ndarray
        Input and output vectors (length ``n``).
    d : float
        Feedthrough.
    """
    n = A.shape[0]
    if d != 0.0:
        return 0
    if n == 0 or not np.any(B) or not np.any(C):
        return n + 1
    An = A / max(float(np.max(np.abs(A))), np.finfo(float).tiny)
    v = B / np.linalg.norm(B)
    c = C / np.linalg.norm(C)
    for k in range(1, n + 1):
        if abs(c @ v) > 1e-12 * np.linalg.norm(v):
            return k
        v = An @ v
        if not np.any(v):
            break
    return n + 1


def as_rational(sys: SystemLike, name: str = "system", allow_improper: bool = False) -> Rational:
    """Validate a SISO system and return it as a :class:`Rational` (synth's internal form).

    The algorithms of synth work on this form; what they hand back to users is
    always a python-control object (:func:`as_control`, :func:`series`, :func:`zpk`).

    Parameters
    ----------
    sys : control.TransferFunction, control.StateSpace, Rational or (num, den)
        The system.  Coefficient sequences are highest power first.  Use
        :func:`zpk` for a system in factored form.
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
        For MIMO or discrete-time systems, NaN/inf coefficients, complex
        coefficients (unless every imaginary part is exactly zero), a zero
        denominator, or an improper system unless ``allow_improper``.

    Notes
    -----
    Degrees are decided structurally: only leading coefficients that are
    exactly zero are removed, and for a state-space model the numerator
    degree follows from ``D`` and the Markov parameters.
    """
    if isinstance(sys, Rational):
        if not allow_improper and not sys.is_proper:
            raise InvalidSystemError(f"{name} is improper")
        return sys
    r = _as_rational(sys, name, allow_improper)
    made_of = getattr(sys, FACTORS_ATTRIBUTE, None)
    if made_of and not r.factors:
        r = replace(r, factors=tuple(made_of))
    return r


def _as_rational(sys: SystemLike, name: str, allow_improper: bool) -> Rational:
    ss = None
    factors = getattr(sys, ZPK_ATTRIBUTE, None) if _is_instance(sys, "StateSpace") else None
    if factors is not None:  # built by synth from factors: the factors are exact, the realization is not
        r = _zpk_rational(*factors)
        if not allow_improper and not r.is_proper:
            raise InvalidSystemError(f"{name} is improper")
        return r
    if _is_instance(sys, "StateSpace"):
        import control

        if sys.ninputs != 1 or sys.noutputs != 1:
            raise InvalidSystemError(f"{name} must be SISO, got {sys.noutputs}x{sys.ninputs}")
        if not sys.isctime():
            raise InvalidSystemError(f"{name} must be continuous-time")
        mats = {}
        for m, label in ((sys.A, "A"), (sys.B, "B"), (sys.C, "C"), (sys.D, "D")):
            mats[label] = _real_array(m, f"{name} (matrix {label}) entries").reshape(np.shape(m))
        ss = control.StateSpace(mats["A"], mats["B"], mats["C"], mats["D"])
        n = ss.nstates
        A = np.asarray(ss.A, dtype=float).reshape(n, n)
        d = float(np.asarray(ss.D, dtype=float)[0, 0])
        rd = ss_relative_degree(A, np.asarray(ss.B, float).reshape(n), np.asarray(ss.C, float).reshape(n), d)
        if n == 0:
            num, den = np.array([d]), np.array([1.0])
        else:
            tf = control.ss2tf(ss)
            den = np.atleast_1d(np.asarray(tf.den[0][0], dtype=float))
            num = np.atleast_1d(np.asarray(tf.num[0][0], dtype=float))
            num = np.concatenate([np.zeros(len(den) - len(num)), num]) if len(num) < len(den) else num
            # the structural numerator degree n - rd: drop the round-off above it
            num = num[rd:] if rd <= n else np.zeros(1)
    elif _is_instance(sys, "TransferFunction"):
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
    num = _real_array(num, f"{name} numerator coefficients").ravel()
    den = _real_array(den, f"{name} denominator coefficients").ravel()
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
    """Validate ``sys`` and return it as a :class:`control.TransferFunction`.

    Parameters
    ----------
    sys : control.TransferFunction, control.StateSpace or (num, den)
        The system.
    name : str
        What to call the system in error messages.
    """
    if _is_instance(sys, "TransferFunction"):
        as_rational(sys, name)
        return sys
    return as_rational(sys, name).to_tf()


def as_ss(sys: SystemLike, name: str = "system") -> control.StateSpace:
    """Validate ``sys`` and return a state-space realization of it.

    Parameters
    ----------
    sys : control.TransferFunction, control.StateSpace or (num, den)
        The system (proper).
    name : str
        What to call the system in error messages.
    """
    return as_rational(sys, name).to_ss()


def as_control(sys: SystemLike, name: str = "system",
               allow_improper: bool = False) -> control.TransferFunction | control.StateSpace:
    """Validate ``sys`` and return it as a python-control object.

    Parameters
    ----------
    sys : control.TransferFunction, control.StateSpace or (num, den)
        The system.
    name : str
        What to call the system in error messages.
    allow_improper : bool
        Accept a numerator of higher degree than the denominator.

    Returns
    -------
    control.TransferFunction or control.StateSpace
        A python-control object given as one is returned unchanged; coefficients give a
        ``TransferFunction``; a factored system a ``StateSpace`` with ``synth_zpk``.
    """
    r = as_rational(sys, name, allow_improper=allow_improper)
    if _is_instance(sys, "TransferFunction") or _is_instance(sys, "StateSpace"):
        return sys
    return r.to_control()


def tf_from_coeffs(num: Sequence[float], den: Sequence[float]) -> control.TransferFunction:
    """A validated :class:`control.TransferFunction` from coefficient lists.

    Parameters
    ----------
    num, den : sequence of float
        Coefficients, highest power first.

    Returns
    -------
    control.TransferFunction
    """
    return as_rational((num, den), "controller").to_tf()


def coeffs_to_lists(sys: SystemLike) -> dict:
    """``{"num": [...], "den": [...]}`` (highest power first) for JSON output.

    Parameters
    ----------
    sys : control.TransferFunction, control.StateSpace or (num, den)
        The system (improper allowed).

    Returns
    -------
    dict
    """
    r = as_rational(sys, allow_improper=True)
    return {"num": [float(c) for c in r.num], "den": [float(c) for c in r.den]}


def series(*systems: SystemLike) -> control.TransferFunction | control.StateSpace:
    """Product ``G1 G2 ...`` of SISO systems, as a python-control object.

    Parameters
    ----------
    *systems : control.TransferFunction, control.StateSpace or (num, den)
        The factors (improper ones allowed).

    Returns
    -------
    control.TransferFunction or control.StateSpace
        A ``TransferFunction`` (polynomial product) when every factor is known by its
        coefficients.  A ``StateSpace`` when a factor is in state space (the state-space
        product, coefficient factors realized in companion form) or factored (:func:`zpk`):
        then the product is formed from the factors' zeros, poles and gains and returned as
        a cascade realization carrying the exact factors (``synth_zpk``), so no high-order
        polynomial is ever expanded.  An improper product is always a ``TransferFunction``.
        Every analysis of synth accepts the result unchanged; python-control operations
        (``control.feedback``, ``control.stability_margins``, ``L * C``) work on it.
    """
    r = _series_rational(systems)
    out = r.to_control()
    if r.factors:
        setattr(out, FACTORS_ATTRIBUTE, r.factors)
    return out


def _series_rational(systems) -> Rational:
    rs = [as_rational(s, allow_improper=True) for s in systems]
    product = _rounded_product(rs)
    if len(rs) < 2:
        return product
    return replace(product, factors=product_factors(rs))


def product_factors(rs: Sequence[Rational]) -> tuple[Rational, ...]:
    """The factors of the product of ``rs`` for :attr:`Rational.factors` (a product's own factors flattened in).

    Parameters
    ----------
    rs : sequence of Rational
        The validated factors.

    Returns
    -------
    tuple of Rational
    """
    return tuple(f for r in rs for f in (r.factors or (r,)))


def _rounded_product(rs: list[Rational]) -> Rational:
    """The product of validated factors in floats (the numerically best form of its factors)."""
    if any(r.zpk is not None for r in rs):
        z = np.concatenate([r.zeros() for r in rs])
        p = np.concatenate([r.poles() for r in rs])
        k = float(np.prod([r.gain() for r in rs]))
        return _zpk_rational(z, p, k) if k != 0.0 else _zpk_rational([], p, 0.0)
    if any(r.ss is not None for r in rs) and all(r.ss is not None or r.is_proper for r in rs):
        import control

        out = None
        for r in rs:
            part = r.ss if r.ss is not None else r.to_ss()
            out = part if out is None else control.series(out, part)
        return as_rational(out)
    num = np.array([1.0])
    den = np.array([1.0])
    for r in rs:
        num = np.polymul(num, r.num)
        den = np.polymul(den, r.den)
    return as_rational((num, den), allow_improper=True)
