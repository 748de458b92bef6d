"""``synth reproduce``: recompute the paper's numbers and figures beside synth's own."""

from __future__ import annotations

import argparse


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="recompute every number and figure of the paper, beside synth's results",
        description="Write report.md, report.html (self-contained) and report.json with the "
        "figures as PNG files into the output folder.",
    )
    p.add_argument("--out", default="reproduce", help="output folder (default ./reproduce)")
    p.add_argument("--sections", help="comma-separated subset of report sections (default: all)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from ..errors import SynthError
    from ..report import SECTIONS, build_report

    sections = None
    if args.sections:
        sections = [s.strip() for s in args.sections.split(",") if s.strip()]
        unknown = [s for s in sections if s not in SECTIONS]
        if unknown:
            raise SynthError(f"unknown report section {unknown[0]!r} (known: {', '.join(SECTIONS)})")
    build_report(args.out, sections=sections, progress=None if args.quiet else _progress())
    return 0


def _progress():
    from ..report import _stderr_progress

    return _stderr_progress
