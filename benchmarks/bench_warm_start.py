"""IPOPT's warm start in the trust-region rounds (``DesignSettings.ipopt_warm_start``) against its cold start.

    python benchmarks/bench_warm_start.py [--cases "p1.281 o3 M7.5,lr053 o3 M20"] [--list]

Fifteen designs with the default settings (budgets, stopping rule, 6 starts) that the option was
not tuned on: the paper plant at z = 1.281 and 1.7321 under several bounds and orders, the acrobot
with the sensor at l_r = 0.53 (``problems/acrobot_lr053.toml``), a plant with complex unstable
poles, ``(s - 3)/((s^2 - 0.8 s + 4)(s + 7))``, and the paper plant ten times faster.  Each design
runs cold (IPOPT's defaults: every start moved 1 % off its bounds, barrier from 0.1, adaptive) and
warm (:data:`synth.design.settings.WARM_START_IPOPT`), in this process; printed: the verified
margin, the CPU seconds and the stop reason of both, and the totals.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import control
import numpy as np

from synth.design import design
from synth.design.scaling import time_scaled
from synth.lti import as_rational
from synth.plants import paper_plant
from synth.problems import load

ROOT = Path(__file__).resolve().parents[1]


def _faster(P, a: float) -> tuple:
    """``P(s / a)``: the plant ``a`` times faster, as ``(num, den)``."""
    G = time_scaled(as_rational(P), 1.0 / a)
    return G.num, G.den


def cases() -> list:
    lr = load(ROOT / "problems" / "acrobot_lr053.toml").plant
    cx = control.tf([1, -3], np.polymul([1, -0.8, 4], [1, 7]))
    p1, p2 = paper_plant(1.281), paper_plant(1.7321)
    return [("p1.281 o3 M6.5", p1, 3, 6.5), ("p1.281 o3 M7.5", p1, 3, 7.5), ("p1.281 o3 M15", p1, 3, 15.0),
            ("p1.281 o3 M25", p1, 3, 25.0), ("p1.281 o3 M40", p1, 3, 40.0),
            ("p1.7321 o3 M15", p2, 3, 15.0), ("p1.7321 o3 M20", p2, 3, 20.0), ("p1.7321 o3 M30", p2, 3, 30.0),
            ("p1.281 o2 M13", p1, 2, 13.0), ("p1.281 o4 M13", p1, 4, 13.0),
            ("lr053 o3 none", lr, 3, None), ("lr053 o3 M20", lr, 3, 20.0),
            ("cx o3 none", cx, 3, None), ("cx o3 M10", cx, 3, 10.0),
            ("p1.281x10 o3 M13", _faster(p1, 10.0), 3, 13.0)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="", help="comma-separated case names (default: all)")
    ap.add_argument("--list", action="store_true", help="print the case names and exit")
    args = ap.parse_args(argv)
    rows = cases()
    if args.list:
        print("\n".join(name for name, *_ in rows))
        return 0
    chosen = [c for c in args.cases.split(",") if c]
    unknown = set(chosen) - {name for name, *_ in rows}
    if unknown:
        ap.error(f"unknown case(s): {', '.join(sorted(unknown))}")
    print(f"{'case':18s} | {'cold: DM':>9s} {'cpu':>6s} {'stop':>22s} | {'warm: DM':>9s} {'cpu':>6s} {'stop':>22s} | "
          f"{'dDM':>9s} {'cpu r.':>6s}")
    tot = [0.0, 0.0]
    for name, P, order, M in rows:
        if chosen and name not in chosen:
            continue
        out = []
        for warm in (False, True):
            c0 = time.process_time()
            r = design(P, order=order, max_sensitivity=M, ipopt_warm_start=warm)
            out.append((r.delay_margin, time.process_time() - c0, r.stop_reason))
        (a, ca, sa), (b, cb, sb) = out
        tot[0] += ca
        tot[1] += cb
        print(f"{name:18s} | {a:9.6f} {ca:6.1f} {sa[:22]:>22s} | {b:9.6f} {cb:6.1f} {sb[:22]:>22s} | "
              f"{b - a:+9.6f} {cb / ca:6.2f}", flush=True)
    print(f"total CPU: cold {tot[0]:.1f} s, warm {tot[1]:.1f} s (ratio {tot[1] / max(tot[0], 1e-9):.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
