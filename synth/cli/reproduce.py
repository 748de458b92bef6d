"""``synth reproduce``: recompute the paper's numbers and figures beside synth's own."""

from __future__ import annotations

import argparse

from ..errors import SynthError
from ..report import SECTIONS, build_report, default_progress
from ._common import EXIT_OK, EXIT_STATUS_HELP, bounded_int, check_output_dir, output_options, print_json


def register(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="recompute every number and figure of the paper, beside synth's results",
        description="Write report.md, report.html (self-contained) and report.json with the "
        "figures as PNG files into the output folder.",
        epilog=EXIT_STATUS_HELP,
        parents=[output_options(out="dir", out_help="output folder (default ./reproduce; created if needed)")],
    )
    p.add_argument("--sections", help=f"comma-separated subset of report sections (default: all; "
                   f"known: {', '.join(SECTIONS)})")
    p.add_argument("--jobs", type=bounded_int(1, 64), default=None,
                   help="processes running the sections in parallel (default: the usable CPUs, at most 2; "
                        "1: serial; the numbers are the same)")
    p.set_defaults(func=run)


def parse_sections(text: str | None) -> list[str] | None:
    """Parse ``--sections`` into known section names (``None`` means all).

    Parameters
    ----------
    text : str or None
        Comma-separated section names.

    Returns
    -------
    list of str or None

    Raises
    ------
    SynthError
        On an unknown or empty list of sections.
    """
    if text is None:
        return None
    sections = [s.strip() for s in text.split(",") if s.strip()]
    if not sections:
        raise SynthError("--sections is empty")
    unknown = [s for s in sections if s not in SECTIONS]
    if unknown:
        raise SynthError(f"unknown report section {unknown[0]!r} (known: {', '.join(SECTIONS)})")
    return sections


def run(args: argparse.Namespace) -> int:
    sections = parse_sections(args.sections)
    out = check_output_dir(args.out if args.out is not None else "reproduce")
    import matplotlib

    matplotlib.use("Agg")
    numbers = build_report(out, sections=sections, progress=None if args.quiet else default_progress,
                           jobs=args.jobs)
    if args.json:
        print_json(numbers, argparse.Namespace(command="reproduce"))  # stdout: --out is the folder
    return EXIT_OK
