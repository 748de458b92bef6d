"""``synth reproduce``: the paper's numbers and figures recomputed, beside synth's own.

The report is assembled from sections; each is a module of this package that
exposes ``build(ctx) -> SectionResult`` (see :mod:`synth.report.base`).  The
result is ``report.md``, a self-contained ``report.html`` (figures inlined)
and ``report.json`` holding every section's machine-readable numbers.
"""

from __future__ import annotations

import importlib
import json
import multiprocessing as mp
import os
import time
from pathlib import Path
from typing import Any, Sequence

from ..core.serialize import to_jsonable
from ..progress import Progress, stderr_progress
from .base import ReportContext, SectionResult, md_table
from .provenance import provenance, provenance_rows
from .render import TOC_MARKER, render_html

__all__ = ["SECTIONS", "SECTION_COST", "build_report", "report_jobs", "default_jobs", "default_progress", "report_markdown",
           "report_html"]

#: The progress callback of ``synth reproduce``: ``[reproduce] ...`` lines on stderr.
default_progress: Progress = stderr_progress("reproduce")

# Section modules, in report order (the paper's figures in the paper's order).
SECTIONS = (
    "hmax_section",       # Figs. 3, 4, 5 and the h_max numbers; sensor position; weights
    "analysis_section",   # C3, kappa C3, Co1; Fig. 6
    "reduce_section",     # the optimal controller's reductions; Fig. 7
    "kappa_section",      # kappa C3 over the gain kappa; Figs. 8, 9
    "design_section",     # designed low-order controllers beside the paper's and the literature's
    "pareto_section",     # the sensitivity / delay-margin front against kappa C3
    "robust_section",     # one controller for the uncertain acrobot; nonlinear simulations
    "limits_section",     # certified ceilings; margin / ceiling per controller order
    "practical_section",  # effort-bounded designs (||KS||) beside C3, every figure
)

#: Rough CPU seconds of each job (sections and shared computations of
#: :mod:`synth.report.shared`), measured: the parallel report starts first the ready job with the
#: longest critical path (its cost plus the longest chain of jobs waiting for it,
#: :mod:`synth.report.schedule`).  Unlisted jobs count as 5 s.
SECTION_COST = {
    "sweep_low": 78.0, "sweep_13": 34.0, "sweep_high": 20.0, "sweep": 0.0, "table_designs": 36.0,
    "practical_section": 37.0, "robust_section": 50.0, "reduce_section": 13.0, "hmax_section": 8.0,
    "limits_section": 2.0, "kappa_section": 1.0, "analysis_section": 0.2, "design_section": 0.5,
    "pareto_section": 3.0,
}


def default_jobs() -> int:
    """Processes of a parallel report: the CPUs this process may use, at most 2 (``1``: serial)."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        n = os.cpu_count() or 1
    return max(1, min(2, n))


def build_report(
    out_dir: str | Path = "reproduce",
    sections: Sequence[str] | None = None,
    progress: Progress | None = default_progress,
    jobs: int | None = None,
) -> dict:
    """Recompute every section and write ``report.md``, ``report.html``, ``report.json``.

    With ``jobs > 1`` the shared computations of :mod:`synth.report.shared`
    and the sections run in at most that many processes at once (forked; each
    job is one process); a section that ``NEEDS`` a shared computation (or a
    shared computation that needs another) starts when it is done and
    receives its value, and among the jobs that can start, the one with the
    longest critical path starts first (:data:`SECTION_COST`,
    :mod:`synth.report.schedule`).  The numbers are the same
    as with ``jobs = 1``: the computations are independent and every budget
    that decides a result is counted in IPOPT iterations, not in time.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created if needed).
    sections : sequence of str, optional
        Section module names to build (default: all of :data:`SECTIONS`).
    progress : callable, optional
        Receives one line per step; ``None`` silences progress.
    jobs : int, optional
        Processes (default :func:`default_jobs`; ``1``: serial, in this
        process; the serial run is also used where processes cannot fork).

    Returns
    -------
    dict
        The content of ``report.json``: section key -> numbers; ``_timings_s``
        (wall seconds) and ``_cpu_s`` (CPU seconds of the process that ran
        it and of its finished child processes) of every section, and in a
        parallel run of every shared computation (the jobs of
        :func:`report_jobs`).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda msg: None)
    names = tuple(sections) if sections is not None else SECTIONS
    modules = {name: importlib.import_module(f"{__name__}.{name}") for name in names}
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs > 1 and "fork" in mp.get_all_start_methods():
        built, timings, cpu = _build_parallel(out, names, modules, say, jobs)
    else:
        built, timings, cpu = _build_serial(out, names, modules, say)
    results = [built[name] for name in names]
    numbers = {r.key: r.numbers for r in results}
    numbers["_timings_s"] = timings
    numbers["_cpu_s"] = cpu
    prov = provenance()
    numbers["_provenance"] = prov
    (out / "report.json").write_text(json.dumps(to_jsonable(numbers), indent=2) + "\n")
    md = report_markdown(results, prov)
    (out / "report.md").write_text(md)
    (out / "report.html").write_text(report_html(md, out))
    say(f"wrote {out / 'report.md'}, {out / 'report.html'}, {out / 'report.json'}")
    return numbers


def _build_serial(out: Path, names, modules, say):
    ctx = ReportContext(out_dir=out, progress=say)
    built, timings, cpu = {}, {}, {}
    for i, name in enumerate(names, 1):
        say(f"({i}/{len(names)}) {name} ...")
        t0, c0 = time.perf_counter(), _cpu_with_children()
        built[name] = modules[name].build(ctx)
        timings[name], cpu[name] = time.perf_counter() - t0, _cpu_with_children() - c0
        say(f"({i}/{len(names)}) {name} done in {timings[name]:.1f} s")
    return built, timings, cpu


# -- the parallel report: jobs in forked processes, progress lines through a queue --------------
_QUEUE: Any = None


def _child_say(msg: str) -> None:
    _QUEUE.put(msg)


def _run_shared(name: str, values: dict):
    from . import shared as shared_jobs

    _child_say(f"shared computation {name} ...")
    shared_jobs.begin_job(values, computes=name)
    t0, c0 = time.perf_counter(), _cpu_with_children()
    value = shared_jobs.shared(name, _child_say)
    return value, time.perf_counter() - t0, _cpu_with_children() - c0


def _cpu_with_children() -> float:
    """CPU seconds of this process and of its finished child processes (a design with workers > 1)."""
    t = os.times()
    return time.process_time() + t.children_user + t.children_system


def _run_section(name: str, out: Path, values: dict, label: str):
    from . import shared as shared_jobs

    _child_say(f"{label} {name} ...")
    shared_jobs.begin_job(values)
    t0, c0 = time.perf_counter(), _cpu_with_children()
    module = importlib.import_module(f"{__name__}.{name}")
    result = module.build(ReportContext(out_dir=out, progress=_child_say))
    return result, time.perf_counter() - t0, _cpu_with_children() - c0


def report_jobs(names: Sequence[str], modules: dict | None = None) -> dict[str, tuple[str, ...]]:
    """The jobs of a report of the sections ``names`` and what each needs: job -> needed jobs.

    The jobs are the sections and the shared computations
    (:mod:`synth.report.shared`) they need, directly or through another shared
    computation (``SHARED_NEEDS``).

    Parameters
    ----------
    names : sequence of str
        Section module names.
    modules : dict, optional
        Name -> the imported section module (imported here when not given).

    Returns
    -------
    dict
        Shared computations first (in :data:`~synth.report.shared.SHARED_JOBS` order), then the
        sections in ``names`` order.
    """
    from . import shared as shared_jobs

    modules = modules or {name: importlib.import_module(f"{__name__}.{name}") for name in names}
    section_needs = {name: tuple(getattr(modules[name], "NEEDS", ())) for name in names}
    wanted: set[str] = set()
    todo = [k for v in section_needs.values() for k in v]
    while todo:
        k = todo.pop()
        if k not in shared_jobs.SHARED_JOBS:
            raise KeyError(f"unknown shared computation {k!r}")
        if k not in wanted:
            wanted.add(k)
            todo += shared_jobs.SHARED_NEEDS.get(k, ())
    deps = {k: tuple(shared_jobs.SHARED_NEEDS.get(k, ())) for k in shared_jobs.SHARED_JOBS if k in wanted}
    deps.update(section_needs)
    return deps


def _build_parallel(out: Path, names, modules, say, jobs: int):
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    from . import shared as shared_jobs
    from .schedule import Scheduler

    global _QUEUE
    deps = report_jobs(names, modules)
    # every job is one CPU-bound process: at most `jobs` run at once, the longest critical path first
    sched = Scheduler(deps, lambda job: SECTION_COST.get(job, 5.0), jobs)
    ctx = mp.get_context("fork")
    _QUEUE = ctx.SimpleQueue()
    built, timings, cpu, values = {}, {}, {}, {}
    index = {name: i for i, name in enumerate(names, 1)}
    n = len(names)
    try:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            pending = {}

            def start_ready():
                for job in sched.start():
                    given = {k: values[k] for k in deps[job]}
                    if job in shared_jobs.SHARED_JOBS and job not in index:
                        pending[pool.submit(_run_shared, job, given)] = ("shared", job)
                    else:
                        pending[pool.submit(_run_section, job, out, given, f"({index[job]}/{n})")] = ("section", job)

            start_ready()
            while pending:
                done, _ = wait(list(pending), timeout=0.2, return_when=FIRST_COMPLETED)
                while not _QUEUE.empty():
                    say(_QUEUE.get())
                for fut in done:
                    kind, job = pending.pop(fut)
                    value, wall, used = fut.result()
                    timings[job], cpu[job] = wall, used
                    if kind == "shared":
                        values[job] = value
                        say(f"shared computation {job} done in {wall:.1f} s ({used:.1f} s CPU)")
                    else:
                        built[job] = value
                        say(f"({index[job]}/{n}) {job} done in {wall:.1f} s ({used:.1f} s CPU)")
                    sched.finish(job)
                start_ready()
            while not _QUEUE.empty():
                say(_QUEUE.get())
    finally:
        _QUEUE = None
    return built, timings, cpu


def report_markdown(results: Sequence[SectionResult], prov: dict | None = None) -> str:
    """The report in Markdown: an introduction, the sections in order, the provenance.

    Parameters
    ----------
    results : sequence of SectionResult
        The built sections, in report order.
    prov : dict, optional
        Output of :func:`synth.report.provenance.provenance`; computed now if
        not given.

    Returns
    -------
    str
        The content of ``report.md`` (figures referenced by file name).
    """
    from .. import __version__

    prov = prov if prov is not None else provenance()
    commit = prov["git"]["commit"]
    parts = [
        "# synth reproduce",
        "",
        f"Yeğin, Oral, Gündeş, Özbay: *Maximizing Allowable Feedback Delay via Sensor Placement "
        f"for the Acrobot System*, recomputed by synth {__version__}"
        + (f" (commit `{commit[:12]}`)" if commit else "")
        + f" on {prov['date']}. Every delay margin, "
        "stability interval and sensitivity peak below is computed exactly (roots, "
        "Hamiltonian eigenvalues, matrix-exponential determinants), not read off a plot.",
        "",
    ]
    for r in results:
        parts += [f"## {r.title}", "", r.markdown.strip(), ""]
    parts += ["## Provenance", "",
              md_table(["item", "value"], provenance_rows(prov),
                       caption="Date, code version, library versions and machine of this run."), ""]
    return "\n".join(parts)


def report_html(md: str, out: str | Path) -> str:
    """The self-contained HTML page of the report Markdown ``md``.

    Parameters
    ----------
    md : str
        The report Markdown (as written to ``report.md``).
    out : str or Path
        Folder holding the figures; they are embedded as ``data:`` URIs.

    Returns
    -------
    str
        The content of ``report.html``, with a table of contents after the
        introduction and an anchor on every heading.
    """
    first_section = md.find("\n## ")
    if first_section >= 0:
        md = md[:first_section] + f"\n{TOC_MARKER}\n" + md[first_section:]
    return render_html(md, out)
