"""The price of control effort: the verified front of delay margin against ``||KS||_inf``.

    python benchmarks/bench_goals.py [--levels 550,700,1000,3000,1e4,1e5,1e6] [--budget 300]
                                     [--start-budget 100] [--starts 2] [--bound 13] [--z 1.281]

z = 1.281, order 3, general stable controllers, ``||S||_inf <= 13``.  One sweep
(:func:`synth.pareto_vary.vary_sweep` over ``max_control_sensitivity``, levels ascending,
each point warm-started from the verified points below it) with the engine's defaults for
effort goals: a first design without the effort bound (memoized: run once for the sweep),
whose optimum and seeds are turned into moved-pole seeds meeting each level
(:mod:`synth.design.goal_seeds`).  Every point is re-verified here with
:func:`synth.design.verify_controller` and the exact ``||KS||_inf``; the targets of issue 11
(0.180 s at 1e4, 0.167 s at 3000, 0.155 s at 1000) are printed beside.  Prints one line per
level and the CPU time of the sweep (timings depend on the machine's load).
"""

from __future__ import annotations

import argparse
import time

TARGETS = {1e4: 0.180, 3000.0: 0.167, 1000.0: 0.155}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="550,700,1000,3000,1e4,1e5,1e6")
    ap.add_argument("--budget", type=float, default=300.0)
    ap.add_argument("--start-budget", type=float, default=100.0)
    ap.add_argument("--starts", type=int, default=2)
    ap.add_argument("--bound", type=float, default=13.0)
    ap.add_argument("--z", type=float, default=1.281)
    args = ap.parse_args()

    from synth.design import DesignSettings, verify_controller
    from synth.design.goals import MaxControlSensitivity
    from synth.limits import control_sensitivity_floor
    from synth.pareto_vary import vary_sweep
    from synth.plants import paper_plant

    P = paper_plant(args.z)
    levels = [float(v) for v in args.levels.split(",")]
    st = DesignSettings(order=3, structure="general", max_sensitivity=args.bound, starts=args.starts,
                        time_limit=args.budget, start_time_limit=args.start_budget)
    floor = control_sensitivity_floor(P).floor
    print(f"z = {args.z}, order 3, ||S|| <= {args.bound:g}; Glover floor of ||KS||: {floor:.6g}")
    c0, t0 = time.process_time(), time.perf_counter()
    res = vary_sweep(P, [("max_control_sensitivity", levels)], st, progress=print)
    print(f"sweep: {time.process_time() - c0:.0f} s CPU, {time.perf_counter() - t0:.0f} s wall")
    print(f"{'||KS|| <=':>10} {'margin (s)':>11} {'||KS|| reached':>15} {'||S||':>8} {'|C(inf)|':>10} "
          f"{'verified':>9} {'target':>7} {'front':>6}")
    for p in res.points:
        K = p.levels["max_control_sensitivity"]
        if p.controller is None:
            print(f"{K:>10g} {'-':>11} ({p.status}: {p.reason})")
            continue
        ver = verify_controller(P, (p.controller["num"], p.controller["den"]), args.bound,
                                goals=(MaxControlSensitivity(K),))
        f = ver.figures
        tgt = TARGETS.get(K)
        print(f"{K:>10g} {ver.delay_margin:>11.5f} {f.control_sensitivity:>15.6g} {f.sensitivity:>8.4f} "
              f"{f.controller_high_frequency_gain:>10.4g} {str(ver.verified):>9} "
              f"{'' if tgt is None else f'{tgt:.3f}':>7} {str(p in res.front):>6}")


if __name__ == "__main__":
    main()
