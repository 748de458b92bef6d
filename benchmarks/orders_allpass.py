"""What limits the unbounded designs at z = 1.281: the unit-gain all-pass family of loops.

    python benchmarks/orders_allpass.py [--z 1.281] [--design benchmarks/results/orders.json]

The best unbounded design found at z = 1.281 (order 5, exact margin 0.214902 s) has
``|L(jw)|`` within 2e-3 of 1 from 0.01 to 100 rad/s and ``||S||_inf`` near 1e8: the loop tends to
a unit-gain all-pass,

    L(s) -> A_P(s) (a - s) / (a + s),     A_P = (s - z)/(s + z) (s + p1)(s + p2)/((s - p1)(s - p2)),

i.e. ``C = (a - s)(s + p1)^2 (s + p2)^2 / (ko (a + s)(s + z)^2)`` with fast poles: the plant's
unstable poles and zero mirrored, times one right-half-plane controller zero ``a`` (a stable
controller can add phase lag only: stable all-pass factors).  On the unit circle every frequency
can be made a crossover by the small deviation ``|L| - 1``, so the margin of the family is
decided by the phase ``phi`` alone:

* the closed loop at zero delay needs one counter-clockwise passage of ``L`` left of ``-1`` on
  ``w > 0``: ``phi`` must fall below ``-pi`` (with ``|L| < 1`` there) and rise back through it
  (with ``|L| > 1``), between them a restabilizing crossover at ``phi < -pi``;
* the last destabilizing crossover ``w_c`` then lies after the rise, with delay
  ``(pi + phi(w_c)) / w_c``: the margin is the largest such value.

This script evaluates that bound for one real factor ``a`` (and, as a check that nothing better
hides in the family, for a complex pair of controller zeros and for two real ones), and prints
the figures of the stored designs for comparison.  The model assumes ``L(0) > 0``: at
z = 1.7321 the designs are all-pass-like too but with ``L(0) -> -1``, which it does not cover
(it prints 0 there).  A second, independent reading of the design
numbers: nothing here calls the design engine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from synth.analysis import delay_margin
from synth.design.scaling import loop_of, structural_rational
from synth.plants import DEFAULT_P1, DEFAULT_P2, paper_plant

W = np.logspace(-3, 2.5, 40001)


def family_margin(phi: np.ndarray) -> float:
    """Largest ``(pi + phi(w)) / w`` after the last upward passage of ``phi`` through ``-pi`` (mod 2 pi)."""
    k = np.floor((phi + np.pi) / (2 * np.pi))
    idx = np.flatnonzero(k[1:] != k[:-1])
    ups = [i for i in idx if k[i + 1] > k[i]]
    if not ups:
        return 0.0
    i = ups[-1] + 1
    seg = np.arange(i, len(W))
    seg = seg[k[seg] == k[i]]
    breaks = np.flatnonzero(np.diff(seg) != 1)
    if len(breaks):
        seg = seg[:breaks[0] + 1]
    return float(np.max(np.mod(np.pi + phi[seg], 2 * np.pi) / W[seg]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--z", type=float, default=1.281)
    ap.add_argument("--design", default=os.path.join(os.path.dirname(__file__), "results", "orders.json"))
    args = ap.parse_args(argv)
    z, p1, p2 = args.z, DEFAULT_P1, DEFAULT_P2
    phi_p = 2 * np.arctan(W / p1) + 2 * np.arctan(W / p2) - 2 * np.arctan(W / z)
    real = max((family_margin(phi_p - 2 * np.arctan(W / a)), a) for a in np.logspace(-3, 1, 801))
    cplx = max((family_margin(phi_p + np.unwrap(-2 * np.arctan2(2 * zt * om * W, om * om - W * W))), om, zt)
               for om in np.logspace(-2, 1, 120) for zt in np.logspace(-2, 0.3, 40))
    two = max((family_margin(phi_p - 2 * np.arctan(W / a) - 2 * np.arctan(W / b)), a, b)
              for a in np.logspace(-3, 1, 60) for b in np.logspace(-3, 1, 60) if b >= a)
    print(f"z = {z}: all-pass family, one real controller zero: margin {real[0]:.5f} s at a = {real[1]:.4f} rad/s")
    print(f"         complex pair of controller zeros: {cplx[0]:.5f} s; two real zeros: {two[0]:.5f} s")
    if os.path.exists(args.design):
        rows = json.load(open(args.design)).get("rows", {})
        P = paper_plant(z)
        Pr = structural_rational(P.num[0][0], P.den[0][0])
        for key, r in sorted(rows.items()):
            if r.get("bound") is not None or abs(r["z"] - z) > 1e-12 or r.get("controller") is None:
                continue
            C = structural_rational(r["controller"]["num"], r["controller"]["den"])
            L = loop_of(Pr, C)
            dm = delay_margin(L)
            gain = np.abs(np.polyval(L.num, 1j * W) / np.polyval(L.den, 1j * W))
            band = (W >= 0.01) & (W <= 100)
            rhp = [complex(q) for q in np.roots(C.num) if q.real > 0]
            print(f"  {key}: exact margin {dm.margin:.5f} s, max | |L| - 1 | on 0.01..100 rad/s "
                  f"{np.max(np.abs(gain[band] - 1)):.1e}, controller RHP zeros "
                  f"{', '.join(f'{q.real:.4f}' for q in rhp) or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
