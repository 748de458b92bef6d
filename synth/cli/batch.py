"""``synth batch SUITE.toml`` and ``synth results``: batch runs into a result store and their export."""

from __future__ import annotations

import math
import shlex
import sys
from pathlib import Path

from ..errors import SynthError
from ._common import (
    EXIT_OK,
    EXIT_PARTIAL,
    EXIT_STATUS_HELP,
    check_outputs,
    emit,
    output_options,
    print_json,
)

__all__ = ["register", "run_batch_cmd", "run_results"]


def _positive_int(name):
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise SynthError(f"{name} must be an integer, got {text!r}") from None
        if n < 0:
            raise SynthError(f"{name} must be >= 0, got {n}")
        return n

    return parse


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "batch",
        help="run a suite (problems x orders x bounds x seeds) into a resumable SQLite store",
        description="Run every run of a suite file that is not yet in the store. Each result is "
        "committed on its own, so an interrupted batch resumes where it stopped. Exit status 1 when the batch "
        "stopped early (a worker or the Dask scheduler lost, the store full: run the same command again to "
        "resume) or some runs ended with status 'error' (see synth results --status error).",
        epilog=EXIT_STATUS_HELP,
        parents=[output_options(out_help="write the summary (text or JSON) to PATH instead of stdout")],
    )
    p.add_argument("suite", metavar="SUITE.toml", help="suite file (see benchmarks/suites/)")
    p.add_argument("--store", default="runs.sqlite", help="SQLite result store (default: runs.sqlite)")
    p.add_argument("--workers", type=str, default=None,
                   help="local worker processes (default: all cores; 0 = in this process)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--scheduler", metavar="ADDRESS", default=None, help="run on a Dask scheduler, e.g. tcp://host:8786")
    g.add_argument("--dask-local", metavar="N", type=str, default=None, help="run on a Dask LocalCluster of N workers")
    p.add_argument("--chunk-size", metavar="N", type=str, default=None,
                   help="runs sent to a worker at once (default: sized from the measured run times, "
                   "about 0.2 s of work; 1 sends every run alone)")
    p.add_argument("--retry-errors", action="store_true", help="rerun runs stored with status 'error'")
    p.add_argument("--dry-run", action="store_true", help="only count the runs (total, stored, to run)")
    p.set_defaults(func=run_batch_cmd)

    r = subparsers.add_parser(
        "results",
        help="show or export the runs of a result store (table, CSV or JSON)",
        description="Print the stored runs as a table, or export them as CSV or JSON.",
        epilog=EXIT_STATUS_HELP,
        parents=[output_options(json=False, out_help="write the table, CSV or JSON to PATH instead of stdout")],
    )
    r.add_argument("--store", default="runs.sqlite", help="SQLite result store (default: runs.sqlite)")
    fmt = r.add_mutually_exclusive_group()
    fmt.add_argument("--csv", action="store_true", help="CSV, one flat row per run")
    fmt.add_argument("--json", action="store_true", help="one JSON object {store, count, runs}")
    r.add_argument("--suite", default=None, help="only runs of this suite")
    r.add_argument("--status", choices=("ok", "error"), default=None, help="only runs with this status")
    r.set_defaults(func=run_results)


def run_batch_cmd(args) -> int:
    from ..batch import expand, load_suite, run_batch
    from ..batch.store import ResultStore

    check_outputs(args)
    workers = _positive_int("--workers")(args.workers) if args.workers is not None else None
    dask_local = _positive_int("--dask-local")(args.dask_local) if args.dask_local is not None else None
    chunk_size = _positive_int("--chunk-size")(args.chunk_size) if args.chunk_size is not None else None
    if chunk_size == 0:
        raise SynthError("--chunk-size must be at least 1, got 0")
    suite = load_suite(args.suite)
    if args.dry_run:
        specs = expand(suite)
        done: set = set()
        if Path(args.store).exists():  # a dry run creates nothing
            with ResultStore(args.store, readonly=True) as db:
                done = db.finished(s["inputs_hash"] for s in specs)
        summary = {"suite": suite.name, "task": suite.task, "total": len(specs), "stored": len(done),
                   "to_run": len(specs) - len(done), "store": args.store}
        if args.json:
            print_json(summary, args)
        else:
            emit(f"{suite.name}: task {suite.task}, {len(specs)} runs, {len(done)} stored, "
                 f"{len(specs) - len(done)} to run", args)
        return EXIT_OK
    try:
        summary = run_batch(suite, args.store, workers=workers, scheduler=args.scheduler, dask_local=dask_local,
                            chunk_size=chunk_size, retry_errors=args.retry_errors, progress=not args.quiet)
    except KeyboardInterrupt:
        sys.stderr.write(f"synth batch: stopped; the finished runs are in {args.store}, "
                         "run the same command again to resume\n")
        raise
    if args.json:
        print_json(summary, args)
    else:
        emit(f"{summary.suite}: {summary.total} runs ({summary.skipped} already stored, {summary.ran} run now: "
             f"{summary.ok} ok, {summary.errors} error) in {summary.wall_time:.1f} s on {summary.executor}; "
             f"store {summary.store}", args)
    if summary.left:
        why = summary.failure or "some runs were not stored"
        sys.stderr.write(f"synth batch: stopped: {' '.join(why.split())}; {summary.left} of {summary.total} runs "
                         f"left (not stored): run `{_resume_command(args)}` again to resume them\n")
        return EXIT_PARTIAL
    errors = _stored_errors(suite, args.store)
    if errors:  # finished, but the suite has error rows (run now or stored before): partial
        if not args.quiet:
            sys.stderr.write(f"synth batch: {errors} run(s) of the suite have status 'error' (see synth results "
                             f"--store {shlex.quote(str(args.store))} --status error; --retry-errors reruns them)\n")
        return EXIT_PARTIAL
    return EXIT_OK


def _stored_errors(suite, store) -> int:
    """How many runs of ``suite`` the store holds with status ``"error"``."""
    from ..batch import expand
    from ..batch.store import ResultStore

    hashes = [s["inputs_hash"] for s in expand(suite)]
    with ResultStore(store, readonly=True) as db:
        return len(db.rows(status="error", hashes=hashes))


def _resume_command(args) -> str:
    """The ``synth batch`` command line that resumes this batch."""
    words = ["synth", "batch", args.suite, "--store", args.store]
    for flag, value in (("--workers", args.workers), ("--scheduler", args.scheduler),
                        ("--dask-local", args.dask_local), ("--chunk-size", args.chunk_size)):
        if value is not None:
            words += [flag, str(value)]
    if args.retry_errors:
        words.append("--retry-errors")
    return " ".join(shlex.quote(str(w)) for w in words)


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "inf" if math.isinf(v) else f"{v:.6g}"
    return str(v)


_SHOWN = (("delay_margin", "dm"), ("peak_sensitivity", "||S||"), ("h_max", "h_max"), ("value", "value"))


def _figures_cell(fig: dict) -> str:
    """The main figures of a run, e.g. ``dm=0.16023 ||S||=740.586``."""
    parts = [f"{short}={_fmt(_as_float(fig[key]))}" for key, short in _SHOWN if key in (fig or {})]
    if fig and "status" in fig and fig["status"] != "ok":
        parts.append(f"({fig['status']})")
    return " ".join(parts) or "-"


def _as_float(v):
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return v
    return v


def _table(rows: list[dict]) -> str:
    head = ("hash", "suite", "task", "problem", "params", "status", "figures", "wall_time", "error")
    lines = []
    for r in rows:
        params = ", ".join(f"{k}={_fmt(v)}" for k, v in sorted((r["params"] or {}).items()) if v not in (None, ""))
        lines.append((r["inputs_hash"][:10], r["suite"] or "-", r["task"], r["problem"] or "-", params, r["status"],
                      _figures_cell(r["figures"]), _fmt(r["wall_time"]), (r["error"] or "")[:60]))
    widths = [max([len(h)] + [len(l[i]) for l in lines]) for i, h in enumerate(head)]
    out = ["  ".join(h.ljust(w) for h, w in zip(head, widths)).rstrip()]
    out += ["  ".join(c.ljust(w) for c, w in zip(l, widths)).rstrip() for l in lines]
    n_ok = sum(r["status"] == "ok" for r in rows)
    out.append(f"{len(rows)} runs: {n_ok} ok, {len(rows) - n_ok} error")
    return "\n".join(out) + "\n"


def run_results(args) -> int:
    from ..batch import to_csv, to_json
    from ..batch.store import ResultStore

    check_outputs(args)
    with ResultStore(args.store, readonly=True) as db:
        rows = db.rows(suite=args.suite, status=args.status)
    if args.csv:
        text = to_csv(rows)
    elif args.json:
        text = to_json(rows, store=str(args.store))
    else:
        text = _table(rows)
    if args.out:
        try:
            with open(args.out, "w", encoding="utf-8", newline="") as fh:
                fh.write(text)
        except OSError as exc:
            raise SynthError(f"cannot write {args.out}: {exc.strerror}") from None
        if not args.quiet:
            sys.stderr.write(f"synth results: {len(rows)} runs written to {args.out}\n")
    else:
        sys.stdout.write(text)
    return EXIT_OK
