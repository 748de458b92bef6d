"""Benchmark: exact h_max (det M root) against Padé-Nehari + bisection at equal accuracy.

Run: ``python benchmarks/bench_hmax.py`` (set OPENBLAS_NUM_THREADS=1 for small-matrix speed).
Prints the median time of one h_max (z = 1.281, level 0.95), of a 500-point h_max(z) curve on
(0.1, 2.05), for both methods, the ratio, and the largest disagreement.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from synth import hinf
from synth.plants import DEFAULT_P1, DEFAULT_P2
from synth.strong import paper_weight, residual_coeffs

P1, P2, LEVEL = DEFAULT_P1, DEFAULT_P2, 0.95
TOL = 1e-7  # target accuracy in h (s) for both methods
PADE_ORDER = 8  # Padé-8 Nehari agrees with the exact gamma_h to ~1e-10 here


def problem(z):
    num, den = residual_coeffs(paper_weight(z, P1, P2), P1, P2)
    return (num, den)


def exact(z):
    return hinf.h_max(problem(z), zeros=[z], level=LEVEL).h_max


def pade_bisection(z, lo=0.0, hi=0.5):
    """Baseline: bisection on h of the Padé-Nehari gamma_h (the paper's kind of procedure)."""
    P = hinf.one_block_problem(problem(z), zeros=[z])
    while hinf.pade_gamma(P, hi, order=PADE_ORDER).gamma < LEVEL:
        lo, hi = hi, 2 * hi
    while hi - lo > TOL:
        mid = 0.5 * (lo + hi)
        if hinf.pade_gamma(P, mid, order=PADE_ORDER).gamma < LEVEL:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def median_time(fn, arg, reps):
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        fn(arg)
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def main() -> int:
    z0 = 1.281
    exact(z0), pade_bisection(z0)  # warm-up
    t_one_e = median_time(exact, z0, 51)
    t_one_p = median_time(pade_bisection, z0, 11)
    zs = np.linspace(0.1, 2.05, 500)
    t = time.perf_counter()
    he = np.array([exact(z) for z in zs])
    t_curve_e = time.perf_counter() - t
    t = time.perf_counter()
    hp = np.array([pade_bisection(z) for z in zs])
    t_curve_p = time.perf_counter() - t
    dis = float(np.max(np.abs(he - hp)))
    print(f"h_max benchmark (paper weight, level {LEVEL}, accuracy {TOL:g} s, Padé order {PADE_ORDER})")
    print(f"{'case':<28}{'exact':>12}{'Padé+bisect':>14}{'ratio':>9}")
    print(f"{'one h_max (z=1.281), median':<28}{1e3 * t_one_e:>10.2f}ms{1e3 * t_one_p:>12.2f}ms{t_one_p / t_one_e:>9.1f}")
    print(f"{'500-point curve (0.1..2.05)':<28}{t_curve_e:>11.3f}s{t_curve_p:>13.3f}s{t_curve_p / t_curve_e:>9.1f}")
    print(f"h_max(1.281) exact = {exact(z0):.10f}, Padé+bisection = {pade_bisection(z0):.10f}")
    print(f"largest disagreement over the curve: {dis:.2e} s")
    ok = t_one_e < 5e-3 and t_curve_e < 2.0 and dis < 10 * TOL
    print("targets (one < 5 ms, curve < 2 s, agreement):", "met" if ok else "NOT met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
