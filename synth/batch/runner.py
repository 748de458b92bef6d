"""Run a suite into a result store, resuming where a previous run stopped."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from ..core.status import SweepStatus
from ..core.display import Display
from .executors import InfrastructureError, make_executor
from .progress import Progress
from .store import ResultStore, StoreError
from .suite import Suite, expand, load_suite
from .tasks import TASKS

__all__ = ["BatchSummary", "run_batch"]


@dataclass(frozen=True)
class BatchSummary(Display):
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
    status : SweepStatus
        ``complete`` if every run of the suite is now in the store,
        ``incomplete`` otherwise (see ``failure``).
    left : int
        Runs of the suite not in the store: the next call runs them.
    failure : str or None
        Why this call stopped early: the executor failed (a worker process
        killed, the Dask scheduler lost) or the store could not be written
        (disk full).  Not a result of any run: nothing was stored for the
        runs it cost.  ``None`` if the call ran everything it had to.
    """

    _headline = ("suite", "status", "total", "ran", "ok", "errors", "left", ("wall_time", "s"))

    suite: str
    store: str
    executor: str
    total: int
    skipped: int
    ran: int
    ok: int
    errors: int
    wall_time: float
    status: SweepStatus
    left: int = 0
    failure: str | None = None

    def to_dict(self) -> dict:
        """The summary as a JSON-able dict (``status`` as its string value)."""
        out = dict(self.__dict__)
        out["status"] = str(self.status)
        return out


def run_batch(
    suite: Suite | str | Path,
    store: str | Path | ResultStore = "runs.sqlite",
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    dask_local: int | None = None,
    chunk_size: int | None = None,
    executor=None,
    retry_errors: bool = False,
    progress: bool = True,
) -> BatchSummary:
    """Run every run of ``suite`` that is not yet in ``store``.

    Parameters
    ----------
    suite : Suite or path
        A loaded suite or a suite file.
    store : path or ResultStore
        SQLite result store (created if missing), or an open store (not closed here).
    workers : int, optional
        Process-pool size (default ``os.cpu_count()``; 0 runs in this process).
    scheduler : str, optional
        Dask scheduler address.
    dask_local : int, optional
        Start a Dask LocalCluster with this many workers.
    chunk_size : int, optional
        Runs sent to a worker at once (default: sized from the measured run
        times, see :class:`synth.batch.executors.ChunkPlanner`).
    executor : optional
        An executor object (overrides the four options above; not closed here).
    retry_errors : bool
        Also rerun the runs stored with status ``error`` (their rows are replaced).
    progress : bool
        Show a progress line on stderr.

    Returns
    -------
    BatchSummary
        With ``status = incomplete`` and ``failure`` set if the executor
        failed or the store could not be written during the run; every result
        that arrived before is stored, and calling again resumes.

    Raises
    ------
    StoreError
        The store cannot be opened (nothing was run).
    SynthError
        The suite or the executor options are invalid, or the executor cannot start.
    """
    t0 = time.perf_counter()
    if not isinstance(suite, Suite):
        suite = load_suite(suite)
    specs = expand(suite)
    own_store = not isinstance(store, ResultStore)
    db = ResultStore(store) if own_store else store
    failure: str | None = None
    stored: set[str] = set()
    try:
        hashes = [s["inputs_hash"] for s in specs]
        db.add_members(suite.name, hashes)
        finished = db.finished(hashes, include_errors=not retry_errors)
        replace = db.lost_rows(hashes) if not retry_errors else set()
        todo = [s for s in specs if s["inputs_hash"] not in finished]
        bar = Progress(len(specs), already=len(finished), label=f"synth batch {suite.name}", enabled=progress)
        own = executor is None
        ex = None
        if todo:
            ex = executor if executor is not None else make_executor(workers, scheduler, dask_local, chunk_size,
                                                                     preload=TASKS[suite.task].preload)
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
                    h = spec["inputs_hash"]
                    db.put(spec, result, executor=desc, replace=retry_errors or h in replace)
                    stored.add(h)
                    bar.update(result["status"])
        except (InfrastructureError, StoreError) as exc:
            # not a result of any run: stop, keep what is stored, report what is left
            failure = str(exc)
            if own and ex is not None:
                ex.abort()
            ex = None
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
    finally:
        if own_store:
            db.close()
    left = len(todo) - len(stored)
    return BatchSummary(
        suite=suite.name,
        store=str(db.path),
        executor=desc,
        total=len(specs),
        skipped=len(finished),
        ran=bar.ok + bar.errors,
        ok=bar.ok,
        errors=bar.errors,
        wall_time=time.perf_counter() - t0,
        status=SweepStatus.COMPLETE if left == 0 else SweepStatus.INCOMPLETE,
        left=left,
        failure=failure,
    )
