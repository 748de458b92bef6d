"""Why the unbounded designs stop at 0.2149 s (z = 1.281) and 0.1749 s (z = 1.7321): two-crossover loops.

    python benchmarks/orders_two_crossovers.py [--z 1.281,1.7321]
        [--designs benchmarks/results/orders.json,benchmarks/results/orders_beyond.json]

A bound from Bode's gain-phase relation for one class of loops (not a ceiling for every stable
controller): ``C`` stable, minimum phase (below: or with given right-half-plane zeros), and
``|L(jw)| = 1`` at exactly two frequencies
``w1 < w2``, with ``|L| > 1`` between them and ``|L| < 1`` elsewhere (the shape of every design
of ``bench_orders.py`` up to order 6).

Write ``L = B M`` with ``B`` the all-pass of the plant's right-half-plane poles and zeros and
``M`` stable and minimum phase, ``l(nu) = ln |L|`` at ``w = e^nu`` (also ``ln |M|``), and
``arg L = c + g(w) + psi(w)`` with ``g(w) = arg B(jw) - arg B(0)``, ``c`` in ``{0, pi}`` and
``psi`` the phase of ``M``, which Bode's relation gives from ``l``.  Split ``l`` into its parts
below ``w1`` (negative), between (positive) and above ``w2`` (negative), each zero at the
crossovers.  Integrating Bode's formula by parts, each part's phase at a frequency ``w`` outside
its support is ``-(1/pi) integral l(nu) dK/dnu``, ``K = ln coth(|nu - ln w| / 2)``:

* the part below ``w1`` gives phase lead at ``w1`` and ``w2`` with ``lead(w2) <= (w1/w2) lead(w1)``
  (its kernel ``2 w v / (w^2 - v^2)`` times ``w`` falls with ``w``);
* the part between gives lead at ``w1`` and lag at ``w2``;
* the part above gives lag at both with ``lag(w2) >= (w2/w1) lag(w1)``.

Stability at zero delay needs ``arg L`` to rise through an odd multiple ``(2k + 1) pi`` on
``(w1, w2)`` (the passage left of -1), so ``arg L(w1) < (2k + 1) pi``, and the first delay at
which the crossover ``w2`` destabilizes is ``(arg L(w2) - (2k + 1) pi) / w2``.  With
``K' = (2k + 1) pi - c`` (a multiple of pi) the three facts give

    h <= [ g(w2) - K' + (w1/w2) (K' - g(w1)) - (w2/w1 - w1/w2) max(0, g(w1) - K') ] / w2,

and the bound ``H`` is its largest value over ``0 < w1 < w2`` and ``K'``.  A right-half-plane
controller zero ``a`` adds the known phase ``-2 atan(w/a)`` of ``(a - s)/(a + s)``: it joins
``g`` (its multiples of pi go into ``K'``), so the same bound holds with the enlarged ``g``,
maximized here over one real ``a`` (two real zeros and a complex pair, tried on grids while this
was written, gave less).

At z = 1.281 (poles 2.24 and 6.101) ``H = 0.2148997 s`` at ``w1 = 1.096``, ``w2 = 5.686`` rad/s,
the crossovers of the designs, and 0.2149089 s with one zero at ``a = 0.0823`` rad/s.  The
order-8 design (``orders_beyond.json``) exceeds ``H`` by 5e-8 s with a second pair of
crossovers near 0.16 and 0.58 rad/s, outside the class.  At z = 1.7321 ``H = 0.1744714 s`` and
0.1749536 s with one zero at 30.3 rad/s, which is where the designs of orders 4 to 8 put their
right-half-plane zero (0.1748970 s at order 8).  So a margin above these needs a loop with more
than two gain crossovers.  Nothing in this script calls the design engine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np
from scipy.optimize import minimize

from synth.analysis import delay_margin
from synth.lti import as_rational
from synth.loop import as_loop
from synth.plants import paper_plant

RESULTS = os.path.join(os.path.dirname(__file__), "results")


def phase_of_allpass(zeros, poles):
    """``g(w) = arg B(jw) - arg B(0)`` for ``B`` = prod (s - z)/(s + conj z) prod (s + conj p)/(s - p).

    Continuous in ``w``: for ``Re q > 0`` the point ``jw - q`` stays left of the imaginary axis,
    so its argument taken in ``(0, 2 pi)`` never jumps, and ``jw + conj q`` stays right of it.
    """
    def lag(s, q):  # arg(s - q) - arg(s + conj q), continuous along s = jw
        return np.mod(np.angle(s - q), 2 * np.pi) - np.angle(s + np.conj(q))

    def g(w):
        s = 1j * np.asarray(w, float)
        out = np.zeros(s.shape)
        for z in zeros:
            out += lag(s, z) - lag(0j, z)
        for p in poles:
            out -= lag(s, p) - lag(0j, p)
        return out
    return g


def two_crossover_bound(g, w_lo=1e-3, w_hi=1e3, n=4001, k_range=4):
    """``(H, w1, w2, K')``: the bound of the module docstring, by a grid over ``w1 < w2`` and a local polish."""
    w = np.logspace(np.log10(w_lo), np.log10(w_hi), n)
    gw = g(w)

    def value(w1, w2, gw1, gw2, K):
        r = w1 / w2
        return (gw2 - K + r * (K - gw1) - (1 / r - r) * np.maximum(0.0, gw1 - K)) / w2

    best = (-np.inf, None, None, None)
    for K in np.pi * np.arange(-k_range, k_range + 1):
        W1, W2 = np.meshgrid(w[::4], w[::4], indexing="ij")
        G1, G2 = np.meshgrid(gw[::4], gw[::4], indexing="ij")
        V = np.where(W1 < W2, value(W1, W2, G1, G2, K), -np.inf)
        i, j = np.unravel_index(np.argmax(V), V.shape)
        if V[i, j] > best[0]:
            best = (V[i, j], W1[i, j], W2[i, j], K)
    _, w1, w2, K = best
    f = lambda x: -value(np.exp(x[0]), np.exp(x[1]), g(np.exp(x[0])), g(np.exp(x[1])), K) if x[0] < x[1] else np.inf
    res = minimize(f, np.log([w1, w2]), method="Nelder-Mead", options={"xatol": 1e-12, "fatol": 1e-16, "maxiter": 4000})
    if -res.fun > best[0]:
        best = (-res.fun, float(np.exp(res.x[0])), float(np.exp(res.x[1])), K)
    return best


def one_zero_bound(zeros, poles):
    """``(H, a)``: the largest two-crossover bound over one real right-half-plane controller zero ``a``.

    A controller zero ``a > 0`` adds the all-pass ``(a - s)/(a + s)``, phase ``-2 atan(w / a)``, a
    known function: it joins ``g`` (the multiples of pi it shifts by are in ``K'``), and the bound
    of the module docstring holds for the enlarged ``g``.  Grid over ``a``, then a local polish.
    """
    H = lambda a: two_crossover_bound(phase_of_allpass(list(zeros) + [a], poles), n=1501)[0]
    grid = np.logspace(-3, 2.5, 45)
    vals = [H(a) for a in grid]
    i = int(np.argmax(vals))
    lo, hi = np.log(grid[max(i - 1, 0)]), np.log(grid[min(i + 1, len(grid) - 1)])
    from scipy.optimize import minimize_scalar
    r = minimize_scalar(lambda x: -H(np.exp(x)), bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    return (-r.fun, float(np.exp(r.x))) if -r.fun > vals[i] else (vals[i], float(grid[i]))


def design_rows(paths, z):
    """``(label, margin, crossovers, controller right-half-plane zeros)`` of the stored unbounded designs at ``z``."""
    out = []
    for path in paths:
        if not os.path.exists(path):
            continue
        for key, row in sorted(json.load(open(path))["rows"].items()):
            if row.get("bound") is not None or abs(row["z"] - z) > 1e-12 or not row.get("controller"):
                continue
            C = (row["controller"]["num"], row["controller"]["den"])
            P = as_rational(paper_plant(z))
            loop = as_loop((np.polymul(P.num, C[0]), np.polymul(P.den, C[1])))
            rhp = int(np.sum(np.roots(C[0]).real > 0))
            out.append((key, delay_margin(loop).margin, len(loop.level_crossings(1.0)), rhp))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--z", default="1.281,1.7321")
    ap.add_argument("--designs", default=",".join(os.path.join(RESULTS, f) for f in ("orders.json", "orders_beyond.json")))
    args = ap.parse_args(argv)
    try:
        zs = [float(v) for v in args.z.split(",")]
    except ValueError:
        ap.error(f"--z: comma-separated numbers expected, got {args.z!r}")
    for z in zs:
        P = as_rational(paper_plant(z))
        zeros = [r for r in np.roots(P.num) if r.real > 0]
        poles = [r for r in np.roots(P.den) if r.real > 0]
        H, w1, w2, K = two_crossover_bound(phase_of_allpass(zeros, poles))
        print(f"z = {z}: two-crossover bound H = {H:.7f} s (w1 = {w1:.4f}, w2 = {w2:.4f} rad/s, K' = {K / np.pi:+.0f} pi)")
        Ha, a = one_zero_bound(zeros, poles)
        print(f"  with one real right-half-plane controller zero: {Ha:.7f} s (a = {a:.4g} rad/s)")
        for key, m, nc, rhp in design_rows(args.designs.split(","), z):
            ref, name = (H, "H") if rhp == 0 else (Ha, "the one-zero bound") if rhp == 1 else (None, "")
            rel = f" ({m - ref:+.1e} s from {name})" if ref is not None else ""
            print(f"  {key:12s} margin {m:.7f} s{rel}, {nc} crossovers, {rhp} right-half-plane controller zero(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
