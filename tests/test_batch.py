"""Batch runs: suite expansion, the SQLite store, resume after kill -9, executors, export, CLI."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from synth.analysis import delay_margin, peak_sensitivity
from synth.batch import (
    DaskExecutor,
    ProcessExecutor,
    ResultStore,
    SerialExecutor,
    expand,
    load_suite,
    run_batch,
    to_csv,
)
from synth.errors import ProblemFileError
from synth.lti import series
from synth.problems import load

ROOT = Path(__file__).resolve().parents[1]
C3 = ROOT / "problems" / "c3.toml"
CLI = [sys.executable, "-m", "synth.cli"]


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def _selftest_suite(tmp_path: Path, n: int = 24, sleep: float = 0.08) -> Path:
    return _write(
        tmp_path / "selftest.toml",
        f"""
[suite]
name = "st"
task = "selftest"
[grid]
x = {{ start = 0.0, stop = 4.0, num = {n // 2} }}
seeds = [0, 1]
[params]
sleep = {sleep}
""",
    )


class _UnpacedTime:
    """``time`` for :mod:`synth.batch.tasks` without ``sleep``: the selftest's sleep only paces a
    subprocess batch so that it can be killed mid-run; the figures of a run do not depend on it."""

    def sleep(self, seconds: float) -> None:
        return None

    def __getattr__(self, name):
        return getattr(time, name)


@contextlib.contextmanager
def _unpaced():
    """In-process (serial) runs of the selftest task without its sleep (the inputs, hash and figures unchanged)."""
    from synth.batch import tasks

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(tasks, "time", _UnpacedTime())
        yield


def _margin_suite(tmp_path: Path) -> Path:
    return _write(
        tmp_path / "margin.toml",
        f"""
[suite]
name = "kappa-c3"
task = "margin"
[grid]
problems = ["{C3.as_posix()}"]
kappa = [0.9, 1.0, 1.05, 1.09, 1.1, 1.15]
[params]
h_max = 0.5
""",
    )


def _figures(store: Path) -> dict:
    """hash -> everything that must not depend on how or when the run was computed."""
    with ResultStore(store, readonly=True) as db:
        return {
            r["inputs_hash"]: (r["status"], r["error"], r["params"], r["figures"], r["controller_num"],
                               r["controller_den"], r["delay_margin"], r["peak_sensitivity"])
            for r in db.rows()
        }


def _count(store: Path) -> int:
    if not store.exists():
        return 0
    try:
        con = sqlite3.connect(f"file:{store}?mode=ro", uri=True, timeout=5)
        try:
            return con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        finally:
            con.close()
    except sqlite3.OperationalError:  # table not created yet
        return 0


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


# ----------------------------------------------------------------------------- suite files


def test_expand_grid_hashes_and_types(tmp_path):
    suite = load_suite(_selftest_suite(tmp_path, n=6))
    specs = expand(suite)
    assert len(specs) == suite.size == 6
    assert [s["params"]["x"] for s in specs[::2]] == [0.0, 2.0, 4.0]
    assert {s["params"]["seed"] for s in specs} == {0, 1}
    assert len({s["inputs_hash"] for s in specs}) == 6
    # the hash depends on inputs only: same suite elsewhere, ints for floats -> same hashes
    other = _write(tmp_path / "sub.toml", "[suite]\nname='other'\ntask='selftest'\n[grid]\nx=[0, 2, 4]\nseed=[0, 1]\n"
                   "[params]\nsleep=0.08\n")
    assert {s["inputs_hash"] for s in expand(load_suite(other))} == {s["inputs_hash"] for s in specs}
    # the problem's content, not its path, enters the hash
    copy = _write(tmp_path / "copy_of_c3.toml", C3.read_text())
    a = expand(load_suite(_margin_suite(tmp_path)))
    b_file = _write(tmp_path / "m2.toml", _margin_suite(tmp_path).read_text().replace(C3.as_posix(), copy.name))
    b = expand(load_suite(b_file))
    assert [s["inputs_hash"] for s in a] == [s["inputs_hash"] for s in b]
    _write(copy, C3.read_text().replace("gain = 0.6258", "gain = 0.62580001"))
    assert not {s["inputs_hash"] for s in a} & {s["inputs_hash"] for s in expand(load_suite(b_file))}


@pytest.mark.parametrize(
    "body, needle",
    [
        ("[suite]\ntask = 'nope'\n", "suite.task: expected one of"),
        ("[suite]\ntask = 'selftest'\n[grid]\nkappa = [1.0]\n", "grid.kappa: expected a parameter of task 'selftest'"),
        ("[suite]\ntask = 'selftest'\n[grid]\nx = 'a'\n", "grid.x: expected a finite number, got 'a'"),
        ("[suite]\ntask = 'selftest'\n[grid]\nseeds = [1.5]\n", "grid.seeds: expected an integer, got 1.5"),
        ("[suite]\ntask = 'margin'\n", "grid.problems: expected a list of problem files"),
        ("[suite]\ntask = 'margin'\n[grid]\nproblems = ['missing.toml']\n", "grid.problems: expected existing problem files"),
        ("[suite]\ntask = 'selftest'\n[grid]\nx = {start = 0, stop = 1}\n", "grid.x: expected a list of values or a table"),
        ("[suite]\ntask = 'selftest'\n[grid]\nx = [1, 1]\n", "grid.x: expected distinct values"),
        ("[suite]\ntask = 'selftest'\n[grid]\nx = [1]\n[params]\nx = 2\n", "params.x: expected a parameter that is not"),
        ("[suite]\ntask = 'selftest'\n[gird]\n", "gird: expected only the tables"),
        ("[suite\n", "not valid TOML"),
    ],
)
def test_bad_suite_names_file_and_key(tmp_path, body, needle):
    path = _write(tmp_path / "bad.toml", body)
    with pytest.raises(ProblemFileError) as info:
        load_suite(path)
    assert str(path) in str(info.value) and needle in str(info.value)


def test_malformed_suite_exit_2_one_line(tmp_path):
    path = _write(tmp_path / "bad.toml", "[suite]\ntask = 'selftest'\n[grid]\nseeds = ['zero']\n")
    proc = subprocess.run(CLI + ["batch", str(path), "--store", str(tmp_path / "s.sqlite")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad.toml" in lines[0] and "grid.seeds" in lines[0] and "integer" in lines[0]
    assert proc.stdout == ""


# ----------------------------------------------------------------------------- store and tasks


def test_margin_task_matches_direct_analysis(tmp_path):
    store = tmp_path / "m.sqlite"
    summary = run_batch(_margin_suite(tmp_path), store, executor=SerialExecutor(), progress=False)
    assert (summary.total, summary.ran, summary.ok, summary.status) == (6, 6, 6, "complete")
    problem = load(C3)
    with ResultStore(store) as db:
        rows = {r["params"]["kappa"]: r for r in db.rows()}
    for kappa, row in rows.items():
        loop = series(problem.plant, kappa * problem.controller)
        assert row["delay_margin"] == pytest.approx(delay_margin(loop).margin, rel=1e-12)
        ps = peak_sensitivity(loop).peak
        assert row["peak_sensitivity"] == ps or row["peak_sensitivity"] == pytest.approx(ps, rel=1e-12)
        assert row["controller_num"] == pytest.approx(list(kappa * problem.controller.num[0][0]), rel=1e-12)
    # the paper's numbers: C3 has delay margin 0.16 and ||S|| about 740 (Fig. 9)
    assert rows[1.0]["delay_margin"] == pytest.approx(0.1602, abs=5e-4)
    assert rows[1.0]["peak_sensitivity"] == pytest.approx(740, rel=0.01)
    assert 0.147 <= rows[1.09]["delay_margin"] <= 0.150
    ivs = rows[1.0]["figures"]["stability_intervals"]
    assert ivs[0][0] == 0.0 and ivs[0][1] == pytest.approx(rows[1.0]["delay_margin"], rel=1e-9)


def test_errors_become_rows_and_retry(tmp_path):
    path = _write(tmp_path / "fail.toml", "[suite]\ntask = 'selftest'\n[grid]\nfail = ['', 'synth', 'crash']\n"
                  "[params]\nsleep = 0.0\nx = 1.5\n")
    store = tmp_path / "f.sqlite"
    s1 = run_batch(path, store, executor=SerialExecutor(), progress=False)
    assert (s1.ok, s1.errors) == (1, 2)
    with ResultStore(store) as db:
        rows = {r["params"]["fail"]: r for r in db.rows()}
    assert rows[""]["status"] == "ok" and rows[""]["figures"]["value"] == pytest.approx(math.sin(1.5) * math.exp(-0.0225))
    assert rows["synth"]["status"] == "error" and rows["synth"]["error"] == "selftest asked to fail at x = 1.5"
    assert rows["synth"]["error_type"] == "SynthError"
    assert rows["crash"]["error"] == "RuntimeError: selftest crash at x = 1.5"
    # finished (even failed) runs are skipped; --retry-errors reruns the failures only
    assert run_batch(path, store, executor=SerialExecutor(), progress=False).ran == 0
    s3 = run_batch(path, store, executor=SerialExecutor(), progress=False, retry_errors=True)
    assert (s3.ran, s3.errors) == (2, 2)
    with ResultStore(store) as db:
        assert db.count() == 3


def test_store_rejects_duplicates(tmp_path):
    suite = load_suite(_selftest_suite(tmp_path, n=2, sleep=0.0))
    spec = expand(suite)[0]
    result = SerialExecutor().run([spec]).__next__()[1]
    with ResultStore(tmp_path / "d.sqlite") as db:
        assert db.put(spec, result) is True
        assert db.put(spec, result) is False
        assert db.count() == 1
        assert db._conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


# ----------------------------------------------------------------------------- kill -9 and resume


@pytest.mark.slow
def test_kill_9_then_resume_equals_uninterrupted_run(tmp_path):
    suite = _selftest_suite(tmp_path, n=24, sleep=0.1)
    store = tmp_path / "killed.sqlite"
    cmd = CLI + ["batch", str(suite), "--store", str(store), "--workers", "2", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 40
    while _count(store) < 6:
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline, "batch stored nothing in 40 s"
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    with ResultStore(store, readonly=True) as db:
        before = {r["inputs_hash"]: r for r in db.rows()}
    assert 6 <= len(before) < 24
    # the orphaned pool workers notice their parent is gone and exit
    worker_pids = {r["pid"] for r in before.values()}
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in worker_pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(p) for p in worker_pids)

    resumed = subprocess.run(cmd[:-1] + ["--json"], capture_output=True, text=True, timeout=60)
    assert resumed.returncode == 0, resumed.stderr
    summary = json.loads(resumed.stdout)
    assert summary["skipped"] == len(before) and summary["ran"] == 24 - len(before)
    assert summary["status"] == "complete"

    with ResultStore(store, readonly=True) as db:
        after = {r["inputs_hash"]: r for r in db.rows()}
        n_rows, n_distinct = db._conn.execute("SELECT COUNT(*), COUNT(DISTINCT inputs_hash) FROM runs").fetchone()
    assert n_rows == n_distinct == 24
    for h, row in before.items():  # nothing stored before the kill was lost or rewritten
        assert after[h] == row

    clean = tmp_path / "clean.sqlite"
    with _unpaced():
        run_batch(suite, clean, executor=SerialExecutor(), progress=False)
    assert _figures(store) == _figures(clean)


# ----------------------------------------------------------------------------- Dask


@pytest.mark.slow
def test_dask_local_cluster_equals_process_pool(tmp_path):
    suite = _margin_suite(tmp_path)
    pool_store, dask_store = tmp_path / "pool.sqlite", tmp_path / "dask.sqlite"
    run_batch(suite, pool_store, workers=2, progress=False)
    with DaskExecutor(local=2, processes=False) as ex:
        summary = run_batch(suite, dask_store, executor=ex, progress=False)
    assert summary.executor.startswith("dask LocalCluster"), summary
    a, b = _figures(pool_store), _figures(dask_store)
    assert summary.ok == 6, b
    assert len(a) == 6
    for h in a:  # bit-identical figures and controllers
        assert a[h] == b[h], (a[h], b[h])


# ----------------------------------------------------------------------------- export


def test_results_export_csv_and_json(tmp_path, capsys):
    from synth.cli import main

    store = tmp_path / "e.sqlite"
    run_batch(_margin_suite(tmp_path), store, executor=SerialExecutor(), progress=False)
    with ResultStore(store) as db:
        rows = {r["inputs_hash"]: r for r in db.rows()}

    assert main(["results", "--store", str(store), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["count"] == 6 and len(doc["runs"]) == 6
    for run in doc["runs"]:
        row = rows[run["inputs_hash"]]
        dm = float(run["delay_margin"])  # "inf" strings parse too
        assert dm == row["delay_margin"]
        assert run["controller"]["num"] == row["controller_num"] and run["params"] == row["params"]
        assert run["controller"]["den"] == row["controller_den"] and run["controller"]["ko"] == row["controller_ko"]
        assert "controller_num" not in run

    csv_file = tmp_path / "runs.csv"
    assert main(["results", "--store", str(store), "--csv", "--out", str(csv_file)]) == 0
    assert "6 runs written" in capsys.readouterr().err
    table = list(csv.DictReader(io.StringIO(csv_file.read_text())))
    assert len(table) == 6
    for rec in table:
        row = rows[rec["inputs_hash"]]
        assert float(rec["param.kappa"]) == row["params"]["kappa"]
        assert float(rec["fig.delay_margin"]) == row["delay_margin"]
        assert json.loads(rec["controller_den"]) == row["controller_den"]
    assert to_csv([]).startswith("inputs_hash,")

    assert main(["results", "--store", str(store)]) == 0
    out = capsys.readouterr().out
    assert "6 runs: 6 ok, 0 error" in out and "dm=0.16023" in out
    assert main(["results", "--store", str(tmp_path / "none.sqlite")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_progress_line_counts_and_eta():
    from synth.batch.progress import Progress, format_duration

    buf = io.StringIO()
    bar = Progress(10, already=4, label="t", stream=buf)
    assert bar.eta() == math.inf
    bar.start()
    for status in ("ok", "error", "ok"):
        time.sleep(0.01)
        bar.update(status)
    bar.finish()
    last = buf.getvalue().strip().splitlines()[-1]
    assert last.startswith("t: 7/10  70% [") and "2 ok, 1 error" in last and "ETA 0:00" in last
    assert 0 < bar.eta() < 1.0  # 3 left at about 10 ms each
    assert (format_duration(75), format_duration(3725), format_duration(math.inf)) == ("1:15", "1:02:05", "?")


def test_hmax_task_reproduces_paper_values(tmp_path):
    pytest.importorskip("synth.placement")
    path = _write(tmp_path / "h.toml", "[suite]\ntask = 'hmax'\n[grid]\nz = [1.281, 1.7321, 3.0]\nlevel = [0.95, 1.0]\n")
    store = tmp_path / "h.sqlite"
    summary = run_batch(path, store, executor=SerialExecutor(), progress=False)
    assert (summary.ok, summary.errors) == (4, 2)
    with ResultStore(store) as db:
        got = {(r["params"]["z"], r["params"]["level"]): r for r in db.rows()}
    # the paper's h_max (level 0.95, docs/theory/gamma_h.md#which-level-the-paper-used) and the exact value at level 1
    assert got[1.281, 0.95]["figures"]["h_max"] == pytest.approx(0.172, abs=6e-4)
    assert got[1.7321, 0.95]["figures"]["h_max"] == pytest.approx(0.127, abs=6e-4)
    assert got[1.281, 1.0]["figures"]["h_max"] == pytest.approx(0.177, abs=6e-4)
    # z between the poles violates parity interlacing: an error row naming the reason
    assert got[3.0, 1.0]["status"] == "error" and got[3.0, 1.0]["error_type"] == "NotStronglyStabilizableError"
    assert "parity interlacing" in got[3.0, 1.0]["error"]


def test_runs_shared_between_suites_are_stored_once(tmp_path):
    store = tmp_path / "shared.sqlite"
    a = _write(tmp_path / "a.toml", "[suite]\nname = 'a'\ntask = 'selftest'\n[grid]\nx = [1, 2, 3]\n[params]\nsleep = 0\n")
    b = _write(tmp_path / "b.toml", "[suite]\nname = 'b'\ntask = 'selftest'\n[grid]\nx = [2, 3, 4]\n[params]\nsleep = 0\n")
    run_batch(a, store, executor=SerialExecutor(), progress=False)
    sb = run_batch(b, store, executor=SerialExecutor(), progress=False)
    assert (sb.skipped, sb.ran) == (2, 1)
    with ResultStore(store) as db:
        assert db.count() == 4
        assert sorted(r["params"]["x"] for r in db.rows(suite="b")) == [2.0, 3.0, 4.0]
        assert sorted(r["params"]["x"] for r in db.rows(suite="a")) == [1.0, 2.0, 3.0]


# ----------------------------------------------------------------------------- chunks


def test_chunk_planner_sizes():
    from synth.batch.executors import ChunkPlanner

    planner = ChunkPlanner(2, target_seconds=0.2)
    assert planner.size(100) == 1  # nothing measured yet: one run at a time (slow runs are never grouped)
    assert planner.window == 2  # ... and one such probe per worker in flight
    for _ in range(10):
        planner.observe({"wall_time": 0.002})
    assert planner.window == 6
    assert planner.mean_seconds == pytest.approx(0.002)
    assert planner.size(1000) == 100  # 0.2 s of work
    assert planner.size(100) == 25  # two chunks per worker remain for the tail
    assert planner.size(30) == 10  # ... but never less than 0.02 s of work at once
    assert planner.size(3) == 3 and planner.size(0) == 0
    slow = ChunkPlanner(2)
    slow.observe({"wall_time": 30.0})
    assert slow.size(1000) == 1  # a design is sent alone
    assert ChunkPlanner(4, fixed=7).size(5) == 5
    assert ChunkPlanner(4, fixed=7).window == 12  # fixed chunks: no probes


def test_chunked_pool_stores_what_one_process_stores(tmp_path):
    path = _selftest_suite(tmp_path, n=40, sleep=0.0)
    serial, fixed, adaptive = tmp_path / "serial.sqlite", tmp_path / "fixed.sqlite", tmp_path / "adaptive.sqlite"
    run_batch(path, serial, executor=SerialExecutor(), progress=False)
    with ProcessExecutor(2, preload=(), chunk_size=7) as pool:
        run_batch(path, fixed, executor=pool, progress=False)
        pool.chunk_size = None  # sized from the measured run times
        run_batch(path, adaptive, executor=pool, progress=False)
    a = _figures(serial)
    assert len(a) == 40 and all(v[0] == "ok" for v in a.values())
    assert _figures(fixed) == a and _figures(adaptive) == a
    with ResultStore(fixed, readonly=True) as db:  # one row per run, each with its worker's pid
        pids = [pid for (pid,) in db._conn.execute("SELECT pid FROM runs ORDER BY id")]
    assert len(pids) == 40 and os.getpid() not in pids


# ----------------------------------------------------------------------------- infrastructure failures


def _one_line(stderr: str) -> str:
    lines = [l for l in stderr.strip().splitlines() if l.strip()]
    assert len(lines) == 1, stderr
    return lines[0]


def _statuses(store: Path) -> dict:
    with ResultStore(store, readonly=True) as db:
        return {s: n for s, n in db._conn.execute("SELECT status, COUNT(*) FROM runs GROUP BY status")}


def _wait_stored(store: Path, n: int, proc, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while _count(store) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, f"fewer than {n} runs stored in {timeout} s"
        time.sleep(0.02)


def _assert_stopped_line(line: str, left: int, total: int, store: Path) -> None:
    assert line.startswith("synth batch: stopped: ")
    assert f"{left} of {total} runs left (not stored)" in line
    assert f"--store {store}" in line and line.endswith("again to resume them")
    assert "Traceback" not in line


@pytest.mark.slow
def test_killed_pool_worker_stores_nothing_for_lost_runs_and_resumes(tmp_path):
    suite = _selftest_suite(tmp_path, n=24, sleep=0.1)
    store = tmp_path / "pool.sqlite"
    cmd = CLI + ["batch", str(suite), "--store", str(store), "--workers", "2", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_stored(store, 4, proc)
    with ResultStore(store, readonly=True) as db:
        victim = db.rows()[0]["pid"]
    os.kill(victim, signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    stored = _count(store)
    _assert_stopped_line(_one_line(err), 24 - stored, 24, store)
    assert "process pool broke" in err
    assert _statuses(store) == {"ok": stored} and 4 <= stored < 24  # no error row for a lost run

    with _unpaced():
        resumed = run_batch(suite, store, executor=SerialExecutor(), progress=False)  # the next resume runs them
        assert (resumed.skipped, resumed.ran, resumed.status) == (stored, 24 - stored, "complete")
        clean = tmp_path / "clean.sqlite"
        run_batch(suite, clean, executor=SerialExecutor(), progress=False)
    assert _figures(store) == _figures(clean)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _DaskCluster:
    """A dask-scheduler and two single-threaded workers, as subprocesses on 127.0.0.1."""

    def __init__(self):
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        self.scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                                           "127.0.0.1", "--port", str(self.port), "--no-dashboard"], **quiet)
        self.workers = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", self.address,
                                         "--nthreads", "1", "--nworkers", "2", "--no-dashboard"], **quiet)

    def stop(self):
        for p in (self.workers, self.scheduler):
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)


@pytest.mark.slow
def test_lost_dask_scheduler_is_not_a_result_and_resume_completes(tmp_path):
    pytest.importorskip("distributed")
    suite = _selftest_suite(tmp_path, n=40, sleep=0.1)
    store = tmp_path / "dask.sqlite"
    cluster = _DaskCluster()
    try:
        cmd = CLI + ["batch", str(suite), "--store", str(store), "--scheduler", cluster.address, "--quiet"]
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        _wait_stored(store, 6, proc, timeout=90)
        cluster.scheduler.kill()  # SIGKILL mid-run
        out, err = proc.communicate(timeout=60)
    finally:
        cluster.stop()
    assert proc.returncode == 1, err
    stored = _count(store)
    line = _one_line(err)
    _assert_stopped_line(line, 40 - stored, 40, store)
    assert f"connection to the Dask scheduler {cluster.address} was lost" in line
    assert _statuses(store) == {"ok": stored} and 6 <= stored < 40  # no false error rows

    # the next resume (here in this process) runs exactly the lost runs
    with _unpaced():
        resumed = run_batch(suite, store, executor=SerialExecutor(), progress=False)
        assert (resumed.skipped, resumed.ran, resumed.left, resumed.status) == (stored, 40 - stored, 0, "complete")
        clean = tmp_path / "clean.sqlite"
        run_batch(suite, clean, executor=SerialExecutor(), progress=False)
    assert _figures(store) == _figures(clean)


def test_rows_of_runs_an_older_synth_lost_to_dask_are_rerun(tmp_path):
    suite = load_suite(_selftest_suite(tmp_path, n=4, sleep=0.0))
    specs = expand(suite)
    store = tmp_path / "legacy.sqlite"
    with ResultStore(store) as db:  # what the old Dask executor stored for a run lost with the scheduler
        db.put(specs[0], {"inputs_hash": specs[0]["inputs_hash"], "status": "error", "figures": {},
                          "error": "dask: FutureCancelledError: synth-run-1 cancelled", "error_type": "FutureCancelledError"})
        db.put(specs[1], {"inputs_hash": specs[1]["inputs_hash"], "status": "error", "figures": {},
                          "error": "a real task error", "error_type": "SynthError"})
    summary = run_batch(suite, store, executor=SerialExecutor(), progress=False)
    assert (summary.skipped, summary.ran) == (1, 3)
    with ResultStore(store) as db:
        rows = {r["inputs_hash"]: r for r in db.rows()}
    assert len(rows) == 4 and rows[specs[0]["inputs_hash"]]["status"] == "ok"
    assert rows[specs[1]["inputs_hash"]]["error"] == "a real task error"  # a result: kept


# ----------------------------------------------------------------------------- store failures


def test_full_disk_keeps_what_was_stored_and_resumes(tmp_path):
    suite = _selftest_suite(tmp_path, n=60, sleep=0.0)
    store = tmp_path / "full.sqlite"
    with ResultStore(store) as db:
        pages = db._conn.execute("PRAGMA page_count").fetchone()[0]
        db._conn.execute(f"PRAGMA max_page_count = {pages + 4}")  # a disk with room for a few rows
        summary = run_batch(suite, db, executor=SerialExecutor(), progress=False)
    assert summary.status == "incomplete" and "database or disk is full" in summary.failure
    assert str(store) in summary.failure
    kept = _figures(store)
    assert 0 < len(kept) < 60 and summary.left == 60 - len(kept) and summary.ran == len(kept)
    clean = tmp_path / "clean.sqlite"
    run_batch(suite, clean, executor=SerialExecutor(), progress=False)
    full = _figures(clean)
    assert all(kept[h] == full[h] for h in kept)  # what was committed is intact
    resumed = run_batch(suite, store, executor=SerialExecutor(), progress=False)
    assert (resumed.skipped, resumed.status) == (len(kept), "complete")
    assert _figures(store) == full


def test_full_disk_in_the_cli_is_one_line_exit_1(tmp_path, monkeypatch, capsys):
    from synth.cli import main

    real_connect = sqlite3.connect

    def small_disk(*args, **kwargs):
        conn = real_connect(*args, **kwargs)
        conn.execute("PRAGMA max_page_count = 14")
        return conn

    monkeypatch.setattr(sqlite3, "connect", small_disk)
    store = tmp_path / "full.sqlite"
    suite = _selftest_suite(tmp_path, n=60, sleep=0.0)
    assert main(["batch", str(suite), "--store", str(store), "--workers", "0", "--quiet"]) == 1
    captured = capsys.readouterr()
    line = _one_line(captured.err)
    monkeypatch.undo()
    stored = _count(store)
    assert 0 < stored < 60
    _assert_stopped_line(line, 60 - stored, 60, store)
    assert "database or disk is full" in line


def _foreign(path: Path, tables: str) -> Path:
    con = sqlite3.connect(path)
    con.executescript(tables)
    con.commit()
    con.close()
    return path


def _synth_store_without(path: Path, table: str) -> Path:
    with ResultStore(path):
        pass
    con = sqlite3.connect(path)
    con.execute(f"DROP TABLE {table}")
    con.commit()
    con.close()
    return path


def _damaged_store(folder: Path) -> Path:
    store = _synth_store_without(folder / "damaged.sqlite", "suite_runs")  # a real store ...
    con = sqlite3.connect(store)
    con.execute("CREATE TABLE suite_runs (suite TEXT NOT NULL, inputs_hash TEXT NOT NULL, PRIMARY KEY (suite, inputs_hash))")
    con.executemany("INSERT INTO runs (inputs_hash, task, params, status, figures) VALUES (?, 'selftest', '{}', 'ok', ?)",
                    [(f"h{i:05d}", "x" * 200) for i in range(400)])
    con.commit()
    con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    con.close()
    data = bytearray(store.read_bytes())  # ... with a page in the middle overwritten
    page = 4096
    data[10 * page:11 * page] = bytes(range(256)) * (page // 256)
    store.write_bytes(bytes(data))
    return store


@contextlib.contextmanager
def _read_only(folder: Path):
    """Make ``folder`` read-only (``chattr +i`` for root, for whom permission bits do not count)."""
    if os.geteuid() == 0:
        if subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode != 0:
            pytest.skip("cannot make a folder read-only for root (chattr +i failed)")
        undo = ["chattr", "-i", str(folder)]
    else:
        folder.chmod(0o555)
        undo = ["chmod", "755", str(folder)]
    try:
        yield folder
    finally:
        subprocess.run(undo, check=True)


STORE_CASES = [
    ("garbage", lambda t: _write(t / "junk.sqlite", "this is not a database\n" * 200), "not a database"),
    ("foreign", lambda t: _foreign(t / "app.db", "CREATE TABLE people (name TEXT); INSERT INTO people VALUES ('ada');"),
     "not a synth result store"),
    ("foreign-meta", lambda t: _foreign(t / "app2.db", "CREATE TABLE meta (key TEXT, value TEXT); "
                                        "INSERT INTO meta VALUES ('owner', 'someone');"), "not a synth result store"),
    ("missing-table", lambda t: _synth_store_without(t / "norun.sqlite", "runs"), "damaged: table runs is missing"),
    ("damaged", _damaged_store, "damaged"),
    ("directory", lambda t: t, "is a directory"),
    ("missing-folder", lambda t: t / "no" / "such" / "s.sqlite", "does not exist"),
]


@pytest.mark.parametrize("name, make, needle", STORE_CASES, ids=[c[0] for c in STORE_CASES])
def test_bad_store_is_one_line_exit_2_and_untouched(tmp_path, capsys, name, make, needle):
    from synth.cli import main

    suite = _selftest_suite(tmp_path, n=2, sleep=0.0)
    target = make(tmp_path)
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    commands = [["batch", str(suite), "--store", str(target), "--workers", "0", "--quiet"]]
    if name != "missing-folder":  # a dry run or `synth results` of a missing store: "not found" (tested elsewhere)
        commands += [["batch", str(suite), "--store", str(target), "--dry-run"], ["results", "--store", str(target)]]
    for argv in commands:
        code = main(argv)
        captured = capsys.readouterr()
        assert code == 2, (argv, captured)
        line = _one_line(captured.err)
        assert line.startswith("synth: error: ") and needle in line and str(target) in line, line
        assert captured.out == ""
    after = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert after == before  # nothing written: no table added, no -wal or -shm file left behind


def test_new_store_in_read_only_folder_is_one_line_exit_2(tmp_path, capsys):
    from synth.cli import main

    suite = _selftest_suite(tmp_path, n=2, sleep=0.0)
    folder = tmp_path / "ro"
    folder.mkdir()
    with _read_only(folder):
        assert main(["batch", str(suite), "--store", str(folder / "s.sqlite"), "--workers", "0", "--quiet"]) == 2
        line = _one_line(capsys.readouterr().err)
        assert list(folder.iterdir()) == []
    assert str(folder / "s.sqlite") in line and ("not writable" in line or "unable to open" in line), line


def test_existing_store_in_read_only_folder_is_one_line_and_kept(tmp_path, capsys):
    from synth.cli import main

    folder = tmp_path / "ro"
    folder.mkdir()
    store = folder / "s.sqlite"
    small = _selftest_suite(tmp_path, n=4, sleep=0.0)
    assert main(["batch", str(small), "--store", str(store), "--workers", "0", "--quiet"]) == 0
    capsys.readouterr()
    before = _figures(store)
    large = _write(tmp_path / "large.toml", small.read_text().replace("num = 2", "num = 4"))
    with _read_only(folder):
        assert main(["batch", str(large), "--store", str(store), "--workers", "0", "--quiet"]) == 2
        line = _one_line(capsys.readouterr().err)
    assert str(store) in line and ("not writable" in line or "unable to open" in line or "read-only" in line), line
    assert _figures(store) == before


# ----------------------------------------------------------------------------- pandas


def test_to_pandas_matches_rows(tmp_path):
    pd = pytest.importorskip("pandas")
    store = tmp_path / "p.sqlite"
    run_batch(_margin_suite(tmp_path), store, executor=SerialExecutor(), progress=False)
    with ResultStore(store) as db:
        rows = db.rows()
        spec = dict(expand(load_suite(_selftest_suite(tmp_path, n=2, sleep=0.0)))[0])
        db.put(spec, {"inputs_hash": spec["inputs_hash"], "status": "ok", "figures": {"value": math.inf}})
        df = db.to_pandas(suite="kappa-c3")
        every = db.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == 6 and len(every) == 7
    assert list(df["inputs_hash"]) == [r["inputs_hash"] for r in rows]
    assert list(df["param.kappa"]) == [r["params"]["kappa"] for r in rows]
    assert list(df["fig.delay_margin"]) == [r["delay_margin"] for r in rows]
    assert df["fig.delay_margin"].dtype.kind == "f" and (df["status"] == "ok").all()
    assert df["fig.stability_intervals"].iloc[0] == rows[0]["figures"]["stability_intervals"]
    assert every["fig.value"].iloc[-1] == math.inf  # stored as "inf" in the JSON column


def test_to_pandas_without_pandas_names_the_extra(tmp_path, monkeypatch):
    from synth.errors import SynthError

    with ResultStore(tmp_path / "e.sqlite") as db:
        monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas raises ImportError
        with pytest.raises(SynthError, match=r"pip install 'synth\[pandas\]'"):
            db.to_pandas()


@pytest.mark.parametrize("value, needle", [("0", "at least 1"), ("-3", ">= 0"), ("two", "an integer")])
def test_bad_chunk_size_is_one_line_exit_2(tmp_path, capsys, value, needle):
    from synth.cli import main

    store = tmp_path / "c.sqlite"
    assert main(["batch", str(_selftest_suite(tmp_path, n=2, sleep=0.0)), "--store", str(store), "--chunk-size",
                 value, "--quiet"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "--chunk-size" in line and needle in line and not store.exists()
