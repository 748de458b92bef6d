"""Benchmark of ``synth batch``: the same suite in one process, on 1 and 2 local workers (and Dask).

Usage::

    python benchmarks/bench_batch.py                    # kappa_c3, hmax_z, design_bench (about 3 min)
    python benchmarks/bench_batch.py --suite benchmarks/suites/design_small.toml --repeat 1   # minutes
    python benchmarks/bench_batch.py --suite benchmarks/suites/kappa_c3.toml --dask

The baseline is one process: the runs computed in the benchmark's own
process (``--workers 0``), which pays no dispatch at all.  Each executor is
started and warmed up (its workers spawned and the numerical modules
imported; for the baseline, the same modules imported here) before the clock
starts, so the "best s" column measures the batch itself: expansion, dispatch
(chunks of runs, see ``synth.batch.executors.ChunkPlanner``), the tasks, one
SQLite commit per result.  The start-up time is shown beside it.  ``--chunk-size 1``
times the executors without chunks (every run dispatched alone).  Each suite
runs ``--repeat`` times per executor (fresh store each time) and the best time
counts, since the machine may be shared.  Every configuration must store
exactly the figures of the baseline ("same" column).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import tempfile
import time
from pathlib import Path

import importlib

from synth.batch import DaskExecutor, ProcessExecutor, ResultStore, SerialExecutor, expand, load_suite, run_batch
from synth.batch.executors import PRELOAD

HERE = Path(__file__).resolve().parent
DEFAULT_SUITES = (
    ("kappa_c3.toml", None),
    ("hmax_z.toml", "synth.placement"),
    ("design_bench.toml", "synth.design"),
)


def _warm_up(ex, workers: int) -> None:
    """Make every worker start and import its modules (selftest runs that sleep)."""
    if type(ex) is SerialExecutor:  # the baseline: this process imports what the workers preload
        for mod in PRELOAD:
            importlib.import_module(mod)
        return
    warm = [
        {"inputs_hash": f"warm{i}", "task": "selftest", "params": {"x": float(i), "seed": 0, "sleep": 0.3, "fail": ""}}
        for i in range(workers)
    ]
    for _ in ex.run(warm):
        pass


def _figures(store: Path) -> dict:
    with ResultStore(store, readonly=True) as db:
        return {r["inputs_hash"]: (r["status"], r["figures"], r["controller_num"], r["controller_den"]) for r in db.rows()}


def bench_suite(path: Path, configs, tmp: Path, repeat: int) -> list[dict]:
    suite = load_suite(path)
    n = len(expand(suite))
    out, baseline = [], None
    for label, make, workers in configs:
        t0 = time.perf_counter()
        ex = make()
        _warm_up(ex, workers)
        startup = time.perf_counter() - t0
        times, task_times, figs, errors = [], [], None, 0
        try:
            for k in range(repeat):  # fresh store each time; the best time is the least disturbed one
                store = tmp / f"{suite.name}-{label.replace(' ', '_')}-{k}.sqlite"
                summary = run_batch(suite, store, executor=ex, progress=False)
                times.append(summary.wall_time)
                errors = summary.errors
                f = _figures(store)
                if figs is not None and f != figs:
                    raise SystemExit(f"{label}: repeated runs of {suite.name} differ")
                figs = f
                with ResultStore(store, readonly=True) as db:
                    rows = db.rows()
                task_times.append((sum(r["wall_time"] or 0.0 for r in rows), sum(r["cpu_time"] or 0.0 for r in rows)))
        finally:
            ex.close()
        best = min(times)
        if baseline is None:
            baseline = (best, figs)
        out.append(
            {
                "suite": suite.name,
                "runs": n,
                "errors": errors,
                "executor": label,
                "startup": startup,
                "run": best,
                "median": sorted(times)[len(times) // 2],
                "task_time": task_times[times.index(best)][0],
                "task_cpu": task_times[times.index(best)][1],
                "speedup": baseline[0] / best,
                "same": figs == baseline[1],
            }
        )
        print(f"  {suite.name}: {label}: " + ", ".join(f"{t:.2f}" for t in times) + " s", file=sys.stderr)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", action="append", type=Path, help="suite file(s) (default: the suites in benchmarks/suites)")
    ap.add_argument("--dask", action="store_true", help="also time a Dask LocalCluster with 2 worker processes")
    ap.add_argument("--repeat", type=int, default=2, help="runs per configuration; the best time counts (default 2)")
    ap.add_argument("--chunk-size", type=int, default=None,
                    help="runs per chunk for the pool and Dask (default: adaptive; 1 = no chunks)")
    args = ap.parse_args(argv)
    suites = args.suite
    if not suites:
        suites = [HERE / "suites" / name for name, need in DEFAULT_SUITES
                  if (HERE / "suites" / name).exists() and (need is None or importlib.util.find_spec(need))]
    chunk = args.chunk_size
    configs = [
        ("one process", SerialExecutor, 0),
        ("pool 1 worker", lambda: ProcessExecutor(1, chunk_size=chunk), 1),
        ("pool 2 workers", lambda: ProcessExecutor(2, chunk_size=chunk), 2),
    ]
    if args.dask:
        configs.append(("dask local 2", lambda: DaskExecutor(local=2, chunk_size=chunk), 2))
    rows = []
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp:
        for path in suites:
            rows += bench_suite(path, configs, Path(tmp), args.repeat)
    head = f"{'suite':<14} {'runs':>5} {'err':>4} {'executor':<16} {'start-up s':>10} {'best s':>8} {'median s':>8} {'sum task s':>10} {'sum cpu s':>9} {'runs/s':>8} {'speed-up':>8}  same"
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['suite']:<14} {r['runs']:>5} {r['errors']:>4} {r['executor']:<16} {r['startup']:>10.2f} {r['run']:>8.2f} {r['median']:>8.2f} "
              f"{r['task_time']:>10.2f} {r['task_cpu']:>9.2f} {r['runs'] / r['run']:>8.1f} {r['speedup']:>7.2f}x  {'yes' if r['same'] else 'NO'}")
    print(f"baseline: one process (runs in the benchmark's process); chunks: {chunk or 'adaptive'}; "
          f"speed-up = best baseline time / best time over {args.repeat} runs "
          "(same process, executors warmed up before timing; sum task s / sum cpu s = wall / CPU time inside the tasks; "
          "sum task s above sum cpu s means the workers waited for a core)")
    print(f"machine: {os.cpu_count()} cores, load average {load0:.1f} before, {os.getloadavg()[0]:.1f} after "
          "(a load above the core count means other processes took CPU from the workers)")
    return 0 if all(r["same"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
