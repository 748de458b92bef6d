"""Batch runs: suite expansion, the SQLite store, resume after kill -9, executors, export, CLI."""

from __future__ import annotations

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
    run_batch(suite, clean, executor=SerialExecutor(), progress=False)
    assert _figures(store) == _figures(clean)


# ----------------------------------------------------------------------------- Dask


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
        assert run["controller_num"] == row["controller_num"] and run["params"] == row["params"]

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
    # the paper's h_max (level 0.95, DESIGN 2.3) and the exact value at level 1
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
