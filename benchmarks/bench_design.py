"""Design benchmark: targets of issue 5 and scipy's differential evolution as the baseline.

    python benchmarks/bench_design.py [--quick] [--budget 50] [--runs 1] [--cases nobound,M20,...]
    python benchmarks/bench_design.py --stopping [--quick] [--budget 60] [--cases ...]
    python benchmarks/bench_design.py --stopping --defaults [--quick] [--cases ...]

``--stopping``: each target designed twice in this process, with the stopping rules
(``stop_on_convergence``, the default) and without them (every start runs to the budget, the
old behaviour), both with ``--budget`` as a CPU budget (``time_limit``, a third of it per
start) and no iteration budget, after the process's memos are filled: wall and CPU time to
the result, verified margin, stop reason, the ratios, and the median ratios at the end.
With ``--defaults`` both runs use the engine's default budgets instead (7,500 IPOPT iterations
per design, 2,500 per start, which decide; CPU caps 120 / 40 s as a last resort): ``synth
design`` with and without ``--no-stop``, deterministic in the iterations, so the ratio does not
move with the machine's speed the way a CPU budget's does.

Every margin printed is the exact, verified one (synth.design.verify_controller).

synth: :func:`synth.design.design` (general stable controller, default starts) with
the wall-time budget ``--budget``.  Columns: verified margin, ||S||_inf, wall time
and the time to 99 % of that margin ("t99": setup plus the starts up to the first
that reached it).

Baseline: scipy's differential evolution on the same parameterization
(``make_parameterization(plant, "general", order)``: the same 2k+1 numbers, the
same bounds of the log parameters; numerator coefficients within +-10x those of
the paper's C3, resp. +-1000 when C3 is not representable), with the same exact
verification as the objective (margin, minus ln(||S||/M) when over the bound,
1 + the number of unstable closed-loop poles when unstable), for the same wall
time as the synth run.  Its initial population holds synth's structured seeds
(the paper's C3, 1.09 C3, Co1, the Nevanlinna-Pick controller, the reductions)
beside a Latin hypercube; it restarts if the population converges early.  Columns: best verified
margin meeting the bound, and the time DE needed to reach 99 % of synth's margin
(">" the budget when it never did).  "ratio" = that time / synth's "t99"
(how much longer DE needs for the same margin; a lower bound when it never got
there).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

import numpy as np
import scipy.optimize as sopt

from synth.analysis import closed_loop_poles
from synth.design import (DesignSettings, MultiStartSolver, design, design_ceiling, make_parameterization,
                          paper_seeds, verify_controller)
from synth.lti import series
from synth.plants import paper_plant

TARGETS = {  # name: (z, order, M, target margin or None)
    "nobound": (1.281, 3, None, 0.20),
    "M20": (1.281, 3, 20.0, 0.195),
    "M13": (1.281, 3, 13.0, 0.19),
    **{f"M{m}": (1.281, 3, float(m), None) for m in range(6, 13)},
    "z1.7321-o2": (1.7321, 2, None, 0.141),
    "z1.7321-o3": (1.7321, 3, None, 0.141),
}
QUICK = ["nobound", "M20", "M13", "M12", "M11", "M10", "M9", "M8", "M7", "M6", "z1.7321-o2", "z1.7321-o3"]


def synth_seeds(P, order):
    """The structured seeds synth starts from (paper's controllers, Nevanlinna-Pick, reductions)."""
    from synth.design.seeds import reduction_seeds
    from synth.sensitivity_bound import min_sensitivity

    out = list(paper_seeds(P))
    nps = min_sensitivity(P, rtol=0.01)
    if nps.controller is not None and nps.controller_stable:
        out.append(("Nevanlinna-Pick", nps.controller))
    return out + reduction_seeds(P, order)[0]


class _Budget(Exception):
    """Raised by the objective when the wall-time budget is used up."""


def de_baseline(z, order, M, budget, target, seed=0):
    """Differential evolution on the same parameterization; returns (margin, peak, time to target, wall)."""
    P = paper_plant(z)
    par = make_parameterization(P, "general", order)
    x3 = par.from_controller(paper_seeds(P)[0][1]) if order == 3 else None
    lb, ub = par.lb.copy(), par.ub.copy()
    for i, k in enumerate(par._kinds):
        if k == "lin":
            ref = abs(x3[i]) if x3 is not None else 100.0
            lb[i], ub[i] = -10 * max(ref, 1.0), 10 * max(ref, 1.0)
    t0 = time.perf_counter()
    best = {"dm": 0.0, "peak": math.inf, "t_target": math.inf}

    def f(x):
        if time.perf_counter() - t0 > budget:
            raise _Budget
        try:
            v = verify_controller(P, par.controller(x), M)
        except Exception:
            return 1.0
        if not v.stable_at_zero or not v.controller_stable:
            # graded: one more per closed-loop pole in the right half plane
            return 1.0 + float(np.sum(closed_loop_poles(series(P, par.controller(x))).real >= 0))
        pen = 0.0 if M is None or v.peak_sensitivity <= M else math.log(v.peak_sensitivity / M)
        if pen == 0.0 and v.delay_margin > best["dm"]:
            best.update(dm=v.delay_margin, peak=v.peak_sensitivity)
            if v.delay_margin >= target and not math.isfinite(best["t_target"]):
                best["t_target"] = time.perf_counter() - t0
        return -v.delay_margin + pen

    # the initial population holds synth's structured seeds (those representable in the
    # bounds) beside a Latin hypercube: the baseline starts from the same information
    seeds = [par.from_controller(C) for _, C in synth_seeds(P, order)]
    seeds = [x for x in seeds if x is not None and np.all(x >= lb) and np.all(x <= ub)]
    restart = 0
    while time.perf_counter() - t0 < budget:
        # restarted with a new seed if the population converges before the budget is used
        rng = np.random.default_rng(1000 * seed + restart)
        n, npop = par.size, 15 * par.size
        cut = (np.arange(npop)[:, None] + rng.random((npop, n))) / npop
        for j in range(n):
            cut[:, j] = cut[rng.permutation(npop), j]
        pop = lb + cut * (ub - lb)
        if restart == 0 and seeds:
            pop[:len(seeds)] = np.array(seeds)[:npop]
        try:
            sopt.differential_evolution(f, list(zip(lb, ub)), seed=1000 * seed + restart, maxiter=100000,
                                        polish=False, init=pop, tol=0)
        except _Budget:
            break
        restart += 1
    return best["dm"], best["peak"], best["t_target"], time.perf_counter() - t0


def stopping_table(names, budget, starts, defaults=False):
    """Time to a verified design with and without the stopping rule, same settings otherwise.

    ``defaults``: both runs with the engine's default budgets (``DesignSettings()``: the
    iteration budgets decide, the CPU caps are a last resort), i.e. ``synth design`` as a user
    runs it with and without ``--no-stop``; ``budget`` and ``starts`` are then unused.
    """
    head = (f"{'case':11s} {'M':>5s} | {'stop: DM':>9s} {'time':>6s} {'cpu':>6s} {'reason':>36s} | "
            f"{'full: DM':>9s} {'time':>6s} {'cpu':>6s} | {'ratio':>5s} {'cpu r.':>6s} {'dDM':>9s}")
    print(head)
    print("-" * len(head))
    ratios, cpu_ratios, worst = [], [], math.inf
    for name in names:
        z, order, M, _ = TARGETS[name]
        # the budget in CPU seconds decides both runs (no iteration budgets): the full run is the
        # old behaviour, every start to its budget
        if defaults:
            kw = dict(order=order, max_sensitivity=M)
        else:
            kw = dict(order=order, max_sensitivity=M, starts=starts, time_limit=budget,
                      start_time_limit=budget / 3, iteration_limit=None, start_iteration_limit=None)
        # the per-process memos (Nevanlinna-Pick floor, reduction seeds, the ceiling every result
        # carries) are filled before either run is timed, so neither pays them (the ceiling is
        # memoized per plant and bound: unfilled, the first run alone paid its 0.5 to 2.5 s)
        MultiStartSolver(paper_plant(z), DesignSettings(**kw))
        design_ceiling(paper_plant(z), M)
        c0 = time.process_time()
        a = design(paper_plant(z), stop_on_convergence=True, **kw)
        c1 = time.process_time()
        b = design(paper_plant(z), stop_on_convergence=False, **kw)
        c2 = time.process_time()
        ratio = a.wall_time / max(b.wall_time, 1e-9)
        cpu_ratio = (c1 - c0) / max(c2 - c1, 1e-9)
        ratios.append(ratio)
        cpu_ratios.append(cpu_ratio)
        worst = min(worst, a.delay_margin - b.delay_margin)
        print(f"{name:11s} {('none' if M is None else f'{M:g}'):>5s} | {a.delay_margin:9.5f} {a.wall_time:6.1f} "
              f"{c1 - c0:6.1f} {a.stop_reason:>36s} | {b.delay_margin:9.5f} {b.wall_time:6.1f} {c2 - c1:6.1f} | "
              f"{ratio:5.2f} {cpu_ratio:6.2f} {a.delay_margin - b.delay_margin:+9.5f}", flush=True)
    print(f"median time ratio (stopping / full budget) {statistics.median(ratios):.2f} wall, "
          f"{statistics.median(cpu_ratios):.2f} CPU, over {len(ratios)} targets; "
          f"worst margin difference (stopping - full) {worst:+.5f} s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="every target once (12 cases, 1 run each)")
    ap.add_argument("--budget", type=float, default=50.0, help="wall-time budget (s) of one design")
    ap.add_argument("--starts", type=int, default=6)
    ap.add_argument("--runs", type=int, default=1, help="runs per case (seeds 0, 1, ...): median time")
    ap.add_argument("--cases", help="comma-separated case names")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--stopping", action="store_true", help="with and without the stopping rule")
    ap.add_argument("--defaults", action="store_true",
                    help="with --stopping: both runs on the engine's default budgets (the iteration budgets "
                         "decide; --budget and --starts unused): synth design with and without --no-stop")
    args = ap.parse_args(argv)
    names = QUICK if args.quick else list(TARGETS)
    if args.cases:
        names = args.cases.split(",")
        unknown = [n for n in names if n not in TARGETS]
        if unknown:
            ap.error(f"--cases: unknown target(s) {', '.join(unknown)} (known: {', '.join(TARGETS)})")
    if args.defaults and not args.stopping:
        ap.error("--defaults compares the stopping rule at the default budgets: it needs --stopping")
    if args.stopping:
        stopping_table(names, args.budget, args.starts, defaults=args.defaults)
        return 0
    head = (f"{'case':11s} {'z':>6s} {'ord':>3s} {'M':>5s} {'target':>6s} | {'synth DM':>8s} {'||S||':>9s} "
            f"{'status':>8s} {'time':>5s} {'t99':>6s} | {'DE DM':>8s} {'DE t99':>7s} | {'ratio':>6s}")
    print(head)
    print("-" * len(head))
    times = []
    for name in names:
        z, order, M, target = TARGETS[name]
        for run in range(args.runs):
            r = design(paper_plant(z), order=order, max_sensitivity=M, starts=args.starts, seed=run,
                       time_limit=args.budget, start_time_limit=args.budget / 3)
            times.append(r.wall_time)
            # synth's time to 99 % of its final margin: setup plus the starts up to the first
            # one that met the bound with that margin
            setup = r.wall_time - sum(st.time for st in r.starts)
            t_best, acc = r.wall_time, setup
            for st in r.starts:
                acc += st.time
                if st.status == "ok" and st.delay_margin >= 0.99 * r.delay_margin:
                    t_best = acc
                    break
            if args.no_baseline:
                dm_de, t99, t_de = math.nan, math.nan, math.nan
            else:
                dm_de, _, t99, t_de = de_baseline(z, order, M, r.wall_time, 0.99 * r.delay_margin, seed=run)
            tgt = "-" if target is None else f"{target:.3f}"
            ok = "" if target is None else ("  ok" if r.delay_margin >= target and r.status == "verified"
                                            else "  MISS")
            t99s = f"{t99:7.1f}" if math.isfinite(t99) else f">{t_de:6.1f}"
            ratio = (t99 if math.isfinite(t99) else t_de) / max(t_best, 1e-9)
            ratios = f"{ratio:6.1f}" if math.isfinite(t99) else f">{ratio:5.1f}"
            print(f"{name:11s} {z:6.4f} {order:3d} {('none' if M is None else f'{M:g}'):>5s} {tgt:>6s} | "
                  f"{r.delay_margin:8.5f} {r.peak_sensitivity:9.4g} {r.status:>8s} {r.wall_time:5.1f} "
                  f"{t_best:6.1f} | {dm_de:8.5f} {t99s} | {ratios}{ok}", flush=True)
    print(f"median design time {statistics.median(times):.1f} s over {len(times)} designs")


if __name__ == "__main__":
    sys.exit(main())
