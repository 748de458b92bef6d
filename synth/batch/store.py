"""The SQLite result store: one row per run, keyed by the run's inputs hash.

Durability: the store is in WAL mode with ``synchronous = FULL`` and every
result is committed in its own transaction by the parent process, so a
``kill -9`` at any moment loses at most the runs still in flight, never a
stored one.  ``inputs_hash`` is UNIQUE, so a result is never stored twice; a
restarted batch skips the hashes already present (:meth:`ResultStore.finished`).

Safety: a store is recognised by its ``meta`` table (``format = synth result
store``).  An SQLite file without that marker is refused and never modified
(no table is added to someone else's database); a damaged store (corrupted
pages, a missing table or column), a full disk, a read-only or missing folder
or a directory given as the store raise :class:`StoreError`, whose message is
one line naming the file and the problem.  A failed write is rolled back, so
every result committed before it stays stored.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sqlite3
from pathlib import Path
from typing import Any, Iterable, Iterator

from ..errors import SynthError
from .export import dumps
from .export import to_pandas as _rows_to_pandas

__all__ = ["ResultStore", "StoreError", "COLUMNS", "dumps", "FORMAT"]

SCHEMA_VERSION = 1

#: Value of the ``format`` key in the ``meta`` table: the marker of a synth store.
FORMAT = "synth result store"

#: SQLite's ``application_id`` header field of a synth store ("SYNB").
APPLICATION_ID = 0x53594E42

#: Error prefix of the rows an older synth stored for runs lost by Dask (not results: rerun).
LEGACY_LOST_PREFIX = "dask: "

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

#: Tables of a store and the columns each must have.
_TABLES = {"runs": COLUMNS, "suite_runs": ("suite", "inputs_hash"), "meta": ("key", "value")}

#: What an SQLite result code means for the user (prefix of ``sqlite_errorname``).
_HINTS = (
    ("SQLITE_FULL", "the disk or the database's size limit is full"),
    ("SQLITE_CORRUPT", "the file is damaged; use another --store"),
    ("SQLITE_NOTADB", "it is not an SQLite database; use another --store"),
    ("SQLITE_READONLY", "the file or its folder is read-only"),
    ("SQLITE_CANTOPEN", "check that its folder exists and is writable"),
    ("SQLITE_PERM", "permission denied"),
    ("SQLITE_BUSY", "another process holds a lock on it"),
    ("SQLITE_LOCKED", "another connection holds a lock on it"),
    ("SQLITE_IOERR", "an I/O error of the disk"),
)


class StoreError(SynthError):
    """A result store that cannot be opened, read or written (the message is one line)."""


def _explain(path: Path, exc: sqlite3.Error, action: str) -> StoreError:
    """One line for an SQLite error: the file, what synth was doing, SQLite's message and a hint."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    code = getattr(exc, "sqlite_errorname", "") or ""
    hint = next((h for prefix, h in _HINTS if code.startswith(prefix)), "")
    return StoreError(f"result store {path}: cannot {action}: {text}" + (f" ({hint})" if hint else ""))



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
        The database file; created if missing (its folder must exist).
    readonly : bool
        Open for reading only (``synth results``); the file must exist.

    Raises
    ------
    StoreError
        The path is a directory or in a missing or read-only folder, the file
        is not an SQLite database or is damaged, or it is an SQLite database
        of something else (refused, left untouched).

    Notes
    -----
    Use one store object per process; it is a context manager that closes the
    connection.
    """

    def __init__(self, path: str | Path, readonly: bool = False):
        self.path = Path(path)
        self.readonly = bool(readonly)
        self._check_path()
        created = not self.path.exists()
        self._conn = None
        try:
            if readonly and not os.access(self.path, os.W_OK):
                self._conn = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, timeout=30.0)
            elif readonly:
                # a normal connection that refuses writes: unlike mode=ro it removes the -wal and -shm
                # files of a WAL database when it closes
                self._conn = sqlite3.connect(str(self.path), timeout=30.0)
                self._conn.execute("PRAGMA query_only = ON")
            else:
                self._conn = sqlite3.connect(str(self.path), timeout=30.0)
            self._open()
        except sqlite3.Error as exc:
            self._discard(created)
            raise _explain(self.path, exc, "create it" if created else "open it") from None
        except StoreError:
            self._discard(created)
            raise

    def _discard(self, created: bool) -> None:
        """Close after a failed open; remove the file if this call created it (it holds no store)."""
        self.close()
        # only a file still empty: another process may have created a store in it meanwhile
        if created and self.path.is_file() and self.path.stat().st_size == 0:
            for suffix in ("", "-wal", "-shm", "-journal"):
                with contextlib.suppress(FileNotFoundError):
                    Path(f"{self.path}{suffix}").unlink()

    def _check_path(self) -> None:
        """Refuse a directory, a missing store (read-only) and a missing or read-only folder."""
        p = self.path
        if p.is_dir():
            raise StoreError(f"result store {p} is a directory; give a file name, e.g. {p / 'runs.sqlite'}")
        if p.exists() and not p.is_file():
            raise StoreError(f"result store {p} is not a regular file")
        if self.readonly:
            if not p.exists():
                raise StoreError(f"result store {p} not found")
            return
        folder = p.parent
        if not folder.is_dir():
            raise StoreError(f"result store {p}: its folder {folder} does not exist")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise StoreError(f"result store {p}: its folder {folder} is not writable")
        if p.exists() and not os.access(p, os.R_OK | os.W_OK):
            raise StoreError(f"result store {p} is not writable")

    def _open(self) -> None:
        """Recognise (or, if empty, create) the store before anything is written to the file."""
        conn = self._conn
        tables = {name for (name,) in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not tables:
            if self.readonly:
                raise StoreError(f"result store {self.path} is empty: no synth result store in it")
            self._create()
            return
        legacy = self._recognise(tables)
        missing = [t for t in _TABLES if t not in tables]
        if missing:
            raise StoreError(f"result store {self.path} is damaged: table {missing[0]} is missing")
        for table, columns in _TABLES.items():
            have = {row[1] for row in conn.execute(f"PRAGMA table_info({table})")}
            lacking = [c for c in columns if c not in have]
            if lacking:
                raise StoreError(f"result store {self.path} is damaged: table {table} lacks the columns "
                                 f"{', '.join(lacking)}")
        problems = [row[0] for row in conn.execute("PRAGMA quick_check(1)")]
        if problems != ["ok"]:
            raise StoreError(f"result store {self.path} is damaged (SQLite integrity check: "
                             f"{' '.join(str(problems[0]).split())}); use another --store")
        if not self.readonly:
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("PRAGMA synchronous=FULL")
            if legacy:  # a store of an earlier synth: add the marker
                with conn:
                    conn.execute("INSERT OR IGNORE INTO meta (key, value) VALUES ('format', ?)", (FORMAT,))

    def _recognise(self, tables: set[str]) -> bool:
        """Check the ``meta`` marker; returns True for a store of an earlier synth without ``format``."""
        foreign = StoreError(
            f"{self.path} is an SQLite database but not a synth result store (no synth meta marker; tables: "
            f"{', '.join(sorted(tables))}); refusing to modify it, give another --store"
        )
        if "meta" not in tables:
            raise foreign
        try:
            meta = dict(self._conn.execute("SELECT key, value FROM meta"))
        except sqlite3.OperationalError:  # a table named meta, but not ours
            raise foreign from None
        version = meta.get("schema_version")
        if meta.get("format") == FORMAT:
            legacy = False
        elif version is not None and "runs" in tables and "suite_runs" in tables:
            legacy = True
        else:
            raise foreign
        if str(version) != str(SCHEMA_VERSION):
            raise StoreError(f"result store {self.path} has schema {version}, this synth reads {SCHEMA_VERSION}")
        return legacy

    def _create(self) -> None:
        conn = self._conn
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=FULL")
        conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
        # tables and marker in one transaction: a failure leaves no half-made store
        conn.executescript(
            "BEGIN;\n" + _DDL + f"\nINSERT OR IGNORE INTO meta (key, value) VALUES ('format', '{FORMAT}'), "
            f"('schema_version', '{SCHEMA_VERSION}');\nCOMMIT;"
        )

    @contextlib.contextmanager
    def _guard(self, action: str) -> Iterator[None]:
        """Turn an SQLite error into a one-line :class:`StoreError` (the transaction is rolled back)."""
        try:
            yield
        except sqlite3.Error as exc:
            raise _explain(self.path, exc, action) from None

    # ------------------------------------------------------------------ context
    def close(self) -> None:
        """Close the connection (idempotent)."""
        if self._conn is not None:
            self._conn.close()
            self._conn = None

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
        with self._guard(f"store the result of run {spec['inputs_hash'][:12]}"), self._conn:  # one transaction
            cur = self._conn.execute(sql, row)
        return cur.rowcount > 0

    def add_members(self, suite: str, hashes: Iterable[str]) -> None:
        """Record that the runs ``hashes`` belong to ``suite`` (one transaction).

        A run is stored once even when several suites contain it (the hash is
        of the inputs only); this table lets ``rows(suite=...)`` find it from
        every suite it belongs to.

        Parameters
        ----------
        suite : str
            Name of the suite.
        hashes : iterable of str
            Inputs hashes (:func:`synth.batch.suite.inputs_hash`) of the suite's runs.
        """
        with self._guard("record the runs of the suite"), self._conn:
            self._conn.executemany(
                "INSERT OR IGNORE INTO suite_runs (suite, inputs_hash) VALUES (?, ?)", ((suite, h) for h in hashes)
            )

    # ------------------------------------------------------------------ reading
    def finished(self, hashes: Iterable[str] | None = None, include_errors: bool = True) -> set[str]:
        """Hashes already stored, i.e. runs with a result.

        Parameters
        ----------
        hashes : iterable of str, optional
            Only these hashes (default: every stored run).
        include_errors : bool
            Count runs stored with status ``error`` as finished (default).

        Notes
        -----
        Rows an earlier synth stored for runs lost by Dask (error text
        starting with ``"dask: "``) are not results and are not counted:
        a resume reruns and replaces them (:meth:`lost_rows`).
        """
        sql = "SELECT inputs_hash FROM runs WHERE " + ("status = 'ok'" if not include_errors else
                                                       "(status = 'ok' OR error IS NULL OR substr(error, 1, ?) != ?)")
        args = () if not include_errors else (len(LEGACY_LOST_PREFIX), LEGACY_LOST_PREFIX)
        with self._guard("read the stored runs"):
            done = {h for (h,) in self._conn.execute(sql, args)}
        return done if hashes is None else done & set(hashes)

    def lost_rows(self, hashes: Iterable[str] | None = None) -> set[str]:
        """Hashes of rows an earlier synth stored for runs lost by Dask (to be rerun and replaced).

        Parameters
        ----------
        hashes : iterable of str, optional
            Only these hashes (default: every such row).
        """
        sql = "SELECT inputs_hash FROM runs WHERE status = 'error' AND substr(error, 1, ?) = ?"
        with self._guard("read the stored runs"):
            found = {h for (h,) in self._conn.execute(sql, (len(LEGACY_LOST_PREFIX), LEGACY_LOST_PREFIX))}
        return found if hashes is None else found & set(hashes)

    def count(self) -> int:
        """Number of stored runs."""
        with self._guard("count the stored runs"):
            return self._conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0]

    def rows(self, suite: str | None = None, status: str | None = None, hashes: Iterable[str] | None = None) -> list[dict]:
        """Stored runs as dicts (JSON columns decoded), in insertion order.

        ``suite`` selects the runs of that suite, including those first
        computed under another suite with the same inputs.

        Parameters
        ----------
        suite : str, optional
            Only the runs of this suite (default: every suite).
        status : str, optional
            Only runs with this status (``"ok"`` or ``"error"``).
        hashes : iterable of str, optional
            Only runs with these inputs hashes.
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
        with self._guard("read the stored runs"):
            records = self._conn.execute(sql, args).fetchall()
        for values in records:
            row = dict(zip(COLUMNS, values))
            if wanted is not None and row["inputs_hash"] not in wanted:
                continue
            for c in _JSON_COLUMNS:
                row[c] = _loads(row[c])
            out.append(row)
        return out

    def to_pandas(self, suite: str | None = None, status: str | None = None):
        """The stored runs as a :class:`pandas.DataFrame`, one flat row per run.

        Parameters
        ----------
        suite : str, optional
            Only the runs of this suite.
        status : str, optional
            Only runs with this status (``"ok"`` or ``"error"``).

        Returns
        -------
        pandas.DataFrame
            The columns of :func:`synth.batch.export.flatten` (``param.<name>``,
            ``fig.<name>`` and the plain columns); see :func:`synth.batch.export.to_pandas`.

        Raises
        ------
        SynthError
            pandas is not installed.
        """
        return _rows_to_pandas(self.rows(suite=suite, status=status))
