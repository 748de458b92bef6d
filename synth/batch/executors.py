"""Executors: where the runs of a batch are computed.

Every executor yields ``(spec, result)`` pairs as runs finish; the parent
process stores them.  All of them call the same top-level worker function
:func:`synth.batch.tasks.execute`, so their results are identical.

- :class:`SerialExecutor`: in this process (``--workers 0``; debugging).
- :class:`ProcessExecutor`: a local :class:`concurrent.futures.ProcessPoolExecutor`
  with the ``spawn`` start method (the default).
- :class:`DaskExecutor`: Dask distributed, either an existing scheduler
  (``--scheduler tcp://host:8786``) or a :class:`distributed.LocalCluster`
  started for the batch (``--dask-local N``).  Workers need synth installed;
  problem files travel inside the run specs.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
import os
from typing import Iterable, Iterator

from ..errors import SynthError
from .tasks import execute, worker_init

__all__ = ["SerialExecutor", "ProcessExecutor", "DaskExecutor", "make_executor", "PRELOAD"]

#: Modules the process-pool workers import at start-up (cheap if already loaded).
PRELOAD = ("numpy", "scipy.linalg", "control", "synth.lti", "synth.analysis", "synth.problems", "synth.placement")


#: Environment variables that size the BLAS / OpenMP thread pools of a worker.
BLAS_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
                    "NUMEXPR_NUM_THREADS")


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
        except Exception:  # noqa: BLE001
            failed.append(mod)
    return failed


class SerialExecutor:
    """Run every spec in this process, one after the other."""

    description = "serial"

    def run(self, specs: Iterable[dict]) -> Iterator[tuple[dict, dict]]:
        for spec in specs:
            yield spec, execute(spec)

    def close(self) -> None:
        pass

    def abort(self) -> None:
        """Stop without waiting for runs in flight (default: same as close)."""
        self.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class ProcessExecutor(SerialExecutor):
    """A local process pool (``spawn``), at most ``4 * workers`` runs in flight.

    Parameters
    ----------
    workers : int
        Number of worker processes (default: ``os.cpu_count()``).
    preload : tuple of str
        Modules each worker imports when it starts.
    """

    def __init__(self, workers: int | None = None, preload: tuple[str, ...] = PRELOAD):
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise SynthError(f"--workers must be at least 1 for a process pool, got {workers}")
        limit_blas_threads()
        self.description = f"process pool ({self.workers} worker{'s' if self.workers > 1 else ''})"
        self._pool = cf.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=worker_init,
            initargs=(preload,),
        )

    def run(self, specs: Iterable[dict]) -> Iterator[tuple[dict, dict]]:
        pending: dict[cf.Future, dict] = {}
        it = iter(specs)
        window = 4 * self.workers
        exhausted = False
        try:
            while True:
                while not exhausted and len(pending) < window:
                    try:
                        spec = next(it)
                    except StopIteration:
                        exhausted = True
                        break
                    pending[self._pool.submit(execute, spec)] = spec
                if not pending:
                    return
                done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    spec = pending.pop(fut)
                    try:
                        result = fut.result()
                    except cf.process.BrokenProcessPool:
                        raise SynthError(
                            "a worker process died (out of memory or a crash in native code); "
                            "the finished results are stored, re-run the batch to resume"
                        ) from None
                    yield spec, result
        finally:
            for fut in pending:
                fut.cancel()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def abort(self) -> None:
        """Stop now (Ctrl-C): cancel queued runs and terminate the workers."""
        procs = list(getattr(self._pool, "_processes", {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            if proc.is_alive():
                proc.terminate()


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
    """

    def __init__(self, scheduler: str | None = None, local: int | None = None, processes: bool = True):
        if (scheduler is None) == (local is None):
            raise SynthError("give exactly one of a scheduler address or a LocalCluster size")
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise SynthError("the Dask executors need dask and distributed: pip install 'synth[dask]'") from None
        self._cluster = None
        try:
            if scheduler is not None:
                self._client = Client(scheduler, timeout="20s")
                self.description = f"dask scheduler {scheduler}"
            else:
                if local < 1:
                    raise SynthError(f"--dask-local needs at least 1 worker, got {local}")
                self._cluster = LocalCluster(
                    n_workers=int(local),
                    threads_per_worker=1,
                    processes=processes,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
                self._client = Client(self._cluster)
                self.description = f"dask LocalCluster ({local} worker{'s' if local > 1 else ''})"
        except (OSError, TimeoutError) as exc:
            self.close()
            raise SynthError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
        # import synth and the numerical modules on every worker now, not in the first runs
        failed = self._client.run(_preload, PRELOAD)
        broken = sorted({m for mods in failed.values() for m in mods if m.startswith("synth")})
        if broken:
            self.close()
            raise SynthError(f"Dask workers cannot import {', '.join(broken)}: install synth on the workers")

    def run(self, specs: Iterable[dict]) -> Iterator[tuple[dict, dict]]:
        from distributed import as_completed

        futures = {}
        for spec in specs:
            fut = self._client.submit(execute, spec, key=f"synth-run-{spec['inputs_hash'][:20]}", pure=False)
            futures[fut] = spec
        if not futures:
            return
        try:
            for fut in as_completed(list(futures)):
                spec = futures[fut]
                try:
                    result = fut.result()
                except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: the run becomes an error row
                    from .tasks import _last_line  # local: private helper

                    result = {
                        "inputs_hash": spec["inputs_hash"],
                        "status": "error",
                        "error": f"dask: {_last_line(exc)}",
                        "error_type": type(exc).__name__,
                        "figures": {},
                        "controller": None,
                    }
                yield spec, result
        finally:
            for fut in futures:
                if not fut.done():
                    fut.cancel()

    def close(self) -> None:
        client = getattr(self, "_client", None)
        if client is not None:
            client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(workers: int | None = None, scheduler: str | None = None, dask_local: int | None = None):
    """The executor the CLI options select (process pool unless a Dask option is given)."""
    if scheduler is not None and dask_local is not None:
        raise SynthError("--scheduler and --dask-local are mutually exclusive")
    if scheduler is not None or dask_local is not None:
        return DaskExecutor(scheduler=scheduler, local=dask_local)
    if workers == 0:
        return SerialExecutor()
    return ProcessExecutor(workers)
