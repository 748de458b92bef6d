"""Design benchmark: targets of issue 5 and scipy's differential evolution as the baseline.

    python benchmarks/bench_design.py [--quick] [--budget 60] [--cases nobound,M20,...]

Every margin printed is the exact, verified one (synth.design.verify_controller).
The baseline runs differential evolution on the same parameterization (general,
bounds of the log parameters; numerator coefficients within +-10x the C3 seed),
with the same exact verification as the objective (margin, minus a penalty when
unstable or over the bound), for the same wall-time budget.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

import numpy as np
import scipy.optimize as sopt

from synth.design import design, make_parameterization, paper_seeds, verify_controller
from synth.plants import paper_plant

TARGETS = {  # (z, order, M, target margin)
    "nobound": (1.281, 3, None, 0.20),
    "M20": (1.281, 3, 20.0, 0.195),
    "M13": (1.281, 3, 13.0, 0.19),
    **{f"M{m}": (1.281, 3, float(m), None) for m in range(6, 13)},
    "z1.7321-o2": (1.7321, 2, None, 0.141),
    "z1.7321-o3": (1.7321, 3, None, 0.141),
}


def de_baseline(z, order, M, budget, seed=0):
    P = paper_plant(z)
    par = make_parameterization(P, "general", order)
    x3 = par.from_controller(paper_seeds(P)[0][1]) if order == 3 else None
    lb, ub = par.lb.copy(), par.ub.copy()
    for i, k in enumerate(par._kinds):
        if k == "lin":
            ref = abs(x3[i]) if x3 is not None else 100.0
            lb[i], ub[i] = -10 * max(ref, 1.0), 10 * max(ref, 1.0)
    t0 = time.perf_counter()
    best = {"dm": 0.0, "peak": math.inf}

    def f(x):
        try:
            v = verify_controller(P, par.controller(x), M)
        except Exception:
            return 1.0
        if not v.stable_at_zero or not v.controller_stable:
            return 1.0
        pen = 0.0 if M is None or v.peak_sensitivity <= M else math.log(v.peak_sensitivity / M)
        if pen == 0.0 and v.delay_margin > best["dm"]:
            best.update(dm=v.delay_margin, peak=v.peak_sensitivity)
        return -v.delay_margin + pen

    def stop(xk, convergence=0.0):
        return time.perf_counter() - t0 > budget

    init = "latinhypercube"
    try:
        sopt.differential_evolution(f, list(zip(lb, ub)), seed=seed, maxiter=10000, popsize=15,
                                    callback=stop, polish=False, init=init, tol=0)
    except Exception:
        pass
    return best["dm"], best["peak"], time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="nobound, M20, M13, M8 and z=1.7321 order 3 only")
    ap.add_argument("--budget", type=float, default=60.0)
    ap.add_argument("--starts", type=int, default=6)
    ap.add_argument("--cases", help="comma-separated case names")
    ap.add_argument("--no-baseline", action="store_true")
    args = ap.parse_args(argv)
    names = list(TARGETS)
    if args.quick:
        names = ["nobound", "M20", "M13", "M8", "z1.7321-o3"]
    if args.cases:
        names = args.cases.split(",")
    print(f"{'case':12s} {'z':>7s} {'ord':>3s} {'M':>6s} {'target':>7s} | {'synth DM':>9s} {'||S||':>8s} "
          f"{'status':>10s} {'time':>6s} | {'DE DM':>8s} {'DE time':>7s} | {'time ratio':>10s}")
    times = []
    for name in names:
        z, order, M, target = TARGETS[name]
        r = design(paper_plant(z), order=order, max_sensitivity=M, starts=args.starts,
                   time_limit=args.budget, start_time_limit=args.budget / 3)
        times.append(r.wall_time)
        if args.no_baseline:
            dm_de, t_de = float("nan"), float("nan")
        else:
            dm_de, _, t_de = de_baseline(z, order, M, r.wall_time)
        tgt = "-" if target is None else f"{target:.3f}"
        ok = "" if target is None else (" ok" if r.delay_margin >= target and r.status == "verified" else " MISS")
        print(f"{name:12s} {z:7.4f} {order:3d} {('none' if M is None else f'{M:g}'):>6s} {tgt:>7s} | "
              f"{r.delay_margin:9.5f} {r.peak_sensitivity:8.3g} {r.status:>10s} {r.wall_time:6.1f} | "
              f"{dm_de:8.5f} {t_de:7.1f} | {t_de / r.wall_time:10.2f}{ok}", flush=True)
    print(f"median design time {statistics.median(times):.1f} s")


if __name__ == "__main__":
    sys.exit(main())
