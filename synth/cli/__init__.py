"""The ``synth`` command line.

Each sub-command lives in a module of this package that exposes
``register(subparsers)``; the module adds its parser and sets ``func`` to a
callable ``run(args) -> int``.  Any :class:`~synth.errors.SynthError` (bad
input, infeasible bound, malformed file) becomes one line on stderr and exit
status 2, never a traceback.

Only the module of the command being run is imported (``synth --help`` imports
all of them), so a command pays for its own dependencies only.  The CLI runs
BLAS single-threaded unless ``OPENBLAS_NUM_THREADS`` / ``OMP_NUM_THREADS`` is
set: synth's matrices are small, and threading them costs more than it saves.
"""


from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import importlib
import sys
from typing import Sequence

from ..errors import SynthError
from ._common import OneLineParser, fail

__all__ = ["main", "build_parser"]

# Sub-command modules, in the order ``synth --help`` lists them.  A module may
# register several commands; COMMAND_OWNER maps those to their module.
COMMAND_MODULES = (
    "reproduce",
    "margin",
    "hmax",
    "reduce",
    "design",
    "pareto",
    "simulate",
    "batch",
)
COMMAND_OWNER = {"hmax-curve": "hmax", "sensor": "hmax", "results": "batch"}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The top-level parser with every sub-command (or only the module owning ``only``)."""
    parser = OneLineParser(
        prog="synth",
        description="Stable controllers for unstable plants with feedback delay: "
        "exact delay margins, maximal tolerable delay, sensor placement, design.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"synth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    owner = COMMAND_OWNER.get(only, only)
    names = (owner,) if owner in COMMAND_MODULES else COMMAND_MODULES
    for name in names:
        module = importlib.import_module(f"{__name__}.{name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``synth`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(first)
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
