"""What a section of the ``synth reproduce`` report is made of."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..progress import Progress, silent

__all__ = ["ReportContext", "SectionResult", "md_table", "fmt"]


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
        Body in Markdown; figures are referenced by file name, e.g.
        ``![Fig. 6](fig6_nyquist.png)``.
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
    """Format a number for a table (``inf`` and ``None`` spelled out)."""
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


def md_table(header: list[str], rows: list[list[Any]], digits: int = 4) -> str:
    """A Markdown table from a header and rows of values."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        lines.append("| " + " | ".join(fmt(v, digits) for v in row) + " |")
    return "\n".join(lines)
