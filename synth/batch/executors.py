"""Executors: where the runs of a batch are computed.

Every executor yields ``(spec, result)`` pairs as runs finish; the parent
process stores each one as it arrives.  All of them call the same top-level
worker function :func:`synth.batch.tasks.execute`, so their results are
identical.

- :class:`SerialExecutor`: in this process (``--workers 0``; debugging).
- :class:`ProcessExecutor`: a local :class:`concurrent.futures.ProcessPoolExecutor`
  with the ``spawn`` start method (the default).
- :class:`DaskExecutor`: Dask distributed, either an existing scheduler
  (``--scheduler tcp://host:8786``) or a :class:`distributed.LocalCluster`
  started for the batch (``--dask-local N``).  Workers need synth installed;
  problem files travel inside the run specs.

Chunks
------
Dispatching one run costs about a millisecond in a process pool and several
in Dask, as much as a margin or ``h_max`` run itself.  The pool and Dask
executors therefore send runs in *chunks* (:func:`synth.batch.tasks.execute_chunk`)
sized by a :class:`ChunkPlanner` from the run times measured so far: about
:data:`CHUNK_SECONDS` of work per chunk, never fewer chunks than keep every
worker busy to the end, and single runs for anything slow (designs).  The
first runs go out alone, so a suite of slow runs is never grouped.  Each
result of a chunk is still a row of its own, committed by the parent when the
chunk arrives; a ``kill -9`` loses at most the chunks in flight.

Failures of the executor itself
-------------------------------
:func:`~synth.batch.tasks.execute` turns every exception of the task code into
an ``error`` row, so whatever a future raises comes from the pool, the cluster
or the connection (a dead worker process, a lost scheduler, a broken pipe).
Those runs have no result: nothing is stored for them, the executor yields
every result that did arrive and then raises :class:`InfrastructureError`;
the next run of the same suite computes them.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import math
import multiprocessing
import os
import uuid
from dataclasses import dataclass, field
from typing import Iterable, Iterator

from ..errors import SynthError
from .tasks import DEFAULT_PRELOAD, execute, execute_chunk, worker_init

__all__ = [
    "SerialExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "make_executor",
    "ChunkPlanner",
    "InfrastructureError",
    "PRELOAD",
    "CHUNK_SECONDS",
]

#: Modules the workers import at start-up unless told otherwise (cheap if already loaded).
PRELOAD = DEFAULT_PRELOAD

#: Work (seconds of measured run time) the planner puts into one chunk.
CHUNK_SECONDS = 0.2

#: Environment variables that size the BLAS / OpenMP thread pools of a worker.
BLAS_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
                    "NUMEXPR_NUM_THREADS")


class InfrastructureError(SynthError):
    """The executor failed (worker process killed, pool broken, scheduler or connection lost).

    Not a result of any run: the runs it affected are not stored and the next
    resume computes them.  Raised by an executor's ``run`` after it has
    yielded every result that arrived.

    Parameters
    ----------
    message : str
        What failed, for the error message.
    lost : int
        Runs dispatched to the executor whose results did not arrive.

    Attributes
    ----------
    lost : int
        Runs dispatched to the executor whose results did not arrive.
    """

    def __init__(self, message: str, lost: int = 0):
        super().__init__(message)
        self.lost = int(lost)


def limit_blas_threads() -> None:
    """One BLAS thread per worker process (unless the user set these variables).

    The runs are small dense problems; N workers each running a multi-threaded
    BLAS only oversubscribe the cores.  Set in this process's environment so
    that the spawned workers inherit it (Dask's nanny does the same).
    """
    for var in BLAS_THREAD_VARS:
        os.environ.setdefault(var, "1")


def _preload(modules: tuple[str, ...]) -> list[str]:
    """Import ``modules`` in a (Dask) worker; returns the ones that failed."""
    import importlib

    failed = []
    for mod in modules:
        try:
            importlib.import_module(mod)
        except Exception:  # noqa: BLE001 - reported: the caller names the synth modules that failed
            failed.append(mod)
    return failed


def _describe(exc: BaseException) -> str:
    """``Type: message`` of an executor's exception, on one line."""
    text = " ".join(str(exc).split())
    name = type(exc).__name__
    return f"{name}: {text}" if text else name


@dataclass
class ChunkPlanner:
    """How many runs the next chunk gets, from the run times measured so far.

    Parameters
    ----------
    workers : int
        Workers (process-pool processes or Dask threads) the chunks are spread over.
    target_seconds : float
        Measured work per chunk to aim for (default :data:`CHUNK_SECONDS`).
    fixed : int, optional
        Always this many runs per chunk (``1`` disables chunking).
    max_size : int
        Upper bound of a chunk.

    Notes
    -----
    Before any run time is known a chunk holds one run, so slow runs are never
    grouped.  Afterwards ``target_seconds / mean run time``, capped so that at
    least two chunks per worker remain for the runs not yet sent (the tail of
    the batch stays balanced), but never below a tenth of the target's worth
    of runs (so the tail is not dispatched one millisecond run at a time).
    """

    workers: int
    target_seconds: float = CHUNK_SECONDS
    fixed: int | None = None
    max_size: int = 512
    _runs: int = field(default=0, init=False)
    _seconds: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        if self.fixed is not None and self.fixed < 1:
            raise SynthError(f"chunk size must be at least 1, got {self.fixed}")
        self.workers = max(1, int(self.workers))

    def observe(self, result: dict) -> None:
        """Account the measured wall time of one finished run.

        Parameters
        ----------
        result : dict
            The finished run's row; its ``wall_time`` (s) is counted when it is a finite number
            ``>= 0``.
        """
        wall = result.get("wall_time")
        if isinstance(wall, (int, float)) and math.isfinite(wall) and wall >= 0:
            self._runs += 1
            self._seconds += float(wall)

    @property
    def window(self) -> int:
        """Chunks to keep in flight: one per worker until a run time is known (the probes), then three.

        Before the first measurement every chunk is a single run, so a deeper window
        would dispatch several millisecond runs one by one (Dask on ``hmax_z``: 0.74x of one
        process with six probes in flight, 1.5x with chunks of 18 or 36).
        """
        return self.workers if self.fixed is None and self._runs == 0 else 3 * self.workers

    @property
    def mean_seconds(self) -> float | None:
        """Mean measured run time so far (``None`` before the first result)."""
        return self._seconds / self._runs if self._runs else None

    def size(self, remaining: int) -> int:
        """Runs in the next chunk when ``remaining`` runs are still to be sent.

        Parameters
        ----------
        remaining : int
            Number of runs not yet sent to a worker.
        """
        if remaining <= 0:
            return 0
        if self.fixed is not None:
            return min(self.fixed, remaining)
        mean = self.mean_seconds
        if mean is None:
            return 1
        per_run = max(mean, 1e-6)
        wanted = max(1, min(int(round(self.target_seconds / per_run)), self.max_size))
        # the tail: a share of what is left, but never below a tenth of the target (dispatch stays cheap)
        floor = max(1, min(wanted, int(round(0.1 * self.target_seconds / per_run))))
        balanced = remaining // (2 * self.workers)
        return max(1, min(max(balanced, floor), wanted, remaining))


class SerialExecutor:
    """Run every spec in this process, one after the other."""

    description = "serial"

    def run(self, specs: Iterable[dict]) -> Iterator[tuple[dict, dict]]:
        """Yield ``(spec, result)`` for every spec, in order.

        Parameters
        ----------
        specs : iterable of dict
            Run specs (:func:`synth.batch.suite.expand`).
        """
        for spec in specs:
            yield spec, execute(spec)

    def close(self) -> None:
        """Release the executor's resources (nothing to release here)."""

    def abort(self) -> None:
        """Stop without waiting for runs in flight (default: same as close)."""
        self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class ProcessExecutor(SerialExecutor):
    """A local process pool (``spawn``) fed with chunks of runs.

    Parameters
    ----------
    workers : int
        Number of worker processes (default: ``os.cpu_count()``).
    preload : tuple of str
        Modules each worker imports when it starts.
    chunk_size : int, optional
        Runs per chunk; default: sized from the measured run times (:class:`ChunkPlanner`).
    """

    def __init__(self, workers: int | None = None, preload: tuple[str, ...] = PRELOAD,
                 chunk_size: int | None = None):
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise SynthError(f"--workers must be at least 1 for a process pool, got {workers}")
        if chunk_size is not None and chunk_size < 1:
            raise SynthError(f"--chunk-size must be at least 1, got {chunk_size}")
        self.chunk_size = chunk_size
        limit_blas_threads()
        self.description = f"process pool ({self.workers} worker{'s' if self.workers > 1 else ''})"
        self._pool = cf.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=worker_init,
            initargs=(preload,),
        )

    def run(self, specs: Iterable[dict]) -> Iterator[tuple[dict, dict]]:
        """Yield ``(spec, result)`` as chunks finish (at most ``3 * workers`` chunks in flight).

        Parameters
        ----------
        specs : iterable of dict
            Run specs (:func:`synth.batch.suite.expand`).

        Raises
        ------
        InfrastructureError
            A worker process died (the pool is broken); raised after every
            result that arrived has been yielded.
        """
        todo = list(specs)
        planner = ChunkPlanner(self.workers, fixed=self.chunk_size)
        pending: dict[cf.Future, list[dict]] = {}
        sent = yielded = 0
        failure: BaseException | None = None
        try:
            while True:
                while failure is None and sent < len(todo) and len(pending) < planner.window:
                    n = planner.size(len(todo) - sent)
                    chunk = todo[sent:sent + n]
                    try:
                        fut = self._pool.submit(execute_chunk, chunk)
                    except (cf.process.BrokenProcessPool, RuntimeError) as exc:  # broken or shut down
                        failure = exc
                        break
                    pending[fut] = chunk
                    sent += n
                if not pending:
                    break
                done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    chunk = pending.pop(fut)
                    try:
                        results = fut.result()
                    except (cf.process.BrokenProcessPool, cf.CancelledError, OSError, EOFError) as exc:
                        # the pool's failure, not the task's (execute_chunk returns task errors as rows):
                        # no result for these runs, and no further runs can go to this pool
                        failure = failure or exc
                        continue
                    for spec, result in zip(chunk, results):
                        planner.observe(result)
                        yielded += 1
                        yield spec, result
        finally:
            for fut in pending:
                fut.cancel()
        if failure is not None:
            raise InfrastructureError(
                f"the process pool broke, a worker process was killed or crashed ({_describe(failure)})",
                lost=len(todo) - yielded,
            )

    def close(self) -> None:
        """Wait for the workers to finish and shut the pool down."""
        self._pool.shutdown(wait=True, cancel_futures=True)

    def abort(self) -> None:
        """Stop now (Ctrl-C, a broken pool): cancel queued runs and terminate the workers."""
        procs = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            if proc.is_alive():
                proc.terminate()


class _QuietLogs:
    """Silence the loggers of ``packages`` until :meth:`restore` (Dask's tracebacks on a lost scheduler)."""

    def __init__(self, packages: tuple[str, ...]):
        names = set(packages) | {n for n in logging.root.manager.loggerDict if n.split(".")[0] in packages}
        self._saved = {name: logging.getLogger(name).level for name in names}
        for name in names:
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)

    def restore(self) -> None:
        for name, level in self._saved.items():
            logging.getLogger(name).setLevel(level)
        self._saved = {}


def _connection_lost(exc: BaseException) -> bool:
    """Whether a future's exception means the client lost its scheduler (nothing more can run)."""
    from distributed.comm import CommClosedError

    return isinstance(exc, (cf.CancelledError, CommClosedError, OSError, TimeoutError))


class DaskExecutor(SerialExecutor):
    """Dask distributed: an existing scheduler or a LocalCluster of ``local`` workers.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running scheduler, e.g. ``tcp://10.0.0.5:8786``.
    local : int, optional
        Start a LocalCluster with this many single-threaded workers.
    processes : bool
        LocalCluster workers as processes (default) or threads of this process.
    chunk_size : int, optional
        Runs per task; default: sized from the measured run times (:class:`ChunkPlanner`).
    quiet_logs : bool
        Silence the ``distributed`` loggers of this process while the executor
        lives (default), so that a lost scheduler is reported in one line by
        synth instead of Dask's tracebacks.
    preload : tuple of str
        Modules each worker imports before the first run (``synth.batch.tasks``
        always: a worker without synth is reported before anything runs).
    """

    def __init__(self, scheduler: str | None = None, local: int | None = None, processes: bool = True,
                 chunk_size: int | None = None, quiet_logs: bool = True, preload: tuple[str, ...] = PRELOAD):
        if (scheduler is None) == (local is None):
            raise SynthError("give exactly one of a scheduler address or a LocalCluster size")
        if local is not None and local < 1:
            raise SynthError(f"--dask-local needs at least 1 worker, got {local}")
        if chunk_size is not None and chunk_size < 1:
            raise SynthError(f"--chunk-size must be at least 1, got {chunk_size}")
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise SynthError("the Dask executors need dask and distributed: pip install 'synth[dask]'") from None
        self.chunk_size = chunk_size
        self._cluster = None
        self._client = None
        self._quiet = _QuietLogs(("distributed", "tornado")) if quiet_logs else None
        self.address = scheduler
        try:
            if scheduler is not None:
                self._client = Client(scheduler, timeout="20s")
                self.description = f"dask scheduler {scheduler}"
            else:
                import dask

                # the workers' statistical profiler samples every 10 ms: on millisecond runs that is
                # CPU taken from the runs (a LocalCluster is synth's own, nobody reads its profiles)
                with dask.config.set({"distributed.worker.profile.enabled": False}):
                    self._cluster = LocalCluster(
                        n_workers=int(local),
                        threads_per_worker=1,
                        processes=processes,
                        dashboard_address=None,
                        silence_logs=logging.CRITICAL,
                    )
                self._client = Client(self._cluster)
                self.address = self._cluster.scheduler_address
                self.description = f"dask LocalCluster ({local} worker{'s' if local > 1 else ''})"
            if not self._client.nthreads():
                try:
                    self._client.wait_for_workers(1, timeout=30)
                except TimeoutError:
                    raise SynthError(f"the Dask scheduler {scheduler} has no workers (waited 30 s)") from None
            # import synth and the numerical modules on every worker now, not in the first runs
            failed = self._client.run(_preload, ("synth.batch.tasks",) + tuple(preload))
        except (OSError, TimeoutError) as exc:
            self.close()
            raise SynthError(f"cannot reach the Dask scheduler {scheduler}: {_describe(exc)}") from None
        except SynthError:
            self.close()
            raise
        broken = sorted({m for mods in failed.values() for m in mods if m.startswith("synth")})
        if broken:
            self.close()
            raise SynthError(f"Dask workers cannot import {', '.join(broken)}: install synth on the workers")

    def _threads(self) -> int:
        try:
            return max(1, sum(self._client.nthreads().values()))
        except (OSError, TimeoutError):  # lost already: the first submission reports it
            return 1

    def run(self, specs: Iterable[dict]) -> Iterator[tuple[dict, dict]]:
        """Yield ``(spec, result)`` as chunks finish (at most three chunks per worker thread in flight).

        Parameters
        ----------
        specs : iterable of dict
            Run specs (:func:`synth.batch.suite.expand`).

        Raises
        ------
        InfrastructureError
            The scheduler connection was lost (raised at once), or a worker
            died with some chunks (raised after the other runs finished); every
            result that arrived has been yielded first.
        """
        from distributed import as_completed

        todo = list(specs)
        threads = self._threads()
        planner = ChunkPlanner(threads, fixed=self.chunk_size)
        batch_id = uuid.uuid4().hex[:10]
        pending: dict = {}
        done_iter = as_completed()
        sent = yielded = 0
        failure: BaseException | None = None
        fatal = False

        def refill() -> None:
            nonlocal sent
            while sent < len(todo) and len(pending) < planner.window:
                n = planner.size(len(todo) - sent)
                chunk = todo[sent:sent + n]
                fut = self._client.submit(execute_chunk, chunk, key=f"synth-{batch_id}-{sent}-{n}", pure=False)
                pending[fut] = chunk
                done_iter.add(fut)
                sent += n

        try:
            try:
                refill()
            except (OSError, TimeoutError) as exc:
                failure, fatal = exc, True
            while pending and not fatal:
                fut = next(done_iter)
                chunk = pending.pop(fut)
                try:
                    results = fut.result()
                except Exception as exc:  # noqa: BLE001 - the cluster's failure (execute_chunk returns task errors as rows): no row
                    failure = failure or exc
                    fatal = _connection_lost(exc)
                    continue
                for spec, result in zip(chunk, results):
                    planner.observe(result)
                    yielded += 1
                    yield spec, result
                try:
                    refill()
                except (OSError, TimeoutError) as exc:
                    failure, fatal = exc, True
        finally:
            if pending and self._client.status == "running":
                self._client.cancel(list(pending), force=True)
        if failure is not None:
            if fatal:
                why = getattr(failure, "reason", None) or _describe(failure)
                msg = f"the connection to the Dask scheduler {self.address} was lost ({why})"
            else:
                msg = f"a Dask worker died running some of the runs ({_describe(failure)})"
            raise InfrastructureError(msg, lost=len(todo) - yielded)

    def close(self) -> None:
        """Close the client (and the LocalCluster started for the batch)."""
        try:
            if self._client is not None:
                self._client.close(timeout=10)
            if self._cluster is not None:
                self._cluster.close(timeout=10)
        except (OSError, TimeoutError):  # the scheduler is gone already: nothing left to close
            pass
        finally:
            self._client = self._cluster = None
            if self._quiet is not None:
                self._quiet.restore()
                self._quiet = None


def make_executor(workers: int | None = None, scheduler: str | None = None, dask_local: int | None = None,
                  chunk_size: int | None = None, preload: tuple[str, ...] = PRELOAD):
    """The executor the CLI options select (process pool unless a Dask option is given).

    Parameters
    ----------
    workers : int, optional
        Process-pool size (default: all cores); ``0`` runs in this process.
    scheduler : str, optional
        Address of a running Dask scheduler.
    dask_local : int, optional
        Size of a Dask LocalCluster started for the batch.
    chunk_size : int, optional
        Runs per chunk (default: sized from the measured run times).
    preload : tuple of str
        Modules the workers import at start-up (the task's :attr:`~synth.batch.tasks.TaskInfo.preload`).
    """
    if scheduler is not None and dask_local is not None:
        raise SynthError("--scheduler and --dask-local are mutually exclusive")
    if scheduler is not None or dask_local is not None:
        return DaskExecutor(scheduler=scheduler, local=dask_local, chunk_size=chunk_size, preload=preload)
    if workers == 0:
        return SerialExecutor()
    return ProcessExecutor(workers, preload=preload, chunk_size=chunk_size)
