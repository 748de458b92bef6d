"""The report renderer (captions, anchors, embedded figures) and the headless-browser check of report.html."""

import importlib.util
import json
import shutil
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _check_module():
    spec = importlib.util.spec_from_file_location("check_report", ROOT / "docs" / "check_report.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["check_report"] = mod
    spec.loader.exec_module(mod)
    return mod


class _Outline(HTMLParser):
    """Tag structure of a page: ids, in-page links, figures with their images and captions."""

    def __init__(self):
        super().__init__()
        self.ids, self.links, self.figures, self.captions = set(), [], [], []
        self._stack, self._text = [], None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "a" and a.get("href", "").startswith("#"):
            self.links.append(a["href"][1:])
        if tag == "figure":
            self.figures.append({"img": None, "caption": ""})
        if tag == "img" and self.figures and "figure" in self._stack:
            self.figures[-1]["img"] = a
        if tag in ("figcaption", "caption"):
            self._text = []
        self._stack.append(tag)

    def handle_endtag(self, tag):
        if tag in ("figcaption", "caption") and self._text is not None:
            text = "".join(self._text).strip()
            if tag == "figcaption":
                self.figures[-1]["caption"] = text
            else:
                self.captions.append(text)
            self._text = None
        if self._stack and self._stack[-1] == tag:
            self._stack.pop()

    def handle_data(self, data):
        if self._text is not None:
            self._text.append(data)


def test_synthetic_report_has_captions_anchors_and_embedded_figures(tmp_path):
    page = _check_module().synthetic_report(tmp_path)
    text = page.read_text()
    out = _Outline()
    out.feed(text)
    # three figures, each an embedded PNG whose caption is not its alt text
    assert len(out.figures) == 3
    for f in out.figures:
        assert f["img"]["src"].startswith("data:image/png;base64,")
        assert "title" not in f["img"]
        assert f["caption"] and f["caption"] != f["img"]["alt"]
    assert [f["img"]["alt"] for f in out.figures] == ["sine curve", "cosine curve", "decaying curve"]
    # two data tables and the provenance table, each captioned, the "Table:" prefix gone
    assert out.captions[:2] == ["Sines.", "Exponentials."] and len(out.captions) == 3
    assert "Table:" not in text
    # every in-page link resolves; the table of contents lists both sections and the provenance
    assert out.links and all(link in out.ids for link in out.links)
    assert {"first-section", "a-subsection", "provenance"} <= set(out.links)
    # a paragraph wrapped over two source lines stays one paragraph
    assert "<code>code</code>, <strong>bold</strong> text,\nwrapped over two source lines.</p>" in text
    # report.md keeps plain file references (no data URIs, no [TOC] marker)
    md = (tmp_path / "report.md").read_text()
    assert "![sine curve](a_sine.png" in md and "[TOC]" not in md and "base64" not in md


def test_provenance_names_versions_and_machine():
    import numpy
    import scipy

    from synth import __version__
    from synth.report.provenance import provenance, provenance_rows

    prov = provenance()
    assert prov["synth"] == __version__
    assert prov["packages"]["numpy"] == numpy.__version__ and prov["packages"]["scipy"] == scipy.__version__
    assert prov["machine"]["cpu_count"] >= 1
    json.dumps(prov)
    items = [row[0] for row in provenance_rows(prov)]
    assert {"date (UTC)", "git commit", "python", "casadi", "cvxpy", "clarabel", "CPU count"} <= set(items)


@pytest.mark.skipif(shutil.which("chromium") is None, reason="Debian's chromium is not installed")
def test_report_opens_cleanly_in_headless_chromium(tmp_path):
    mod = _check_module()
    page = mod.synthetic_report(tmp_path / "good")
    found = mod.probe(page, mod.find_chromium())
    assert mod.failures(found) == []
    assert len(found["images"]) == 3 and all(im["loaded"] and im["width"] > 0 for im in found["images"])
    # the same check fails on a broken copy: a missing figure, a dangling contents link, a console error
    bad = tmp_path / "bad.html"
    text = page.read_text().replace('href="#provenance"', 'href="#nowhere"', 1)
    bad.write_text(text.replace("</body>", '<img alt="gone" src="gone.png"><script>console.error("boom")</script></body>'))
    msgs = mod.failures(mod.probe(bad, mod.find_chromium()))
    assert any("did not load" in m for m in msgs)
    assert any("#nowhere (table of contents)" in m for m in msgs)
    assert any("boom" in m for m in msgs)
