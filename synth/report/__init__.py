"""``synth reproduce``: the paper's numbers and figures recomputed, beside synth's own.

The report is assembled from sections; each is a module of this package that
exposes ``build(ctx) -> SectionResult`` (see :mod:`synth.report.base`).  The
result is ``report.md``, a self-contained ``report.html`` (figures inlined)
and ``report.json`` holding every section's machine-readable numbers.
"""

from __future__ import annotations

import importlib
import json
import time
from pathlib import Path
from typing import Sequence

from ..core.serialize import to_jsonable
from ..progress import Progress, stderr_progress
from .base import ReportContext, SectionResult, md_table
from .provenance import provenance, provenance_rows
from .render import TOC_MARKER, render_html

__all__ = ["SECTIONS", "build_report", "default_progress", "report_markdown", "report_html"]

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


def build_report(
    out_dir: str | Path = "reproduce",
    sections: Sequence[str] | None = None,
    progress: Progress | None = default_progress,
) -> dict:
    """Recompute every section and write ``report.md``, ``report.html``, ``report.json``.

    Parameters
    ----------
    out_dir : str or Path
        Output folder (created if needed).
    sections : sequence of str, optional
        Section module names to build (default: all of :data:`SECTIONS`).
    progress : callable, optional
        Receives one line per step; ``None`` silences progress.

    Returns
    -------
    dict
        The content of ``report.json``: section key -> numbers.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda msg: None)
    ctx = ReportContext(out_dir=out, progress=say)
    names = tuple(sections) if sections is not None else SECTIONS
    results: list[SectionResult] = []
    timings: dict[str, float] = {}
    for i, name in enumerate(names, 1):
        say(f"({i}/{len(names)}) {name} ...")
        t0 = time.perf_counter()
        module = importlib.import_module(f"{__name__}.{name}")
        results.append(module.build(ctx))
        timings[name] = time.perf_counter() - t0
        say(f"({i}/{len(names)}) {name} done in {timings[name]:.1f} s")
    numbers = {r.key: r.numbers for r in results}
    numbers["_timings_s"] = timings
    prov = provenance()
    numbers["_provenance"] = prov
    (out / "report.json").write_text(json.dumps(to_jsonable(numbers), indent=2) + "\n")
    md = report_markdown(results, prov)
    (out / "report.md").write_text(md)
    (out / "report.html").write_text(report_html(md, out))
    say(f"wrote {out / 'report.md'}, {out / 'report.html'}, {out / 'report.json'}")
    return numbers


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
