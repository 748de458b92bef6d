"""Pareto benchmark: the default sweep of ``synth pareto problems/c3.toml``, its wall time and its front.

    python benchmarks/bench_pareto.py [--bounds 6:40:12] [--problem problems/c3.toml] [--no-stop]
                                      [--json out.json]

Runs :func:`synth.pareto.pareto_sweep` exactly as ``synth pareto PROBLEM`` does with its
defaults (the problem's ``[design]`` table, bounds ``6:40:12``, the
:class:`~synth.design.DesignSettings` defaults, 2 chains), then prints per point the bound, the
exact ``||S||_inf`` and delay margin, the ceiling under the bound, the point's wall time,
the stop reasons of its design, and the whole sweep's wall and CPU time.

"today" is the front the README quoted before stopping on convergence (the report's
sweep, order 3): for every point the margin must be at least today's margin at the largest
quoted bound not above the point's bound (the front cannot fall as the bound loosens).
Timings depend on the load of the machine (2 cores shared); CPU time (this process and the
chains' processes) is printed beside.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time

from synth.core.serialize import to_jsonable
from synth.design.settings import DesignSettings
from synth.pareto import parse_bounds, pareto_sweep
from synth.problems import load

#: The README's front before this benchmark (bound -> verified margin, s)
TODAY = {6.0: 0.0280, 7.0: 0.0542, 8.5: 0.1186, 10.0: 0.1548, 13.0: 0.2059, 20.0: 0.2075, 40.0: 0.2090}


def today_at(bound: float) -> float:
    """Today's margin at the largest quoted bound not above ``bound`` (0 below 6)."""
    ks = [b for b in TODAY if b <= bound * (1 + 1e-12)]
    return TODAY[max(ks)] if ks else 0.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--problem", default=os.path.join(here, "..", "problems", "c3.toml"))
    ap.add_argument("--bounds", default="6:40:12")
    ap.add_argument("--no-stop", action="store_true", help="stop_on_convergence = False (the old behaviour)")
    ap.add_argument("--chains", type=int, default=2, help="chains of the sweep (synth pareto's default 2)")
    ap.add_argument("--json", help="write the sweep's to_dict() and the timings here")
    args = ap.parse_args(argv)
    prob = load(args.problem)
    table = {k: v for k, v in dict(prob.design or {}).items() if k != "max_sensitivity"}
    st = DesignSettings.from_mapping(table, source=args.problem)
    if args.no_stop:
        st = st.replace(stop_on_convergence=False)
    bounds = parse_bounds(args.bounds)
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    child0 = ru0.ru_utime + ru0.ru_stime
    t0, c0 = time.perf_counter(), time.process_time()
    res = pareto_sweep(prob.plant, bounds, st, chains=args.chains,
                       progress=lambda m: print(f"  {m}", file=sys.stderr, flush=True))
    wall = time.perf_counter() - t0
    # CPU of this process and of the chains' processes (children, waited for)
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = time.process_time() - c0 + ru.ru_utime + ru.ru_stime - child0
    print(f"{'bound':>7} {'||S||':>8} {'margin (s)':>11} {'today':>7} {'ceiling':>8} {'ratio':>6} {'time':>6}  status")
    worse = 0
    for p in res.points:
        ref = today_at(p.bound)
        ok = p.delay_margin >= ref - 1e-4
        worse += not ok
        ceil = p.ceiling.ceiling if p.ceiling is not None else float("nan")
        print(f"{p.bound:7.3f} {p.peak_sensitivity:8.4g} {p.delay_margin:11.5f} {ref:7.4f} {ceil:8.5f} "
              f"{p.ceiling_ratio:6.3f} {p.wall_time:6.1f}  {p.status}{'' if ok else '  BELOW TODAY'}")
    print(f"front: {len(res.front)} points, margins {res.front[0].delay_margin:.4f} .. {res.front[-1].delay_margin:.4f} s"
          if res.front else "front: empty")
    print(f"sweep wall time {wall:.1f} s, CPU time {cpu:.1f} s (load average {os.getloadavg()[0]:.2f}); "
          f"points below today's front: {worse}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(to_jsonable({"result": res.to_dict(), "wall_time": wall, "cpu_time": cpu,
                                   "below_today": worse}), fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
