"""Exact rational arithmetic on a loop's own data: where ``|L(jw)|`` stands against a level.

Every float of a system's data (a coefficient, a root, a matrix entry) is a
rational number, so ``|L(jw)|^2 - level^2`` at a float frequency ``w`` has an
exact sign, and so does the number of frequencies in an interval where it
vanishes.  This module computes both with :class:`fractions.Fraction`: the
decision of the analyses where a float reading of ``|L|`` lies within its
round-off of the level (a touch of ``|L| = 1`` to 1e-15, which designs that
maximize a delay margin produce), independent of the time unit and of the
evaluation's rounding.

With ``x = w^2`` the function is ``E(x) / |den(jw)|^2`` with the polynomial
``E(x) = |num(jw)|^2 - level^2 |den(jw)|^2``,
real-coefficient and even in ``w`` for real systems, so everything works on
``E`` as a polynomial in ``x``.  Its real roots in an interval are isolated by
bisection with Descartes' rule of signs on the Möbius-transformed polynomial
(the Vincent-Collins-Akritas method, in integers: 0.17 s for a touch at degree
47) and counted exactly by a Sturm sequence (distinct roots, multiple ones
once; primitive pseudo-remainders in integers, whose cost grows fast with the
degree: 0.3 s at 20, 3 s at 30, so callers keep it to moderate orders).

A factor is given as one of

- ``("coefficients", num, den)``: coefficients, highest power first;
- ``("zpk", zeros, poles, gain)``: complex roots in exact conjugate pairs;
- ``("ss", A, B, C, D)``: a SISO realization (the transfer function from two
  characteristic polynomials by Berkowitz's division-free algorithm, exact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Sequence

import numpy as np

from ..errors import InvalidSystemError

__all__ = ["CommonRootError", "LevelExcess", "RealRootSigns", "closed_loop_polynomial", "hurwitz",
           "hurwitz_polynomial", "magnitude_squared", "nonnegative_real_root_signs", "right_half_plane_roots",
           "root_counts"]

Poly = list  # list[Fraction], lowest power first


def _trim(p: Poly) -> Poly:
    while len(p) > 1 and p[-1] == 0:
        p.pop()
    return p


def _mul(a: Poly, b: Poly) -> Poly:
    out = [Fraction(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        if x == 0:
            continue
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def _sub(a: Poly, b: Poly) -> Poly:
    n = max(len(a), len(b))
    a = a + [Fraction(0)] * (n - len(a))
    b = b + [Fraction(0)] * (n - len(b))
    return _trim([x - y for x, y in zip(a, b)])


def _scale(a: Poly, k: Fraction) -> Poly:
    return [k * x for x in a]


def _frac(x) -> Fraction:
    return Fraction(float(x))


def _add(a: Poly, b: Poly) -> Poly:
    n = max(len(a), len(b))
    return _trim([(a[i] if i < len(a) else 0) + (b[i] if i < len(b) else 0) for i in range(n)])


def _coefficient_magnitude(low: Poly) -> Poly:
    """``|c(jw)|^2`` as a polynomial in ``x = w^2`` (``c`` real, coefficients lowest power first).

    ``c(jw) = R(x) + j w I(x)`` with ``R`` from the even powers and ``I`` from the
    odd ones (signs ``(-1)^(k/2)``, ``(-1)^((k-1)/2)``), so ``|c|^2 = R^2 + x I^2``.
    """
    R = [(-1) ** (k // 2) * low[k] for k in range(0, len(low), 2)] or [Fraction(0)]
    I = [(-1) ** (k // 2) * low[k] for k in range(1, len(low), 2)] or [Fraction(0)]
    return _add(_mul(R, R), [Fraction(0)] + _mul(I, I))


def _float_coefficients(c: Sequence[float]) -> Poly:
    """Float coefficients, highest power first, as exact fractions lowest power first."""
    return [_frac(v) for v in reversed(list(np.asarray(c, dtype=float).ravel()))]


def _ss_coefficients(A, B, C, D) -> tuple[Poly, Poly]:
    """Numerator and denominator of ``C (sI - A)^{-1} B + D`` in exact arithmetic, lowest power first.

    For one input and output ``det(sI - A + B C) = det(sI - A) (1 + C (sI - A)^{-1} B)``,
    so ``num = D den + char(A - B C) - char(A)`` with ``den = char(A)``: two
    characteristic polynomials, each by Berkowitz's division-free algorithm on the
    matrix scaled to integers (0.1 s at order 24, against 3 s for Faddeev-LeVerrier
    in fractions).
    """
    A = [[_frac(v) for v in row] for row in np.asarray(A, dtype=float)]
    n = len(A)
    b = [_frac(v) for v in np.asarray(B, dtype=float).reshape(n)]
    c = [_frac(v) for v in np.asarray(C, dtype=float).reshape(n)]
    d = _frac(np.asarray(D, dtype=float).reshape(-1)[0])
    den = _charpoly(A)
    closed = _charpoly([[A[i][j] - b[i] * c[j] for j in range(n)] for i in range(n)])
    num = [d * x + (y - x) for x, y in zip(den, closed)]
    return list(reversed(num)), list(reversed(den))


def _charpoly(F: list[list[Fraction]]) -> Poly:
    """``det(sI - F)`` of a rational matrix, highest power first: Berkowitz on ``q F`` in integers.

    With ``q`` the common denominator, ``det(sI - F) = q^-n det(q s I - q F)``, so the
    ``k``-th coefficient is that of the integer matrix divided by ``q^k``.
    """
    q = 1
    for row in F:
        for x in row:
            q = q * x.denominator // math.gcd(q, x.denominator)
    coeffs = _berkowitz([[int(x * q) for x in row] for row in F])
    return [Fraction(a, q ** k) for k, a in enumerate(coeffs)]


def _berkowitz(A: list[list[int]]) -> list[int]:
    """Characteristic polynomial ``det(tI - A)`` of an integer matrix, highest power first.

    Berkowitz's algorithm: with ``A_r`` the leading ``r x r`` block, ``S`` the column
    and ``R`` the row that border it and ``a`` the corner, the coefficients of
    ``A_(r+1)`` are the Toeplitz product of ``(1, -a, -R S, -R A_r S, ...)`` with
    those of ``A_r``; no division anywhere.
    """
    n = len(A)
    p = [1]
    for r in range(n):
        a = A[r][r]
        if r == 0:
            p = [1, -a]
            continue
        S = [A[i][r] for i in range(r)]
        R = [A[r][j] for j in range(r)]
        col = [1, -a]
        v = S
        for k in range(r):
            col.append(-sum(R[i] * v[i] for i in range(r)))
            if k < r - 1:
                v = [sum(A[i][j] * v[j] for j in range(r)) for i in range(r)]
        p = [sum(col[i - j] * p[j] for j in range(max(0, i - r - 1), min(i, r) + 1)) for i in range(r + 2)]
    return p


def _roots_polynomial(roots: Sequence[complex]) -> Poly:
    """``prod (s - r)`` for a set of roots closed under exact conjugation, lowest power first."""
    out: Poly = [Fraction(1)]
    for r in roots:
        r = complex(r)
        a, b = _frac(r.real), _frac(r.imag)
        if b == 0:
            out = _mul(out, [-a, Fraction(1)])
        elif b > 0:
            out = _mul(out, [a * a + b * b, -2 * a, Fraction(1)])
    return out


def _factor_polynomials(factor: tuple) -> tuple[Poly, Poly]:
    """Numerator and denominator of one factor, exact, lowest power first."""
    kind = factor[0]
    if kind == "coefficients":
        _, num, den = factor
        return _float_coefficients(num), _float_coefficients(den)
    if kind == "zpk":
        _, zeros, poles, gain = factor
        return _scale(_roots_polynomial(zeros), _frac(gain)), _roots_polynomial(poles)
    if kind == "ss":
        _, A, B, C, D = factor
        if np.asarray(A).size == 0:
            return [_frac(np.asarray(D, dtype=float).reshape(-1)[0])], [Fraction(1)]
        return _ss_coefficients(A, B, C, D)
    raise ValueError(f"unknown factor kind {kind!r}")


def _factor_magnitudes(factor: tuple) -> tuple[Poly, Poly]:
    num, den = _factor_polynomials(factor)
    return _coefficient_magnitude(num), _coefficient_magnitude(den)


def _product(factors: Sequence[tuple], part) -> tuple[Poly, Poly]:
    """The products of ``part(factor) = (num, den)`` over ``factors`` (factor by factor: the magnitudes
    of small factors multiplied are cheaper than the magnitude of their product, 25 % at order 47)."""
    num: Poly = [Fraction(1)]
    den: Poly = [Fraction(1)]
    for f in factors:
        n, d = part(f)
        num, den = _mul(num, n), _mul(den, d)
    return num, den


def closed_loop_polynomial(factors: Sequence[tuple]) -> Poly:
    """``den + num`` of the product of ``factors`` (the loop closed at zero delay), exact, lowest power first.

    Parameters
    ----------
    factors : sequence of tuple
        The factors of the open loop (see the module docstring for their forms).

    Returns
    -------
    list of fractions.Fraction
        The characteristic polynomial, trailing zero powers dropped.
    """
    num, den = _product(factors, _factor_polynomials)
    return _trim(_add(num, den))


def right_half_plane_roots(p: Poly) -> int | None:
    """Roots of ``p`` in the open right half-plane, by the Routh array in integers, or ``None``.

    Fraction-free: each new row is ``sign(b0) (b0 a[i+1] - a0 b[i+1])`` (the textbook row times
    ``|b0| > 0``, so every sign is the textbook one) divided by its positive gcd.  In the regular
    case (no zero in the first column) the number of sign changes down the first column is the
    number of roots with positive real part, and none lies on the imaginary axis.  A zero in the
    first column (a root on the axis, roots placed symmetrically about the origin, or a
    degenerate array) returns ``None``: the caller decides those another way.

    Parameters
    ----------
    p : list of fractions.Fraction
        Coefficients, lowest power first (leading coefficient nonzero).

    Returns
    -------
    int or None
    """
    q = _integer(_trim(list(p)))
    if len(q) <= 1:
        return 0 if q and q[0] != 0 else None
    if q[-1] < 0:
        q = [-c for c in q]
    high = q[::-1]
    rows = [high[0::2], high[1::2]]
    n = len(q) - 1
    while len(rows) < n + 1:
        a, b = rows[-2], rows[-1]
        if not b or b[0] == 0:
            return None
        b0, a0 = b[0], a[0]
        sg = 1 if b0 > 0 else -1
        new = [sg * (b0 * (a[i + 1] if i + 1 < len(a) else 0) - a0 * (b[i + 1] if i + 1 < len(b) else 0))
               for i in range(len(a) - 1)]  # a is never shorter than 2 while a row is missing
        g = 0
        for c in new:
            g = math.gcd(g, c)
        rows.append([c // g for c in new] if g > 1 else new)
    first = [r[0] if r else 0 for r in rows]
    if any(c == 0 for c in first):
        return None
    return sum(1 for x, y in zip(first, first[1:]) if (x > 0) != (y > 0))


def _remainder_sequence(a: list[int], b: list[int]) -> list[list[int]]:
    """The Sturm (signed remainder) sequence of ``a, b`` in integers, up to their gcd.

    ``a, b, -prem(a, b), ...``: each pseudo-remainder by a positive multiplier (``|lc|^k``),
    negated and divided by its positive content, so every sign is that of the textbook
    sequence.  The last entry is ``gcd(a, b)`` up to a positive factor.
    """
    seq = [_primitive(list(a)), _primitive(list(b))]
    while len(seq[-1]) > 1:  # a constant ends it: 0 (b = 0) or the gcd 1
        r = _pseudo_remainder(seq[-2], seq[-1])
        if not any(r):
            break
        seq.append(_primitive([-c for c in r]))
    return seq


def _variations_at_infinity(seq: list[list[int]], side: int) -> int:
    """Sign changes of the sequence at ``+inf`` (``side = 1``) or ``-inf`` (``side = -1``)."""
    return _variations([c[-1] * (side ** (len(c) - 1)) for c in seq if any(c)])


def _cauchy_index(num: list[int], den: list[int]) -> int:
    """The Cauchy index of ``num / den`` over the whole real line (Sturm: ``V(-inf) - V(+inf)``)."""
    seq = _remainder_sequence(den, num)
    return _variations_at_infinity(seq, -1) - _variations_at_infinity(seq, 1)


def _real_roots_with_multiplicity(p: list[int]) -> int:
    """Real roots of the integer polynomial ``p`` counted with multiplicity, exactly.

    Sturm's theorem counts distinct roots (``p, p', ...``); the roots of ``gcd(p, p')`` are those
    of multiplicity two or more, each once less, so the counts of the successive gcds add up.
    """
    total = 0
    while len(p) > 1:
        dp = _primitive([k * c for k, c in enumerate(p)][1:])
        seq = _remainder_sequence(p, dp)
        total += _variations_at_infinity(seq, -1) - _variations_at_infinity(seq, 1)
        p = seq[-1] if len(seq[-1]) > 1 else [1]
    return total


def _exact_quotient(p: list[int], g: list[int]) -> list[int]:
    """``p / g`` for an exact divisor ``g`` of ``p`` (long division in Fractions), primitive integers."""
    q = [Fraction(0)] * (len(p) - len(g) + 1)
    r = [Fraction(c) for c in p]
    for k in range(len(q) - 1, -1, -1):
        q[k] = r[k + len(g) - 1] / g[-1]
        for i, c in enumerate(g):
            r[k + i] -= q[k] * c
    if any(r[:len(g) - 1]):
        raise ArithmeticError("not an exact divisor")
    return _primitive(_integer(q))


def _axis_parts(p: list[int]) -> tuple[list[int], list[int]]:
    """``(U, V)`` with ``p(jw) = U(w) + j V(w)``, integer polynomials in ``w`` (lowest power first)."""
    U = [0] * len(p)
    V = [0] * len(p)
    for k, c in enumerate(p):
        sign = -1 if (k // 2) % 2 else 1      # j^k = (-1)^(k//2) times 1 (k even) or j (k odd)
        (U if k % 2 == 0 else V)[k] = sign * c
    return _primitive(U or [0]), _primitive(V or [0])


def root_counts(p: Poly) -> tuple[int, int]:
    """``(open right half-plane, imaginary axis)`` root counts of ``p`` with multiplicity, exact in every case.

    The Routh array decides a polynomial whose first column has no zero; this decides the
    singular ones too, from ``p(jw) = U(w) + j V(w)``:

    - ``D = gcd(U, V)`` holds the roots ``s`` of ``p`` whose mirror ``-s`` is a root as well (a
      common zero of ``U`` and ``V`` is a zero of ``p(jw)`` and of ``p(-jw)``): its real roots are
      the imaginary-axis roots of ``p``, its other roots come in pairs ``s, -s``, one on each side.
      The axis roots are counted with multiplicity by Sturm sequences of ``D`` and its successive
      gcds with the derivative.
    - ``q = p / d``, ``d(s) = D(-js)`` (real: ``D`` is even or odd), has no root on the axis, so the
      argument of ``q(jw)`` turns by ``pi (n_- - n_+)`` as ``w`` runs over the real line, which is
      ``-pi`` times the Cauchy index of ``V_q / U_q`` (degree of ``q`` even) or ``pi`` times that of
      ``U_q / V_q`` (odd), each by a Sturm sequence in integers.

    Parameters
    ----------
    p : list of fractions.Fraction
        Coefficients, lowest power first, not all zero.

    Returns
    -------
    (int, int)
        Roots with positive real part, roots on the imaginary axis (each with multiplicity).
    """
    q = _primitive(_integer(_trim(list(p))))
    if len(q) <= 1:
        if not q or q[0] == 0:
            raise ValueError("the zero polynomial has no root count")
        return 0, 0
    U, V = _axis_parts(q)
    if not any(U) or not any(V):
        D = V if not any(U) else U
    else:
        D = _remainder_sequence(U, V)[-1]
    axis = off = 0
    if len(D) > 1:
        n0 = len(D) - 1
        if any(c for k, c in enumerate(D) if (k - n0) % 2):
            raise ArithmeticError("gcd(U, V) is neither even nor odd")
        d = [c * (-1 if ((k - n0) // 2) % 2 else 1) if (k - n0) % 2 == 0 else 0 for k, c in enumerate(D)]
        q = _exact_quotient(q, _primitive(d))
        axis = _real_roots_with_multiplicity(_primitive(list(D)))
        off = (n0 - axis) // 2
    m = len(q) - 1
    if m == 0:
        return off, axis
    Uq, Vq = _axis_parts(q)
    balance = -_cauchy_index(Vq, Uq) if m % 2 == 0 else _cauchy_index(Uq, Vq)   # n_- - n_+ of q
    return (m - balance) // 2 + off, axis


def hurwitz(factors: Sequence[tuple]) -> bool:
    """Whether every pole of the product of ``factors`` lies in the open left half-plane, exactly.

    A factor given by its poles is read directly (its poles are exact numbers); any other by the
    Routh array of its denominator in integers (:func:`right_half_plane_roots`).  A zero in the
    first column means "not Hurwitz": the first column of a Hurwitz polynomial is all positive
    (Routh-Hurwitz), so a pole on the imaginary axis, a pair placed symmetrically about it and a
    degenerate array are all decided, none left open.

    Parameters
    ----------
    factors : sequence of tuple
        The factors (see the module docstring for their forms).

    Returns
    -------
    bool
    """
    for f in factors:
        if f[0] == "zpk":
            if not all(complex(p).real < 0 for p in np.asarray(f[2]).ravel()):
                return False
        elif right_half_plane_roots(_factor_polynomials(f)[1]) != 0:
            return False
    return True


def hurwitz_polynomial(coefficients: Sequence[float]) -> bool:
    """Whether every root of the polynomial lies in the open left half-plane, exactly (Routh, integers).

    Parameters
    ----------
    coefficients : sequence of float
        Coefficients, highest power first (leading ones that are zero are dropped; a constant
        nonzero polynomial is Hurwitz).

    Returns
    -------
    bool
    """
    return hurwitz((("coefficients", (1.0,), tuple(float(c) for c in coefficients)),))


def magnitude_squared(factors: Sequence[tuple]) -> tuple[Poly, Poly]:
    """``(|num(jw)|^2, |den(jw)|^2)`` of the product of ``factors``, exact, as polynomials in ``x = w^2``.

    Parameters
    ----------
    factors : sequence of tuple
        The factors of the system (see the module docstring for their forms).

    Returns
    -------
    tuple of list of fractions.Fraction
        The two polynomials, lowest power first.
    """
    num, den = _product(factors, _factor_magnitudes)
    return _trim(num), _trim(den)


class LevelExcess:
    """``E(x) = |num(jw)|^2 - level^2 |den(jw)|^2`` (``x = w^2``) of a system, exact.

    ``E`` has the sign of ``|L(jw)| - level`` wherever ``den(jw) != 0``.

    Parameters
    ----------
    factors : sequence of tuple
        The system as a product of factors (module docstring).
    level : float
        The level (a float, taken exactly).
    """

    def __init__(self, factors: Sequence[tuple], level: float) -> None:
        num, den = magnitude_squared(factors)
        lv = _frac(level)
        self.poly: Poly = _sub(num, _scale(den, lv * lv))
        # E times a positive integer, with coprime integer coefficients: what every sign, count and
        # transform below works on
        self._int: list[int] = _primitive(_integer(self.poly))
        self._sturm: list[list[int]] | None = None

    @property
    def degree(self) -> int:
        """Degree of ``E`` in ``x`` (``-1`` for ``E = 0``: ``|L|`` equal to the level everywhere)."""
        return -1 if self.poly == [0] else len(self.poly) - 1

    def sign(self, w: float) -> int:
        """The exact sign of ``E(w^2)``: ``+1`` where ``|L(jw)|`` is above the level, ``-1`` below, ``0`` on it.

        Parameters
        ----------
        w : float
            Angular frequency (rad/s), taken exactly.
        """
        return _integer_sign(self._int, _frac(w) ** 2)

    def _sequence(self) -> list[list[int]]:
        """The Sturm sequence of ``E`` (once), in integers: ``E, E', -prem, ...`` up to the gcd.

        Each remainder is a pseudo-remainder by a positive multiplier (``|lc|^k``),
        negated and divided by its content: the signs of a Sturm sequence with the
        coefficient growth of a primitive remainder sequence (Fractions with a
        leading-coefficient normalization grow far faster: 11 s at degree 30).
        """
        if self._sturm is None:
            # ends at gcd(E, E') up to a factor: multiple roots, each counted once
            self._sturm = _remainder_sequence(self._int, [k * c for k, c in enumerate(self._int)][1:] or [0])
        return self._sturm

    def roots_between(self, a: float, b: float) -> int:
        """Number of distinct ``w`` in ``(a, b]`` (``0 <= a < b``) with ``|L(jw)|`` on the level, exact.

        Parameters
        ----------
        a, b : float
            Interval ends (rad/s); ``b`` may be ``inf``.
        """
        if self.degree <= 0:
            return 0
        seq = self._sequence()
        va = _variations([_integer_sign(p, _frac(a) ** 2) for p in seq])
        if b == float("inf"):
            vb = _variations([(p[-1] > 0) - (p[-1] < 0) for p in seq])
        else:
            vb = _variations([_integer_sign(p, _frac(b) ** 2) for p in seq])
        return va - vb

    def descartes_bound(self, a: float, b: float) -> int:
        """Descartes' bound on the roots of ``E`` with ``a < w < b``: exact when it is 0 or 1.

        The sign variations of ``(1 + t)^d E((x_b + x_a t) / (1 + t))`` (``x = w^2``),
        an upper bound on the roots in the open interval with the same parity;
        computed in integers by one scaled shift and one Taylor shift by 1.

        Parameters
        ----------
        a, b : float
            Interval ends (rad/s), ``0 <= a < b < inf``.
        """
        if self.degree <= 0:
            return 0
        return _variations(_mobius(self._int, _frac(a) ** 2, _frac(b) ** 2))

    def root_bound(self) -> float:
        """A float ``w`` above every level crossing (Cauchy's bound on the roots ``x`` of ``E``)."""
        if self.degree <= 0:
            return 0.0
        lead = abs(self.poly[-1])
        x = 1 + max(abs(c) / lead for c in self.poly[:-1])
        return float(x) ** 0.5 * (1 + 1e-6) + 1e-300

    def level_points(self, a: float, b: float) -> tuple[list[float], list[int]]:
        """Every ``w`` in ``(a, b]`` with ``|L(jw)|`` on the level, and the sign of ``E`` on each piece between.

        The roots are isolated by bisection (geometric midpoints) with Descartes'
        rule on each piece (:meth:`descartes_bound`: the Vincent-Collins-Akritas
        method, which needs no Sturm sequence and so stays cheap at high degree)
        and refined to adjacent floats on the exact sign of ``E``; two roots
        closer than float resolution come out as one point (with the signs of the
        pieces beside it, so an even cluster reads as a touch).

        Parameters
        ----------
        a, b : float
            Interval ends (rad/s), ``0 <= a < b < inf``.

        Returns
        -------
        roots : list of float
            Sorted.
        signs : list of int
            ``len(roots) + 1`` exact signs of ``E``: left of the first root (at ``a``'s
            side), between consecutive roots, right of the last one.
        """
        found = sorted(lo if lo == hi else self._refine(lo, hi)
                       for lo, hi in _isolate(self.descartes_bound, self.sign, float(a), float(b)))
        edges = [float(a)] + found + [float(b)]
        signs = []
        for u, v in zip(edges[:-1], edges[1:]):
            mid = 0.5 * (u + v) if u <= 0 or v > 4 * u else (u * v) ** 0.5
            signs.append(self.sign(mid) if u < mid < v else self.sign(v))
        return found, signs

    def _refine(self, lo: float, hi: float) -> float:
        """The root of ``E`` in ``(lo, hi]`` (the only one), to adjacent floats by exact bisection."""
        s_hi = self.sign(hi)
        if s_hi == 0:
            return hi
        s_lo = self.sign(lo)
        while True:
            mid = 0.5 * (lo + hi)
            if not lo < mid < hi:
                return hi if s_lo != s_hi else mid
            s = self.sign(mid)
            if s == 0:
                return mid
            if s == s_hi:
                hi = mid
            elif s_lo != s_hi:
                lo = mid
            else:
                # an even root (a touch) with the same sign on both sides: its location is not
                # needed to decide anything (no crossing), so any point of the interval will do
                return mid


def _integer(p: Poly) -> list[int]:
    """``p`` times a positive integer, with integer coefficients (lowest power first)."""
    den = 1
    for c in p:
        den = den * c.denominator // math.gcd(den, c.denominator)
    return [int(c * den) for c in p]


def _primitive(p: list[int]) -> list[int]:
    """``p`` divided by the (positive) gcd of its coefficients, trailing zero powers dropped."""
    while len(p) > 1 and p[-1] == 0:
        p = p[:-1]
    g = 0
    for c in p:
        g = math.gcd(g, c)
    return [c // g for c in p] if g > 1 else list(p)


def _pseudo_remainder(a: list[int], b: list[int]) -> list[int]:
    """Remainder of ``|lc(b)|^(deg a - deg b + 1) a`` divided by ``b``, in integers (lowest power first)."""
    r = list(a)
    db = len(b) - 1
    lead = b[-1]
    m = abs(lead)
    sgn = 1 if lead > 0 else -1
    while len(r) - 1 >= db and any(r):
        q = r[-1] * sgn          # r * m - q * b cancels the leading term: r[-1] m = q lead
        shift = len(r) - 1 - db
        r = [c * m for c in r]
        for i, c in enumerate(b):
            r[shift + i] -= q * c
        r.pop()
        while len(r) > 1 and r[-1] == 0:
            r.pop()
        if not r:
            r = [0]
    return r


def _integer_sign(p: list[int], x: Fraction) -> int:
    """Sign of the integer polynomial ``p`` at the rational ``x`` (Horner on ``num/den``, exact)."""
    u, v = x.numerator, x.denominator
    acc = 0
    scale = 1
    for c in reversed(p):  # acc = sum_k c_k u^k v^(d-k), built from the top
        acc = acc * u + c * scale
        scale *= v
    # acc = v^d p(x) with the powers of v arranged so the top coefficient carries v^0
    return (acc > 0) - (acc < 0)


def _mobius(p: list[int], xa: Fraction, xb: Fraction) -> list[int]:
    """Coefficients of ``v^d (1 + t)^d p((xb + xa t) / (1 + t))`` (``v`` the common denominator), integers.

    First ``S(y) = v^d p(xa + (xb - xa) y)`` by Horner on the linear factor (``(0, 1)`` in ``y``
    is ``(xa, xb)``), then ``(1 + t)^d S(1 / (1 + t))``: the reversed ``S`` shifted by 1.
    """
    d = len(p) - 1
    v = xa.denominator * xb.denominator // math.gcd(xa.denominator, xb.denominator)
    ua, h = int(xa * v), int((xb - xa) * v)
    S = [p[-1]]
    vk = 1
    for k in range(d - 1, -1, -1):
        vk *= v
        nxt = [0] * (len(S) + 1)
        for i, c in enumerate(S):           # S (ua + h y)
            nxt[i] += c * ua
            nxt[i + 1] += c * h
        nxt[0] += p[k] * vk
        S = nxt
    r = list(reversed(S))                   # lowest power first of S(1/z) z^d, z = 1 + t
    for i in range(d):                      # Taylor shift by 1 (Horner's scheme, additions only)
        for j in range(d - 1, i - 1, -1):
            r[j] += r[j + 1]
    return r


def _variations(signs: list[int]) -> int:
    """Sign changes along a sequence of numbers (zeros skipped)."""
    s = [(x > 0) - (x < 0) for x in signs if x != 0]
    return sum(1 for u, v in zip(s, s[1:]) if u != v)


@dataclass(frozen=True)
class RealRootSigns:
    """The distinct real roots of ``num`` in ``[0, inf)`` and the exact sign of ``den`` at each.

    Attributes
    ----------
    roots : tuple of float
        The roots, sorted, each to adjacent floats (an exact root is returned exactly).
    den_signs : tuple of int
        ``+1`` or ``-1``: the sign of ``den`` at the exact root (never 0: a common root raises).
    den_roots : tuple of float
        The distinct real roots of ``den`` in ``[0, inf)``, sorted, to adjacent floats.
    den_sign_at_infinity : int
        The sign of ``den(s)`` as ``s -> +inf`` (of its leading coefficient).
    """

    roots: tuple
    den_signs: tuple
    den_roots: tuple
    den_sign_at_infinity: int


class CommonRootError(InvalidSystemError):
    """``num`` and ``den`` share a nonnegative real root, or have two within float resolution.

    Parameters
    ----------
    where : float
        The root (the caller's error names it).
    """

    def __init__(self, where: float) -> None:
        super().__init__(f"a common root near s = {where:.6g}")
        self.where = where


def _square_free(p: list[int]) -> list[int]:
    """``p / gcd(p, p')`` in integers (the same distinct roots, each simple), primitive."""
    if len(p) <= 2:
        return _primitive(list(p))
    a, b = _primitive(list(p)), _primitive([k * c for k, c in enumerate(p)][1:])
    while len(b) > 1:
        r = _pseudo_remainder(a, b)
        if not any(r):
            break
        a, b = b, _primitive(r)
    if len(b) == 1:
        return _primitive(list(p))  # coprime with p': already square-free
    return _exact_quotient(p, b)  # b = gcd(p, p') divides p


def _isolate(count, sign, a: float, b: float) -> list[tuple[float, float]]:
    """Isolating intervals of the roots in ``(a, b)`` by bisection with Descartes' rule.

    ``count(lo, hi)`` is Descartes' bound on the open interval (exact when 0 or 1), ``sign(x)``
    the exact sign at a float.  The pieces are split at geometric midpoints (arithmetic ones
    near 0); each interval returned holds exactly one root, or is one float wide, or is
    ``(mid, mid)``: a root exactly at a split point (the halves are open intervals).
    """
    out, stack = [], [(a, b)]
    while stack:
        lo, hi = stack.pop()
        n = count(lo, hi)
        if n == 0:
            continue
        mid = 0.5 * (lo + hi) if lo <= 0 or hi > 4 * lo else (lo * hi) ** 0.5
        if n == 1 or not lo < mid < hi:
            out.append((lo, hi))
            continue
        if sign(mid) == 0:
            out.append((mid, mid))
        stack += [(mid, hi), (lo, mid)]
    return out


def _positive_roots(p: list[int]) -> list[tuple[float, float]]:
    """Isolating intervals ``(lo, hi]`` (floats) of the positive roots of the square-free ``p``, sorted
    (:func:`_isolate` in the polynomial's own variable, up to Cauchy's bound)."""
    if len(p) <= 1:
        return []
    lead = abs(Fraction(p[-1]))
    top = float(1 + max(abs(Fraction(c)) / lead for c in p[:-1])) * (1 + 1e-6) + 1e-300
    return sorted(_isolate(lambda lo, hi: _variations(_mobius(p, Fraction(lo), Fraction(hi))),
                           lambda x: _integer_sign(p, Fraction(x)), 0.0, top))


def _shrink(p: list[int], lo: float, hi: float) -> tuple[float, float]:
    """Halve ``(lo, hi]`` around the one root of ``p`` in it (exact signs)."""
    mid = 0.5 * (lo + hi)
    s_mid = _integer_sign(p, Fraction(mid))
    if s_mid == 0:
        return mid, mid
    if _integer_sign(p, Fraction(hi)) == 0:
        return hi, hi
    return (mid, hi) if s_mid != _integer_sign(p, Fraction(hi)) else (lo, mid)


def _nearest_float(p: list[int], lo: float, hi: float) -> float:
    """The float nearest the one root of ``p`` in ``(lo, hi]`` (refined to adjacent floats first)."""
    while lo != hi and lo < 0.5 * (lo + hi) < hi:
        lo, hi = _shrink(p, lo, hi)
    if lo == hi:
        return hi
    mid = (Fraction(lo) + Fraction(hi)) / 2
    s_mid = _integer_sign(p, mid)
    return lo if s_mid == 0 or s_mid != _integer_sign(p, Fraction(lo)) else hi


def nonnegative_real_root_signs(factors: Sequence[tuple]) -> RealRootSigns:
    """Where the numerator of a system vanishes on ``[0, inf)`` and the exact sign of its denominator there.

    The roots of the square-free part of ``num`` are isolated by Descartes' rule and each
    interval is halved (on exact signs) until ``den`` has no root in it, so the sign of ``den``
    at its ends is its sign at the root. This is what the parity interlacing test needs: the
    real poles between two consecutive real zeros are even in number, counted with multiplicity,
    exactly when ``den`` has the same sign at both.

    Parameters
    ----------
    factors : sequence of tuple
        The system as a product of factors (module docstring); ``num`` and ``den`` are the
        products of the factors' own polynomials, exact.

    Returns
    -------
    RealRootSigns

    Raises
    ------
    CommonRootError
        When ``den`` vanishes at a root of ``num`` (or cannot be separated from it within
        float resolution).
    """
    num, den = _product(factors, _factor_polynomials)
    n_int, d_int = _primitive(_integer(_trim(num))), _primitive(_integer(_trim(den)))

    def den_sign(x: float) -> int:
        return _integer_sign(d_int, Fraction(x))

    roots, signs = [], []
    if any(n_int):
        if n_int[0] == 0:
            if d_int[0] == 0:
                raise CommonRootError(0.0)
            roots.append(0.0)
            signs.append((d_int[0] > 0) - (d_int[0] < 0))
        sq = _square_free(n_int)
        for lo, hi in _positive_roots(sq):
            while True:
                if lo == hi:
                    s_root = den_sign(hi)
                    if s_root == 0:
                        raise CommonRootError(hi)
                    break
                if (den_sign(lo) != 0 and den_sign(hi) != 0 and
                        _variations(_mobius(d_int, Fraction(lo), Fraction(hi))) == 0):
                    s_root = den_sign(hi)
                    lo = hi = _nearest_float(sq, lo, hi)  # the root itself, for the report only
                    break
                a, b = _shrink(sq, lo, hi)
                if (a, b) == (lo, hi) or (lo != hi and not lo < 0.5 * (lo + hi) < hi):
                    raise CommonRootError(hi)
                lo, hi = a, b
            roots.append(float(hi))
            signs.append(s_root)
    den_roots = []
    if len(d_int) > 1:
        if d_int[0] == 0:
            den_roots.append(0.0)
        sq = _square_free(d_int)
        den_roots += [_nearest_float(sq, lo, hi) for lo, hi in _positive_roots(sq)]
    lead = d_int[-1]
    return RealRootSigns(tuple(roots), tuple(signs), tuple(sorted(den_roots)), (lead > 0) - (lead < 0))
