"""Batch runs: suite files, a resumable SQLite result store, local and Dask executors.

A suite file (TOML, see :mod:`synth.batch.suite`) names a task and a grid of
parameters; :func:`run_batch` expands it into runs with a stable inputs hash,
skips the runs already in the store, computes the rest on a process pool or
a Dask cluster and commits each result in its own transaction, so an
interrupted batch (even ``kill -9``) resumes without losing or duplicating a
finished result.  A failure of the executor (a killed worker, a lost Dask
scheduler) or of the store (a full disk) stores nothing for the runs it cost
and ends the call with ``status = incomplete``; calling again runs them.

Example
-------
>>> from synth.batch import run_batch, ResultStore, to_csv     # doctest: +SKIP
>>> summary = run_batch("benchmarks/suites/kappa_c3.toml", "runs.sqlite", workers=2)
>>> rows = ResultStore("runs.sqlite").rows(suite=summary.suite)
>>> frame = ResultStore("runs.sqlite").to_pandas()            # needs pandas

Modules
-------
suite      suite files and their expansion into run specs
tasks      the task registry and the worker function
store      the SQLite result store
executors  serial, process pool and Dask executors
runner     run_batch: expand, skip finished, execute, store
progress   progress line with ETA
export     CSV, JSON and pandas export
"""

from .executors import (
    ChunkPlanner,
    DaskExecutor,
    InfrastructureError,
    ProcessExecutor,
    SerialExecutor,
    make_executor,
)
from .export import flatten, to_csv, to_json, to_pandas
from .runner import BatchSummary, run_batch
from .store import ResultStore, StoreError
from .suite import Suite, expand, inputs_hash, load_suite
from .tasks import TASKS, Param, TaskInfo, execute, register_task

__all__ = [
    "run_batch",
    "BatchSummary",
    "Suite",
    "load_suite",
    "expand",
    "inputs_hash",
    "ResultStore",
    "StoreError",
    "TASKS",
    "TaskInfo",
    "Param",
    "register_task",
    "execute",
    "SerialExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "make_executor",
    "ChunkPlanner",
    "InfrastructureError",
    "flatten",
    "to_csv",
    "to_json",
    "to_pandas",
]
