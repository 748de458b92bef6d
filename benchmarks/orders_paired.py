"""Paired: an order-4 design from the verified order-3 design, bare fast pole vs order continuation.

    python benchmarks/orders_paired.py [--case z1.7321-M20] [--budget 150]
                                       [--orders-json benchmarks/results/orders.json]

Both designs run in this process with the same settings (2 starts, every start run, wall cap
``--budget``): one seeded by the order-3 controller of ``--orders-json`` times a bare fast pole
``1 / (s / f + 1)``, ``f = 50 max(|poles|, w0)`` (how lower-order seeds were padded before
``Parameterization.from_controller`` padded with cancelling pairs), the other by its
continuation seeds (:func:`synth.design.seeds.continuation_seeds`).  CPU times are this
process's; they depend on the load.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from synth.design import design
from synth.design.parameterize import characteristic_frequency
from synth.design.scaling import structural_rational
from synth.design.seeds import continuation_seeds
from synth.plants import paper_plant

CASES = {"z1.281": (1.281, None), "z1.281-M13": (1.281, 13.0), "z1.7321": (1.7321, None),
         "z1.7321-M20": (1.7321, 20.0)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="z1.7321-M20", choices=sorted(CASES))
    ap.add_argument("--budget", type=float, default=150.0)
    ap.add_argument("--orders-json", default=os.path.join(os.path.dirname(__file__), "results", "orders.json"))
    args = ap.parse_args(argv)
    z, M = CASES[args.case]
    r = json.load(open(args.orders_json))["rows"][f"{args.case}/o3"]
    C3 = structural_rational(r["controller"]["num"], r["controller"]["den"])
    P = paper_plant(z)
    f = 50.0 * max(float(np.max(np.abs(np.roots(C3.den)))), characteristic_frequency(P))
    bare = structural_rational(C3.num, np.polymul(C3.den, [1.0 / f, 1.0]))
    for label, seeds in (("bare fast pole", [("order 3 design x bare fast pole", bare)]),
                         ("continuation", continuation_seeds(P, C3, 4))):
        c0 = time.process_time()
        res = design(P, order=4, max_sensitivity=M, starts=2, time_limit=args.budget,
                     start_time_limit=args.budget / 2, extra_seeds=seeds, stop_on_convergence=False)
        print(f"{args.case} order 4 from the order-3 design ({r['delay_margin']:.5f} s), {label}: "
              f"{res.delay_margin:.5f} s {res.status}, best start {res.best_seed!r}, "
              f"CPU {time.process_time() - c0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
