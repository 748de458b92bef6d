"""The SQLite result store: one row per run, keyed by the run's inputs hash.

Durability: the store is in WAL mode with ``synchronous = FULL`` and every
result is committed in its own transaction by the parent process, so a
``kill -9`` at any moment loses at most the runs still in flight, never a
stored one.  ``inputs_hash`` is UNIQUE, so a result is never stored twice; a
restarted batch skips the hashes already present (:meth:`ResultStore.finished`).
"""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path
from typing import Any, Iterable

from ..core.serialize import dumps as _dumps
from ..errors import SynthError

__all__ = ["ResultStore", "COLUMNS", "dumps"]

SCHEMA_VERSION = 1

#: Columns of the ``runs`` table, in order (``id`` first).
COLUMNS = (
    "id",
    "inputs_hash",
    "suite",
    "task",
    "problem",
    "problem_sha256",
    "params",
    "status",
    "error",
    "error_type",
    "controller_num",
    "controller_den",
    "controller_ko",
    "delay_margin",
    "peak_sensitivity",
    "figures",
    "wall_time",
    "cpu_time",
    "started_at",
    "finished_at",
    "host",
    "pid",
    "executor",
    "versions",
)

_JSON_COLUMNS = ("params", "controller_num", "controller_den", "figures", "versions")

_DDL = """
CREATE TABLE IF NOT EXISTS runs (
    id               INTEGER PRIMARY KEY AUTOINCREMENT,
    inputs_hash      TEXT NOT NULL UNIQUE,
    suite            TEXT,
    task             TEXT NOT NULL,
    problem          TEXT,
    problem_sha256   TEXT,
    params           TEXT NOT NULL,
    status           TEXT NOT NULL CHECK (status IN ('ok', 'error')),
    error            TEXT,
    error_type       TEXT,
    controller_num   TEXT,
    controller_den   TEXT,
    controller_ko    REAL,
    delay_margin     REAL,
    peak_sensitivity REAL,
    figures          TEXT NOT NULL,
    wall_time        REAL,
    cpu_time         REAL,
    started_at       TEXT,
    finished_at      TEXT,
    host             TEXT,
    pid              INTEGER,
    executor         TEXT,
    versions         TEXT
);
CREATE INDEX IF NOT EXISTS runs_suite ON runs (suite);
CREATE TABLE IF NOT EXISTS suite_runs (
    suite       TEXT NOT NULL,
    inputs_hash TEXT NOT NULL,
    PRIMARY KEY (suite, inputs_hash)
);
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
"""


def dumps(obj: Any) -> str:
    """Strict JSON (``inf`` as the string ``"inf"``), keys sorted, compact."""
    return _dumps(obj, compact=True)


def _loads(text: str | None) -> Any:
    if text is None:
        return None
    return json.loads(text)


def _real(x: Any) -> float | None:
    """A figure as a REAL column (``"inf"`` strings back to float, non-numbers to NULL)."""
    if isinstance(x, bool) or x is None:
        return None
    if isinstance(x, str):
        try:
            x = float(x)
        except ValueError:
            return None
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(x) else x


class ResultStore:
    """A SQLite file of batch results.

    Parameters
    ----------
    path : str or pathlib.Path
        The database file; created (with its folder) if missing.
    readonly : bool
        Open for reading only (``synth results``); the file must exist.

    Notes
    -----
    Use one store object per process; it is a context manager that closes the
    connection.
    """

    def __init__(self, path: str | Path, readonly: bool = False):
        self.path = Path(path)
        try:
            if readonly:
                if not self.path.is_file():
                    raise SynthError(f"result store {self.path} not found")
                self._conn = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, timeout=30.0)
            else:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self._conn = sqlite3.connect(str(self.path), timeout=30.0)
                self._conn.execute("PRAGMA journal_mode=WAL")
                self._conn.execute("PRAGMA synchronous=FULL")
                self._conn.executescript(_DDL)
                with self._conn:
                    self._conn.execute(
                        "INSERT OR IGNORE INTO meta (key, value) VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),)
                    )
            self._check_schema()
        except sqlite3.DatabaseError as exc:
            raise SynthError(f"result store {self.path} is not a usable SQLite database: {exc}") from None

    def _check_schema(self) -> None:
        try:
            row = self._conn.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
        except sqlite3.OperationalError:
            raise SynthError(f"{self.path} is not a synth result store (no meta table)") from None
        if row is None or int(row[0]) != SCHEMA_VERSION:
            raise SynthError(f"result store {self.path} has schema {row and row[0]}, expected {SCHEMA_VERSION}")

    # ------------------------------------------------------------------ context
    def close(self) -> None:
        self._conn.close()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ writing
    def put(self, spec: dict, result: dict, executor: str = "", replace: bool = False) -> bool:
        """Commit one run's result in its own transaction.

        Parameters
        ----------
        spec : dict
            The run spec (:func:`synth.batch.suite.expand`).
        result : dict
            The worker's row (:func:`synth.batch.tasks.execute`).
        executor : str
            Short description of the executor, stored with the row.
        replace : bool
            Overwrite an existing row with the same hash (retrying errors);
            otherwise an existing row is kept.

        Returns
        -------
        bool
            True if the row was written.
        """
        if result["inputs_hash"] != spec["inputs_hash"]:
            raise SynthError("result does not belong to its run spec (inputs hash differs)")
        figures = result.get("figures") or {}
        ctrl = result.get("controller") or {}
        row = {
            "inputs_hash": spec["inputs_hash"],
            "suite": spec.get("suite"),
            "task": spec["task"],
            "problem": spec.get("problem"),
            "problem_sha256": spec.get("problem_sha256"),
            "params": dumps(spec["params"]),
            "status": result["status"],
            "error": result.get("error"),
            "error_type": result.get("error_type"),
            "controller_num": dumps(ctrl["num"]) if "num" in ctrl else None,
            "controller_den": dumps(ctrl["den"]) if "den" in ctrl else None,
            "controller_ko": _real(ctrl.get("ko")),
            "delay_margin": _real(figures.get("delay_margin")),
            "peak_sensitivity": _real(figures.get("peak_sensitivity")),
            "figures": dumps(figures),
            "wall_time": result.get("wall_time"),
            "cpu_time": result.get("cpu_time"),
            "started_at": result.get("started_at"),
            "finished_at": result.get("finished_at"),
            "host": result.get("host"),
            "pid": result.get("pid"),
            "executor": executor,
            "versions": dumps(result.get("versions") or {}),
        }
        cols = ", ".join(row)
        marks = ", ".join(f":{c}" for c in row)
        if replace:
            updates = ", ".join(f"{c} = excluded.{c}" for c in row if c != "inputs_hash")
            sql = f"INSERT INTO runs ({cols}) VALUES ({marks}) ON CONFLICT(inputs_hash) DO UPDATE SET {updates}"
        else:
            sql = f"INSERT INTO runs ({cols}) VALUES ({marks}) ON CONFLICT(inputs_hash) DO NOTHING"
        with self._conn:  # one transaction per result
            cur = self._conn.execute(sql, row)
        return cur.rowcount > 0

    def add_members(self, suite: str, hashes: Iterable[str]) -> None:
        """Record that the runs ``hashes`` belong to ``suite`` (one transaction).

        A run is stored once even when several suites contain it (the hash is
        of the inputs only); this table lets ``rows(suite=...)`` find it from
        every suite it belongs to.
        """
        with self._conn:
            self._conn.executemany(
                "INSERT OR IGNORE INTO suite_runs (suite, inputs_hash) VALUES (?, ?)", ((suite, h) for h in hashes)
            )

    # ------------------------------------------------------------------ reading
    def finished(self, hashes: Iterable[str] | None = None, include_errors: bool = True) -> set[str]:
        """Hashes already stored (optionally only those with status ``ok``)."""
        sql = "SELECT inputs_hash FROM runs" + ("" if include_errors else " WHERE status = 'ok'")
        done = {h for (h,) in self._conn.execute(sql)}
        return done if hashes is None else done & set(hashes)

    def count(self) -> int:
        return self._conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0]

    def rows(self, suite: str | None = None, status: str | None = None, hashes: Iterable[str] | None = None) -> list[dict]:
        """Stored runs as dicts (JSON columns decoded), in insertion order.

        ``suite`` selects the runs of that suite, including those first
        computed under another suite with the same inputs.
        """
        where, args = [], []
        if suite is not None:
            where.append("(suite = ? OR inputs_hash IN (SELECT inputs_hash FROM suite_runs WHERE suite = ?))")
            args += [suite, suite]
        if status is not None:
            where.append("status = ?")
            args.append(status)
        sql = f"SELECT {', '.join(COLUMNS)} FROM runs"
        if where:
            sql += " WHERE " + " AND ".join(where)
        sql += " ORDER BY id"
        out = []
        wanted = None if hashes is None else set(hashes)
        for values in self._conn.execute(sql, args):
            row = dict(zip(COLUMNS, values))
            if wanted is not None and row["inputs_hash"] not in wanted:
                continue
            for c in _JSON_COLUMNS:
                row[c] = _loads(row[c])
            out.append(row)
        return out
