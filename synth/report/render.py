"""The report's Markdown turned into one self-contained HTML page.

Rendering is done by the ``markdown`` library (``toc`` for the table of
contents and heading anchors, ``tables``) plus one tree processor of synth's:

* a paragraph holding only an image, ``![alt](file "caption")`` (see
  :func:`synth.report.base.md_figure`), becomes ``<figure>`` with the image
  inlined as a ``data:`` URI and the title as its ``<figcaption>``;
* a paragraph ``Table: caption`` right above a table (see
  :func:`synth.report.base.md_table`) becomes that table's ``<caption>``.
"""

from __future__ import annotations

import base64
import html
import mimetypes
import xml.etree.ElementTree as etree
from pathlib import Path

import markdown
from markdown.extensions import Extension
from markdown.treeprocessors import Treeprocessor

__all__ = ["TOC_MARKER", "render_html"]

TOC_MARKER = "[TOC]"
_TABLE_PREFIX = "Table: "

_STYLE = (
    "body{font-family:system-ui,sans-serif;line-height:1.45;max-width:72em;margin:auto;padding:1em 1.5em;color:#222}"
    "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #aaa;padding:.2em .6em;text-align:left}"
    "caption{caption-side:top;text-align:left;font-style:italic;padding:.3em 0}"
    "figure{margin:1.5em 0}figure img{max-width:100%;height:auto}"
    "figcaption{font-style:italic;color:#444;max-width:50em}"
    ".toc{border:1px solid #ccc;background:#f8f8f8;padding:.5em 1.5em;margin:1em 0;display:inline-block}"
    ".toctitle{font-weight:bold}a.headerlink{color:#bbb;text-decoration:none;margin-left:.3em}"
    "code{background:#f3f3f3;padding:0 .2em}"
)


def _only_child(el: etree.Element, tag: str) -> etree.Element | None:
    kids = list(el)
    if len(kids) != 1 or kids[0].tag != tag:
        return None
    if (el.text or "").strip() or (kids[0].tail or "").strip():
        return None
    return kids[0]


def _data_uri(path: Path) -> str:
    mime = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode()}"


class _FiguresAndCaptions(Treeprocessor):
    def __init__(self, md: markdown.Markdown, image_dir: Path):
        super().__init__(md)
        self.image_dir = image_dir

    def run(self, root: etree.Element) -> None:
        figures, captions = [], []
        for parent in root.iter():
            kids = list(parent)
            for i, el in enumerate(kids):
                if el.tag != "p":
                    continue
                img = _only_child(el, "img")
                if img is not None:
                    figures.append((el, img))
                elif (el.text or "").startswith(_TABLE_PREFIX) and i + 1 < len(kids) and kids[i + 1].tag == "table":
                    captions.append((parent, el, kids[i + 1]))
        for p, img in figures:
            self._figure(p, img)
        for parent, p, table in captions:
            self._caption(parent, p, table)

    def _figure(self, p: etree.Element, img: etree.Element) -> None:
        p.tag = "figure"
        src = img.get("src", "")
        path = self.image_dir / src
        if src and "/" not in src and path.is_file():
            img.set("src", _data_uri(path))
        caption = img.attrib.pop("title", None)
        img.tail = None
        if caption:
            cap = etree.SubElement(p, "figcaption")
            cap.text = caption

    @staticmethod
    def _caption(parent: etree.Element, p: etree.Element, table: etree.Element) -> None:
        parent.remove(p)
        p.tag = "caption"
        p.text = p.text[len(_TABLE_PREFIX):]
        p.tail = None
        table.insert(0, p)


class _ReportExtension(Extension):
    def __init__(self, image_dir: Path):
        super().__init__()
        self.image_dir = image_dir

    def extendMarkdown(self, md: markdown.Markdown) -> None:
        # after inline processing (priority 20) so captions keep their inline markup
        md.treeprocessors.register(_FiguresAndCaptions(md, self.image_dir), "synth_figures", 5)


def render_html(md_text: str, image_dir: str | Path, title: str = "synth reproduce") -> str:
    """Render report Markdown to a self-contained HTML page.

    Parameters
    ----------
    md_text : str
        The report in Markdown. A line ``[TOC]`` (see :data:`TOC_MARKER`) is
        replaced by the table of contents of the level-2 and level-3 headings.
    image_dir : str or Path
        Folder the figures' file names are relative to; each figure found there
        is embedded as a ``data:`` URI, so the page needs no other file.
    title : str, optional
        The page title.

    Returns
    -------
    str
        The HTML document.
    """
    converter = markdown.Markdown(
        extensions=["tables", "toc", _ReportExtension(Path(image_dir))],
        extension_configs={"toc": {"toc_depth": "2-3", "title": "Contents", "permalink": True,
                                   "permalink_title": "Link to this section"}},
        output_format="html",
    )
    body = converter.convert(md_text)
    return ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>\n<body>\n"
            f"{body}\n</body></html>\n")
