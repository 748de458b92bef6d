"""The wall time ``synth reproduce`` would take on N idle cores, from the CPU seconds of a run.

Usage::

    python benchmarks/bench_report_schedule.py reproduce/report.json            # 2 cores
    python benchmarks/bench_report_schedule.py reproduce/report.json --slots 1 --slots 2 --slots 4

Wall times measured on a shared machine are not figures to quote; CPU seconds
are (nearly) independent of the load.  This reads the ``_cpu_s`` of every job
of a parallel run (the shared computations and the sections), and plays the
report's own scheduler (:mod:`synth.report.schedule`: every job one process,
its needs first, the longest critical path first) with those costs: the
makespan is the report's wall time on that many idle cores (no start-up, no
fork or transfer costs).  It prints the two lower bounds beside it: the
critical path (the longest chain of CPU seconds along the dependencies) and
the total CPU divided by the cores.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from synth.report import SECTIONS, report_jobs
from synth.report.schedule import estimate_schedule


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report", type=Path, help="report.json of a parallel `synth reproduce` run")
    ap.add_argument("--slots", type=int, action="append", help="cores (repeatable; default 2)")
    args = ap.parse_args(argv)
    numbers = json.loads(args.report.read_text())
    cpu = numbers.get("_cpu_s") or {}
    sections = [s for s in SECTIONS if s in cpu]
    deps = report_jobs(sections)
    missing = [job for job in deps if job not in cpu]
    if missing:
        print(f"{args.report}: no CPU seconds for {missing} (a serial run, or another version of the report)",
              file=sys.stderr)
        return 2
    print(f"{len(deps)} jobs, {sum(cpu[j] for j in deps):.1f} s of CPU in all")
    for slots in args.slots or [2]:
        est = estimate_schedule(deps, cpu, slots)
        print(f"\n{slots} core(s): makespan {est.makespan:.1f} s; critical path {est.critical_path:.1f} s, "
              f"total / cores {est.total / slots:.1f} s")
        for job, (start, end) in sorted(est.starts.items(), key=lambda kv: kv[1]):
            print(f"  {job:20s} {start:7.1f} -> {end:7.1f}  ({cpu[job]:.1f} s, needs {', '.join(deps[job]) or '-'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
