"""``synth reproduce``: the paper's numbers and figures recomputed, beside synth's own.

The report is assembled from sections; each is a module of this package that
exposes ``build(ctx) -> SectionResult`` (see :mod:`synth.report.base`).  The
result is ``report.md``, a self-contained ``report.html`` (figures inlined)
and ``report.json`` holding every section's machine-readable numbers.
"""

from __future__ import annotations

import base64
import html
import importlib
import json
import re
import time
from pathlib import Path
from typing import Sequence

from ..core.serialize import to_jsonable
from ..progress import Progress, stderr_progress
from .base import ReportContext, SectionResult

__all__ = ["SECTIONS", "build_report", "default_progress"]

#: The progress callback of ``synth reproduce``: ``[reproduce] ...`` lines on stderr.
default_progress: Progress = stderr_progress("reproduce")

# Section modules, in report order.
SECTIONS = (
    "hmax_section",       # Figs. 3, 4, 5 and the h_max numbers; sensor position; weights
    "analysis_section",   # C3, kappa C3, Co1; Figs. 6, 8, 9
    "reduce_section",     # the optimal controller's reductions; Fig. 7
    "design_section",     # designed low-order controllers beside the paper's and the literature's
    "pareto_section",     # the sensitivity / delay-margin front against kappa C3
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
    (out / "report.json").write_text(json.dumps(to_jsonable(numbers), indent=2) + "\n")
    md = _markdown(results)
    (out / "report.md").write_text(md)
    (out / "report.html").write_text(_html(md, out))
    say(f"wrote {out / 'report.md'}, {out / 'report.html'}, {out / 'report.json'}")
    return numbers


def _markdown(results: list[SectionResult]) -> str:
    from .. import __version__

    parts = [
        "# synth reproduce",
        "",
        f"Yeğin, Oral, Gündeş, Özbay: *Maximizing Allowable Feedback Delay via Sensor Placement "
        f"for the Acrobot System*, recomputed by synth {__version__}. Every delay margin, "
        "stability interval and sensitivity peak below is computed exactly (roots, "
        "Hamiltonian eigenvalues, matrix-exponential determinants), not read off a plot.",
        "",
    ]
    for r in results:
        parts += [f"## {r.title}", "", r.markdown.strip(), ""]
    return "\n".join(parts)


def _html(md: str, out: Path) -> str:
    """A minimal self-contained HTML rendering of the report (tables, images inlined)."""
    lines = md.splitlines()
    body: list[str] = []
    i = 0
    in_list = False
    while i < len(lines):
        line = lines[i]
        if line.startswith("|") and i + 1 < len(lines) and set(lines[i + 1].replace("|", "").strip()) <= {"-", ":"}:
            header = [c.strip() for c in line.strip("|").split("|")]
            body.append("<table><thead><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in header) + "</tr></thead><tbody>")
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                cells = [c.strip() for c in lines[i].strip("|").split("|")]
                body.append("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in cells) + "</tr>")
                i += 1
            body.append("</tbody></table>")
            continue
        m = re.match(r"!\[(.*?)\]\((.*?)\)", line.strip())
        if m:
            path = out / m.group(2)
            if path.exists():
                data = base64.b64encode(path.read_bytes()).decode()
                body.append(f'<figure><img alt="{html.escape(m.group(1))}" src="data:image/png;base64,{data}"/>'
                            f"<figcaption>{html.escape(m.group(1))}</figcaption></figure>")
            i += 1
            continue
        if line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            body.append(f"<h{level}>{_inline(line[level:].strip())}</h{level}>")
        elif line.startswith("- "):
            if not in_list:
                body.append("<ul>")
                in_list = True
            body.append(f"<li>{_inline(line[2:])}</li>")
            i += 1
            continue
        elif line.strip():
            body.append(f"<p>{_inline(line)}</p>")
        if in_list:
            body.append("</ul>")
            in_list = False
        i += 1
    if in_list:
        body.append("</ul>")
    style = ("body{font-family:sans-serif;max-width:70em;margin:auto;padding:1em}"
             "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #999;padding:.2em .6em}"
             "img{max-width:100%}figure{margin:1em 0}")
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>synth reproduce</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def _inline(text: str) -> str:
    t = html.escape(text)
    t = re.sub(r"`(.+?)`", r"<code>\1</code>", t)
    t = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", t)
    t = re.sub(r"\*(.+?)\*", r"<i>\1</i>", t)
    return t
