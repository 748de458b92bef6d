"""Independent numerical methods the tests compare synth against.

Nothing here is used by synth itself: these are second methods written from
their textbook definitions, slower but simple enough to trust.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla
import scipy.signal as ssig


def realization(num, den):
    """Controllable canonical realization of a strictly proper ``num/den``."""
    num = np.atleast_1d(np.asarray(num, float))
    den = np.atleast_1d(np.asarray(den, float))
    num = np.concatenate([np.zeros(len(den) - len(num)), num])
    A, B, C, D = ssig.tf2ss(num, den)
    assert abs(D[0, 0]) < 1e-14, "strictly proper loops only"
    return A, B, C


def chebyshev_diff(N: int):
    """Chebyshev differentiation matrix and nodes on [-1, 1] (Trefethen, Spectral Methods in MATLAB)."""
    x = np.cos(np.pi * np.arange(N + 1) / N)
    c = np.hstack([2, np.ones(N - 1), 2]) * (-1) ** np.arange(N + 1)
    X = np.tile(x, (N + 1, 1)).T
    dX = X - X.T
    D = np.outer(c, 1 / c) / (dX + np.eye(N + 1))
    D = D - np.diag(D.sum(axis=1))
    return D, x


def dde_rightmost_root(A, B, C, h: float, N: int = 40) -> complex:
    """Rightmost characteristic root of ``x' = A x(t) - B C x(t - h)``.

    Spectral collocation of the infinitesimal generator of the solution
    semigroup (Breda, Maset and Vermiglio 2005) on Chebyshev nodes of [-h, 0].
    """
    n = A.shape[0]
    A1 = -B @ C
    if h == 0:
        lam = np.linalg.eigvals(A + A1)
        return lam[np.argmax(lam.real)]
    D, x = chebyshev_diff(N)
    D = D * (2.0 / h)  # theta = h (x - 1) / 2 maps [-1, 1] to [-h, 0]
    M = np.kron(D, np.eye(n))
    # first block row (theta = 0, node x_0 = 1): the DDE itself
    M[:n, :] = 0.0
    M[:n, :n] = A
    M[:n, N * n:(N + 1) * n] = A1
    lam = np.linalg.eigvals(M)
    lam = lam[np.isfinite(lam)]
    return lam[np.argmax(lam.real)]


def simulate_dde(A, B, C, h: float, T: float, dt: float, x0=None):
    """Integrate ``x' = A x + B e``, ``e(t) = -C x(t - h)``, zero history, ``x(0) = x0``.

    Method of steps on a grid with ``h`` a multiple of ``dt``; the delayed
    input is known on each step and is discretized exactly as a first-order
    hold (piecewise linear), so the scheme is second-order accurate.
    Returns times and outputs ``y = C x``.
    """
    n = A.shape[0]
    m = int(round(h / dt))
    assert m >= 1 and abs(m * dt - h) < 1e-9 * max(h, 1)
    # exact FOH discretization via the augmented exponential
    Maug = np.zeros((n + 2, n + 2))
    Maug[:n, :n] = A * dt
    Maug[:n, n] = B[:, 0] * dt
    Maug[n, n + 1] = 1.0
    E = sla.expm(Maug)
    Phi = E[:n, :n]
    G0 = E[:n, n]          # integral of e^{A s} B ds   (for the value at the step start)
    G1 = E[:n, n + 1]      # integral weighting the slope (per unit step)
    steps = int(math.ceil(T / dt))
    x = np.zeros((steps + 1, n))
    x[0] = np.ones(n) if x0 is None else x0
    c = C[0]
    y = np.zeros(steps + 1)
    y[0] = c @ x[0]
    for k in range(steps):
        e0 = -y[k - m] if k - m >= 0 else 0.0
        e1 = -y[k + 1 - m] if k + 1 - m >= 0 else 0.0
        x[k + 1] = Phi @ x[k] + G0 * e0 + G1 * (e1 - e0)
        y[k + 1] = c @ x[k + 1]
    return np.arange(steps + 1) * dt, y


def growth_rate(t, y, windows: int = 8) -> float:
    """Least-squares slope of log(max |y|) over the last windows of a signal."""
    n = len(t)
    start = n // 4
    edges = np.linspace(start, n - 1, windows + 1).astype(int)
    tm, lm = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        seg = np.abs(y[a:b])
        tm.append(t[(a + b) // 2])
        lm.append(math.log(max(seg.max(), 1e-300)))
    return float(np.polyfit(tm, lm, 1)[0])


def poly_crossovers(num, den) -> np.ndarray:
    """Positive roots of ``|den(jw)|^2 - |num(jw)|^2`` from the polynomial in ``w^2``."""
    num = np.atleast_1d(np.asarray(num, float))
    den = np.atleast_1d(np.asarray(den, float))

    def at_minus_s(p):
        k = len(p) - 1
        return p * np.array([(-1.0) ** (k - i) for i in range(k + 1)])

    F = np.polysub(np.polymul(den, at_minus_s(den)), np.polymul(num, at_minus_s(num)))
    # F is even in s: coefficients of s^{2k}; with s^2 = -w^2 it becomes a polynomial in x = w^2
    F = F[np.abs(F) > 0] if False else F
    deg = len(F) - 1
    coeffs = []
    for i, a in enumerate(F):
        power = deg - i
        if power % 2 == 0:
            coeffs.append(a * (-1.0) ** (power // 2))
    roots = np.roots(coeffs)
    xs = [r.real for r in roots if abs(r.imag) < 1e-9 * max(1, abs(r)) and r.real > 0]
    return np.sort(np.sqrt(xs))


def poly_delay_margin(num, den) -> float:
    """Delay margin by the textbook recipe (polynomial crossovers), for a loop stable at h = 0."""
    best = math.inf
    for w in poly_crossovers(num, den):
        L = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
        dlog = (np.polyval(np.polyder(num), 1j * w) / np.polyval(num, 1j * w)
                - np.polyval(np.polyder(den), 1j * w) / np.polyval(den, 1j * w)) * 1j
        if dlog.real < 0:  # |L| decreasing: destabilizing
            h = (math.fmod(np.angle(L) + math.pi, 2 * math.pi) + 2 * math.pi) % (2 * math.pi) / w
            best = min(best, h)
    return best


def exact_crossover_count(num, den) -> int:
    """Number of distinct positive ``w`` with ``|L(jw)| = 1``, exactly (Sturm sequence in rationals).

    The float coefficients are exact rationals; ``F(x) = |den(jw)|^2 - |num(jw)|^2`` with
    ``x = w^2`` is built and its Sturm sequence evaluated in :class:`fractions.Fraction`, so
    no rounding can merge, split or drop a crossover (a double root counts once).
    """
    from fractions import Fraction as Fr

    def mul(a, b):
        r = [Fr(0)] * (len(a) + len(b) - 1)
        for i, x in enumerate(a):
            for j, y in enumerate(b):
                r[i + j] += x * y
        return r

    def strip(a):
        while len(a) > 1 and a[0] == 0:
            a = a[1:]
        return a

    def minus_s(p):
        k = len(p) - 1
        return [c * (-1) ** (k - i) for i, c in enumerate(p)]

    N = [Fr(float(c)) for c in np.atleast_1d(num)]
    D = [Fr(float(c)) for c in np.atleast_1d(den)]
    a, b = mul(D, minus_s(D)), mul(N, minus_s(N))
    n = max(len(a), len(b))
    a, b = [Fr(0)] * (n - len(a)) + a, [Fr(0)] * (n - len(b)) + b
    F = strip([x - y for x, y in zip(a, b)])
    deg = len(F) - 1
    P = strip([c * (-1) ** ((deg - i) // 2) for i, c in enumerate(F) if (deg - i) % 2 == 0])

    def rem(u, v):
        u = u[:]
        while len(u) >= len(v):
            q = u[0] / v[0]
            for i in range(len(v)):
                u[i] -= q * v[i]
            u = u[1:]
            if not u:
                return [Fr(0)]
        return strip(u)

    # square-free part first (gcd with the derivative), so double roots count once
    dP = [c * (len(P) - 1 - i) for i, c in enumerate(P[:-1])]
    g, h = P, dP
    while any(h):
        g, h = h, rem(g, h)
    if len(g) > 1:
        q, u = [], P[:]
        while len(u) >= len(g):
            c = u[0] / g[0]
            q.append(c)
            for i in range(len(g)):
                u[i] -= c * g[i]
            u = u[1:]
        P = strip(q)
    seq = [P, strip([c * (len(P) - 1 - i) for i, c in enumerate(P[:-1])]) or [Fr(0)]]
    while len(seq[-1]) > 1:
        r = rem(seq[-2], seq[-1])
        if not any(r):
            break
        seq.append([-c for c in r])

    def sign_changes_at(x):
        vals = []
        for q in seq:
            acc = Fr(0)
            for c in q:
                acc = acc * x + c
            if acc != 0:
                vals.append(acc > 0)
        return sum(1 for u, v in zip(vals, vals[1:]) if u != v)

    def sign_changes_at_inf():
        vals = [q[0] > 0 for q in seq if q[0] != 0]
        return sum(1 for u, v in zip(vals, vals[1:]) if u != v)

    return sign_changes_at(Fr(0)) - sign_changes_at_inf()
