"""What a section of the ``synth reproduce`` report is made of."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..progress import Progress, silent

__all__ = ["ReportContext", "SectionResult", "md_table", "md_figure", "fmt"]


@dataclass
class ReportContext:
    """Where a section writes its figures and how it reports progress.

    Attributes
    ----------
    out_dir : pathlib.Path
        Output folder; figures are written here as PNG files.
    progress : callable
        ``progress(message)`` prints one progress line (stderr).
    """

    out_dir: Path
    progress: Progress = silent

    def figure_path(self, name: str) -> Path:
        """Path of a figure file inside the output folder.

        Parameters
        ----------
        name : str
            File name of the figure (for example ``"pareto_front.png"``).
        """
        return self.out_dir / name


@dataclass
class SectionResult:
    """One section of the report.

    Attributes
    ----------
    key : str
        Short identifier, the key of this section in ``report.json``.
    title : str
        Section heading.
    markdown : str
        Body in Markdown; figures are referenced by file name through
        :func:`md_figure` (alternative text and a caption), tables are made by
        :func:`md_table` (optionally with a caption).
    figures : list of str
        File names (inside ``out_dir``) of the PNG figures written.
    numbers : dict
        Machine-readable numbers of the section (JSON-able), written to
        ``report.json`` so tests and users can parse them back.
    """

    key: str
    title: str
    markdown: str
    figures: list[str] = field(default_factory=list)
    numbers: dict[str, Any] = field(default_factory=dict)


def fmt(x: Any, digits: int = 4) -> str:
    """Format a number for a table (``inf`` and ``None`` spelled out).

    Parameters
    ----------
    x : object
        The value: a number (formatted with ``digits`` significant digits), a string (returned as
        is), ``None`` (``"-"``) or anything else (``str(x)``).
    digits : int
        Significant digits of the ``g`` format.
    """
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return str(x)
    if xf != xf:
        return "nan"
    if xf in (float("inf"), float("-inf")):
        return "inf" if xf > 0 else "-inf"
    return f"{xf:.{digits}g}"


def md_table(header: list[str], rows: list[list[Any]], digits: int = 4, caption: str | None = None) -> str:
    """A Markdown table from a header and rows of values.

    Parameters
    ----------
    header : list of str
        Column headings.
    rows : list of list
        Table rows; each value is formatted by :func:`fmt`.
    digits : int, optional
        Significant digits of numbers.
    caption : str, optional
        Table caption, written as a ``Table: caption`` line right above the
        table (pandoc's convention); the HTML renderer turns it into the
        table's ``<caption>``.

    Returns
    -------
    str
        The table in Markdown.
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        lines.append("| " + " | ".join(fmt(v, digits) for v in row) + " |")
    table = "\n".join(lines)
    return f"Table: {caption}\n\n{table}" if caption else table


def md_figure(file: str, caption: str, alt: str) -> str:
    """A figure in Markdown: ``![alt](file "caption")`` on a paragraph of its own.

    Parameters
    ----------
    file : str
        File name of the PNG figure inside the output folder.
    caption : str
        What the figure shows and how to read it (shown under the figure as
        its ``<figcaption>``); should not repeat ``alt``.
    alt : str
        Short description of the picture for readers who cannot see it.

    Returns
    -------
    str
        The figure in Markdown (the caption is the image title).
    """
    return f'![{alt}]({file} "{caption.replace(chr(34), chr(39))}")'
