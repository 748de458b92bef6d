"""The ``synth`` command line.

Each sub-command lives in a module of this package that exposes
``register(subparsers)``; the module adds its parser and sets ``func`` to a
callable ``run(args) -> int``.  Any :class:`~synth.errors.SynthError` (bad
input, infeasible bound, malformed file) becomes one line on stderr and exit
status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from ..errors import SynthError
from ._common import OneLineParser, fail

__all__ = ["main", "build_parser"]

# Sub-command modules, in the order ``synth --help`` lists them.
COMMAND_MODULES = (
    "margin",
    "reproduce",
    "batch",
    "pareto",
    "design",
    "reduce",
    "hmax",
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered sub-command."""
    parser = OneLineParser(
        prog="synth",
        description="Stable controllers for unstable plants with feedback delay: "
        "exact delay margins, maximal tolerable delay, sensor placement, design.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"synth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"{__name__}.{name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``synth`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = args.func(args)
    except SynthError as exc:
        return fail(str(exc))
    except KeyboardInterrupt:
        return fail("interrupted", code=130)
    except BrokenPipeError:  # e.g. `synth ... | head`
        return 0
    return int(code or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
