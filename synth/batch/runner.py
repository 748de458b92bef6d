"""Run a suite into a result store, resuming where a previous run stopped."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from .executors import make_executor
from .progress import Progress
from .store import ResultStore
from .suite import Suite, expand, load_suite

__all__ = ["BatchSummary", "run_batch"]


@dataclass(frozen=True)
class BatchSummary:
    """What a call of :func:`run_batch` did.

    Attributes
    ----------
    suite : str
        Suite name.
    store : str
        Path of the result store.
    executor : str
        Description of the executor used.
    total : int
        Distinct runs in the suite.
    skipped : int
        Runs found finished in the store and not rerun.
    ran : int
        Runs computed and stored by this call.
    ok, errors : int
        Of the runs computed by this call, how many succeeded / failed.
    wall_time : float
        Seconds spent in this call (including executor start-up).
    status : str
        ``"complete"`` if every run of the suite is now in the store.
    """

    suite: str
    store: str
    executor: str
    total: int
    skipped: int
    ran: int
    ok: int
    errors: int
    wall_time: float
    status: str

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def run_batch(
    suite: Suite | str | Path,
    store: str | Path = "runs.sqlite",
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    executor=None,
    retry_errors: bool = False,
    progress: bool = True,
) -> BatchSummary:
    """Run every run of ``suite`` that is not yet in ``store``.

    Parameters
    ----------
    suite : Suite or path
        A loaded suite or a suite file.
    store : path
        SQLite result store (created if missing).
    workers : int, optional
        Process-pool size (default ``os.cpu_count()``; 0 runs in this process).
    scheduler : str, optional
        Dask scheduler address.
    dask_local : int, optional
        Start a Dask LocalCluster with this many workers.
    executor : optional
        An executor object (overrides the three options above; not closed here).
    retry_errors : bool
        Also rerun the runs stored with status ``error`` (their rows are replaced).
    progress : bool
        Show a progress line on stderr.

    Returns
    -------
    BatchSummary
    """
    t0 = time.perf_counter()
    if not isinstance(suite, Suite):
        suite = load_suite(suite)
    specs = expand(suite)
    with ResultStore(store) as db:
        db.add_members(suite.name, (s["inputs_hash"] for s in specs))
        finished = db.finished((s["inputs_hash"] for s in specs), include_errors=not retry_errors)
        todo = [s for s in specs if s["inputs_hash"] not in finished]
        bar = Progress(len(specs), already=len(finished), label=f"synth batch {suite.name}", enabled=progress)
        own = executor is None
        ex = None
        if todo:
            ex = executor if executor is not None else make_executor(workers, scheduler, dask_local)
        desc = ex.description if ex is not None else "none"
        if progress:
            bar.stream.write(
                f"synth batch {suite.name}: {len(specs)} runs, {len(finished)} already stored, "
                f"{len(todo)} to run on {desc}\n"
            )
            bar.stream.flush()
        try:
            if todo:
                bar.start()
                for spec, result in ex.run(todo):
                    db.put(spec, result, executor=desc, replace=retry_errors)
                    bar.update(result["status"])
        except BaseException:
            if todo:
                bar.finish()
            if own and ex is not None:
                ex.abort()
            raise
        if todo:
            bar.finish()
        if own and ex is not None:
            ex.close()
        left = len(set(s["inputs_hash"] for s in specs) - db.finished())
    return BatchSummary(
        suite=suite.name,
        store=str(store),
        executor=desc,
        total=len(specs),
        skipped=len(finished),
        ran=bar.ok + bar.errors,
        ok=bar.ok,
        errors=bar.errors,
        wall_time=time.perf_counter() - t0,
        status="complete" if left == 0 else "incomplete",
    )
