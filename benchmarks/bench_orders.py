"""Closing the gap from below: the best verified delay margin per controller order against the ceiling.

    python benchmarks/bench_orders.py [--cases z1.281,z1.281-M13,z1.7321,z1.7321-M20]
                                      [--orders 3,4,5,6] [--budget 150] [--start-budget 75]
                                      [--starts 6] [--out benchmarks/results/orders.json]
                                      [--ipopt-warm-start] [--continue-stored JSON]

For each case (plant ``z``, bound on ``||S||_inf`` or none) the orders are designed in
ascending order by :func:`synth.design.continuation.design_orders` (general stable structure,
stop on convergence, wall-time cap ``--budget`` per design): order continuation, each order
seeded by the best verified lower order times a cancelling pole/zero pair at each placement
(:func:`synth.design.seeds.continuation_seeds`), so order ``n`` is never worse than order
``n - 1``.  ``--reduction-seeds`` adds higher-order reductions of the optimal controller
(orders 7 to 13, fitted, stable) balanced-truncated down to ``n``
(:func:`synth.design.seeds.higher_order_reduction_seeds`), for the default design delay and
for a third of the unbounded ceiling (slow; they did not seed better when measured).

Every margin is the exact, verified one; the ceiling is
:func:`synth.limits.delay_margin_ceiling` under the same bound; ratio = margin / ceiling.

``z = 1.7321`` has a Nevanlinna-Pick floor ``||S||_inf >= 14.02``: no controller meets
``||S|| <= 13``, so its bounded case uses ``||S|| <= 20``.

The JSON (``--out``) is rewritten after every design and merged with what it already holds
(keyed by case and order; a case run again replaces its rows), so cases can be run one at a
time; the report's limits section reads it.  Wall and CPU times (CPU of this process: the
engine runs its starts in it, ``workers = 1``) depend on the load of the machine.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time


from synth.core.serialize import to_jsonable
from synth.design import DesignSettings, design_ceiling
from synth.design.continuation import design_orders
from synth.design.scaling import coefficient_lists
from synth.design.seeds import continuation_seeds, higher_order_reduction_seeds
from synth.plants import paper_plant

CASES = {  # name: (z, bound)
    "z1.281": (1.281, None),
    "z1.281-M13": (1.281, 13.0),
    "z1.7321": (1.7321, None),
    "z1.7321-M20": (1.7321, 20.0),
}
DEFAULT_OUT = os.path.join(os.path.dirname(__file__), "results", "orders.json")


def load(path: str) -> dict:
    """The JSON written so far (an empty table if none)."""
    if os.path.exists(path):
        with open(path) as fh:
            return json.load(fh)
    return {"rows": {}}


def save(path: str, data: dict) -> None:
    """Write atomically (a finished design is never lost)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(to_jsonable(data), fh, indent=1)
    os.replace(tmp, path)


def run_case(name: str, orders, args, data: dict, argv_of_run=None) -> None:
    z, M = CASES[name]
    P = paper_plant(z)
    h_third = design_ceiling(P).ceiling / 3
    notes: dict[int, list] = {}

    def reduction_seeds_for(n):
        seeds, notes[n] = [], []
        for h in (None, h_third):
            s, nt = higher_order_reduction_seeds(P, n, h=h)
            seeds += s
            notes[n] += nt
        return seeds

    settings = DesignSettings(order=orders[0], max_sensitivity=M, starts=args.starts, time_limit=args.budget,
                              start_time_limit=args.start_budget, seed=args.seed,
                              ipopt_warm_start=args.ipopt_warm_start)
    t0, c0 = time.perf_counter(), time.process_time()
    last_cpu = [c0]

    def progress(msg):
        print(f"  [{name}] {msg}", file=sys.stderr, flush=True)

    def store(r):
        n = r.order
        now = time.process_time()
        cpu, last_cpu[0] = now - last_cpu[0], now
        row = {"case": name, "z": z, "bound": M, "order": n, "status": str(r.status),
               "delay_margin": r.delay_margin, "peak_sensitivity": r.peak_sensitivity,
               "ceiling": r.ceiling.ceiling if r.ceiling is not None else math.nan,
               "ratio": r.ceiling_ratio, "best_seed": r.best_seed, "stop_reason": r.stop_reason,
               "wall_time": r.wall_time, "cpu_time": cpu, "budget": args.budget, "start_budget": args.start_budget,
               "starts": args.starts, "seed": args.seed, "seed_notes": notes.get(n, []),
               "controller": coefficient_lists(r.controller) if r.controller is not None else None}
        data["rows"][f"{name}/o{n}"] = row
        save(args.out, data)  # a finished design is never lost
        print(f"{name:12s} order {n}: margin {r.delay_margin:.5f} s, ||S|| {r.peak_sensitivity:.4g}, "
              f"ceiling {row['ceiling']:.5f} s, ratio {row['ratio']:.4f}, {r.status}, {r.stop_reason}, "
              f"best start {r.best_seed!r}, {r.wall_time:.0f} s wall / {cpu:.0f} s CPU", flush=True)

    stored = stored_best(args.continue_stored, name, orders[0]) if args.continue_stored else None
    if stored is not None:
        print(f"{name}: order {orders[0]} continues the stored order-{stored[0]} design "
              f"({stored[1]:.5f} s, {args.continue_stored})", flush=True)
    elif args.continue_stored:
        print(f"{name}: no verified design below order {orders[0]} in {args.continue_stored}: "
              "an ordinary continuation", flush=True)

    def seeds_for(n):
        seeds = reduction_seeds_for(n) if args.reduction_seeds else []
        if stored is not None and n == orders[0]:
            seeds += [(f"stored order {stored[0]} {nm}", C) for nm, C in continuation_seeds(P, stored[2], n)]
        return seeds

    design_orders(P, orders, settings, progress=progress, on_result=store, extra_seeds_for=seeds_for)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    data.setdefault("cases", {})[name] = {
        "orders": list(orders), "wall_time": wall, "cpu_time": cpu, "load_avg": os.getloadavg(),
        "command": "python benchmarks/bench_orders.py " + " ".join(sys.argv[1:] if argv_of_run is None else argv_of_run)}
    data["machine"] = {"python": platform.python_version(), "cpus": os.cpu_count()}
    save(args.out, data)
    print(f"{name}: orders {list(orders)} in {wall:.0f} s wall / {cpu:.0f} s CPU", flush=True)


def stored_best(path: str, case: str, below: int):
    """``(order, margin, controller)`` of the best verified design of ``case`` stored in ``path``
    with an order below ``below`` (``None`` if there is none): the start of a continuation."""
    from synth.lti import Rational

    rows = [r for r in load(path)["rows"].values()
            if r["case"] == case and r["order"] < below and r["status"] == "verified" and r.get("controller")]
    if not rows:
        return None
    r = max(rows, key=lambda r: r["delay_margin"])
    return r["order"], r["delay_margin"], Rational(r["controller"]["num"], r["controller"]["den"])


def refresh_ceilings(data: dict) -> None:
    """Recompute every stored row's ceiling with the current tests, after verifying its controller again.

    Each row's controller is verified exactly once more (margin and ``||S||`` against the plant
    and bound of its case); a row whose margin no longer matches to ``1e-9`` relative, or that
    fails the bound, is reported and left unchanged.  The designs themselves are not re-run.
    """
    from synth.design import verify_controller
    from synth.lti import Rational

    for key, row in sorted(data["rows"].items()):
        if row.get("controller") is None or row["status"] != "verified":
            continue
        P = paper_plant(row["z"])
        C = Rational(row["controller"]["num"], row["controller"]["den"])
        v = verify_controller(P, C, row["bound"])
        if not (v.verified and math.isclose(v.delay_margin, row["delay_margin"], rel_tol=1e-9)):
            print(f"{key}: stored margin {row['delay_margin']:.9f} s, verified now {v.delay_margin:.9f} s "
                  f"({v.reason or 'verified'}): left unchanged", flush=True)
            continue
        old = row["ceiling"]
        row["ceiling"] = design_ceiling(P, row["bound"]).ceiling
        row["ratio"] = row["delay_margin"] / row["ceiling"]
        row["ceiling_refreshed"] = True
        print(f"{key}: margin {row['delay_margin']:.5f} s verified again; ceiling {old:.5f} -> {row['ceiling']:.5f} s, "
              f"ratio {row['ratio']:.4f}", flush=True)


def print_table(data: dict) -> None:
    rows = data["rows"]
    cases = [c for c in CASES if any(r["case"] == c for r in rows.values())]
    orders = sorted({r["order"] for r in rows.values()})
    print("\nmargin (s) / ceiling (s) = ratio, verified designs")
    print(f"{'case':14s}" + "".join(f"{'order ' + str(n):>26s}" for n in orders))
    for c in cases:
        cells = []
        for n in orders:
            r = rows.get(f"{c}/o{n}")
            cells.append("-" if r is None else r["status"] if r["status"] != "verified"
                         else f"{r['delay_margin']:.4f}/{r['ceiling']:.4f}={r['ratio']:.3f}")
        print(f"{c:14s}" + "".join(f"{x:>26s}" for x in cells))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--orders", default="3,4,5,6")
    ap.add_argument("--budget", type=float, default=150.0, help="wall-time cap per design (s)")
    ap.add_argument("--start-budget", type=float, default=75.0, help="wall-time cap per start (s)")
    ap.add_argument("--starts", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--ipopt-warm-start", action="store_true",
                    help="IPOPT's warm start in the trust-region rounds (DesignSettings.ipopt_warm_start): "
                         "another path for every start")
    ap.add_argument("--reduction-seeds", action="store_true",
                    help="also seed from truncated higher-order reductions of the optimal controller (slow)")
    ap.add_argument("--continue-stored", metavar="JSON",
                    help="seed the first of --orders from the best verified lower-order design of each case "
                         "stored in JSON (continuation seeds), e.g. orders 7,8 from the stored order 6")
    ap.add_argument("--table-only", action="store_true", help="print the table of --out and exit")
    ap.add_argument("--refresh-ceilings", action="store_true",
                    help="verify every stored controller again, recompute its ceiling with the current tests, "
                         "rewrite --out and exit (no design runs)")
    args = ap.parse_args(argv)
    if args.continue_stored:
        try:
            if not os.path.exists(args.continue_stored):
                raise OSError("no such file")
            load(args.continue_stored)["rows"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            ap.error(f"--continue-stored: {args.continue_stored!r} is not a results file of this script ({exc})")
    data = load(args.out)
    if args.refresh_ceilings:
        refresh_ceilings(data)
        save(args.out, data)
    elif not args.table_only:
        orders = [int(o) for o in args.orders.split(",")]
        for c in args.cases.split(","):
            if c not in CASES:
                ap.error(f"unknown case {c!r} (known: {', '.join(CASES)})")
            run_case(c, orders, args, data, argv)
    print_table(data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
