"""Open ``report.html`` in headless Chromium and check what a reader would see.

Checks, in a real browser (Debian's ``chromium``; this script installs nothing):

* every ``<img>`` has loaded (``complete`` and ``naturalWidth > 0``) and is
  embedded (a ``data:`` URI: the page must stand alone);
* every figure has a caption that is not a copy of the image's alt text;
* every link of the table of contents, and every other in-page link, points to
  an element id that exists;
* the page logs no console error and raises no script error;

and writes a screenshot of the page.

Usage::

    python docs/check_report.py reproduce/report.html --screenshot report.png
    python docs/check_report.py --synthetic OUTDIR   # render a small synthetic report and check it

Exit status 0 when every check passes, 1 when one fails, 2 on bad input
(no such file, no chromium).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--hide-scrollbars", "--mute-audio",
)
RESULT_ID = "synth-report-check"

# Runs first in <head>: records script errors and console.error calls.
_PROBE_HEAD = """<script>
window.__synthErrors = [];
window.addEventListener('error', function (e) {
  window.__synthErrors.push('error: ' + (e.message || (e.target && (e.target.src || e.target.href)) || e));
}, true);
(function () { var orig = console.error;
  console.error = function () { window.__synthErrors.push('console.error: ' + Array.from(arguments).join(' '));
                                return orig.apply(console, arguments); }; })();
</script>"""

# Runs after load: writes the findings into the DOM, which --dump-dom prints.
_PROBE_TAIL = """<script>
window.addEventListener('load', function () {
  var r = {images: [], figures: [], links: [], toc_links: 0, headings: 0, errors: window.__synthErrors};
  document.querySelectorAll('img').forEach(function (im, i) {
    r.images.push({index: i, alt: im.alt, loaded: im.complete && im.naturalWidth > 0,
                   width: im.naturalWidth, embedded: im.getAttribute('src').indexOf('data:') === 0});
  });
  document.querySelectorAll('figure').forEach(function (f, i) {
    var im = f.querySelector('img'), cap = f.querySelector('figcaption');
    r.figures.push({index: i, alt: im ? im.alt : null, caption: cap ? cap.textContent.trim() : null});
  });
  document.querySelectorAll('a[href^="#"]').forEach(function (a) {
    var id = decodeURIComponent(a.getAttribute('href').slice(1));
    var inToc = !!a.closest('.toc');
    if (inToc) r.toc_links += 1;
    r.links.push({href: a.getAttribute('href'), toc: inToc, resolves: id.length > 0 && !!document.getElementById(id)});
  });
  r.headings = document.querySelectorAll('h2[id], h3[id]').length;
  r.external = Array.from(document.querySelectorAll('link[href], script[src]')).map(function (e) {
    return e.getAttribute('href') || e.getAttribute('src'); });
  var pre = document.createElement('pre'); pre.id = 'RESULT_ID'; pre.textContent = JSON.stringify(r);
  document.body.appendChild(pre);
});
</script>""".replace("RESULT_ID", RESULT_ID)


class CheckError(Exception):
    """Bad input to the check (missing file, no browser)."""


def find_chromium(explicit: str | None = None) -> str:
    """Path of the Chromium executable (``--chromium``, ``$CHROMIUM``, or ``chromium`` on PATH)."""
    for cand in (explicit, os.environ.get("CHROMIUM"), "chromium", "chromium-browser"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    raise CheckError("chromium not found (Debian: apt-get install -y chromium; or pass --chromium PATH)")


def _run_chromium(chromium: str, args: list[str], timeout: float) -> subprocess.CompletedProcess:
    with tempfile.TemporaryDirectory(prefix="synth-chromium-") as profile:
        cmd = [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)


def probe(html_path: Path, chromium: str, timeout: float = 120.0) -> dict:
    """Load an instrumented copy of the page and return what the probe script found."""
    page = html_path.read_text(encoding="utf-8")
    if "<head>" not in page or "</body>" not in page:
        raise CheckError(f"{html_path}: not an HTML page with <head> and </body>")
    page = page.replace("<head>", "<head>" + _PROBE_HEAD, 1)
    i = page.rfind("</body>")
    page = page[:i] + _PROBE_TAIL + page[i:]
    with tempfile.TemporaryDirectory(prefix="synth-check-") as tmp:
        probed = Path(tmp) / html_path.name
        probed.write_text(page, encoding="utf-8")
        r = _run_chromium(chromium, ["--enable-logging=stderr", "--v=0", "--virtual-time-budget=10000",
                                     "--dump-dom", probed.as_uri()], timeout)
    m = re.search(rf'<pre id="{RESULT_ID}">(.*?)</pre>', r.stdout, re.DOTALL)
    if not m:
        raise CheckError(f"chromium printed no probe result (exit {r.returncode}): {r.stderr.strip()[-500:]}")
    import html as _html

    found = json.loads(_html.unescape(m.group(1)))
    # console messages Chromium logs itself (e.g. a failed resource load)
    found["browser_console"] = [line for line in r.stderr.splitlines()
                                if "CONSOLE" in line and ("error" in line.lower() or ":ERROR:" in line)]
    return found


def screenshot(html_path: Path, png: Path, chromium: str, width: int = 1280, height: int = 6000,
               timeout: float = 120.0) -> Path:
    """Render the page (unchanged) to a PNG screenshot of ``width`` x ``height`` pixels."""
    png.parent.mkdir(parents=True, exist_ok=True)
    r = _run_chromium(chromium, [f"--window-size={width},{height}", "--virtual-time-budget=10000",
                                 f"--screenshot={png.resolve()}", html_path.resolve().as_uri()], timeout)
    if not png.exists() or png.stat().st_size == 0:
        raise CheckError(f"chromium wrote no screenshot (exit {r.returncode}): {r.stderr.strip()[-500:]}")
    return png


def failures(found: dict) -> list[str]:
    """The failed checks of a probe result, one line each (empty when the page passes)."""
    bad = []
    if not found["images"]:
        bad.append("the page has no image")
    for im in found["images"]:
        if not im["loaded"]:
            bad.append(f"image {im['index']} ({im['alt']!r}) did not load")
        if not im["embedded"]:
            bad.append(f"image {im['index']} ({im['alt']!r}) is not embedded as a data: URI")
    for f in found["figures"]:
        if not f["caption"]:
            bad.append(f"figure {f['index']} ({f['alt']!r}) has no caption")
        elif f["alt"] and f["caption"].strip().lower() == f["alt"].strip().lower():
            bad.append(f"figure {f['index']} caption repeats its alt text")
    if found["toc_links"] == 0:
        bad.append("no table of contents (no in-page link inside .toc)")
    if found["headings"] == 0:
        bad.append("no section heading carries an anchor id")
    for link in found["links"]:
        if not link["resolves"]:
            bad.append(f"link {link['href']} {'(table of contents) ' if link['toc'] else ''}resolves to no anchor")
    for ext in found.get("external", []):
        bad.append(f"external resource {ext} (the page must be self-contained)")
    for err in found["errors"] + found["browser_console"]:
        bad.append(f"console: {err}")
    return bad


def synthetic_report(out: Path) -> Path:
    """Write a small report (two sections, three figures, two captioned tables) with synth's renderer."""
    import numpy as np
    from matplotlib.figure import Figure

    from synth.report import report_html, report_markdown
    from synth.report.base import SectionResult, md_figure, md_table

    out.mkdir(parents=True, exist_ok=True)
    w = np.linspace(0.0, 10.0, 200)
    for name, f in (("a_sine.png", np.sin), ("b_cosine.png", np.cos), ("c_decay.png", lambda x: np.exp(-x))):
        fig = Figure(figsize=(4, 2.5), layout="constrained")
        fig.add_subplot().plot(w, f(w))
        fig.savefig(out / name, dpi=80)
    one = SectionResult(key="one", title="First section", figures=["a_sine.png", "b_cosine.png"], markdown="\n\n".join([
        "A paragraph with `code`, **bold** text,\nwrapped over two source lines.",
        md_table(["x", "sin x"], [[float(x), float(np.sin(x))] for x in (0.0, 0.5, 1.0)], caption="Sines."),
        md_figure("a_sine.png", "The sine over one and a half periods.", "sine curve"),
        "### A subsection",
        md_figure("b_cosine.png", "The cosine, shifted by a quarter period.", "cosine curve"),
    ]))
    two = SectionResult(key="two", title="Second section (with *markup*)", figures=["c_decay.png"],
                        markdown="\n\n".join([
                            "- first item\n- second item",
                            md_table(["k", "e^-k"], [[k, float(np.exp(-k))] for k in range(3)],
                                     caption="Exponentials."),
                            md_figure("c_decay.png", "Exponential decay from 1.", "decaying curve"),
                        ]))
    md = report_markdown([one, two])
    (out / "report.md").write_text(md, encoding="utf-8")
    page = out / "report.html"
    page.write_text(report_html(md, out), encoding="utf-8")
    return page


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Check report.html in headless Chromium.")
    ap.add_argument("html", nargs="?", help="the report.html to check")
    ap.add_argument("--synthetic", metavar="DIR", help="render a small synthetic report into DIR and check it")
    ap.add_argument("--screenshot", metavar="PNG", help="screenshot path (default: next to the page)")
    ap.add_argument("--chromium", metavar="PATH", help="Chromium executable (default: chromium on PATH)")
    args = ap.parse_args(argv)
    try:
        if (args.html is None) == (args.synthetic is None):
            raise CheckError("give either a report.html or --synthetic DIR")
        chromium = find_chromium(args.chromium)
        page = synthetic_report(Path(args.synthetic)) if args.synthetic else Path(args.html)
        if not page.is_file():
            raise CheckError(f"{page}: no such file")
        found = probe(page, chromium)
        shot = screenshot(page, Path(args.screenshot) if args.screenshot else page.with_suffix(".png"), chromium)
    except (CheckError, subprocess.TimeoutExpired) as exc:
        print(f"check_report: {exc}", file=sys.stderr)
        return 2
    bad = failures(found)
    print(f"{page}: {len(found['images'])} images, {len(found['figures'])} figures, "
          f"{found['toc_links']} table-of-contents links, {len(found['links'])} in-page links; screenshot {shot}")
    for line in bad:
        print(f"FAIL {line}")
    print("OK" if not bad else f"{len(bad)} check(s) failed")
    return 0 if not bad else 1


if __name__ == "__main__":
    sys.exit(main())
