"""The ``synth`` command line.

Each sub-command lives in a module of this package that exposes
``register(subparsers)``; the module adds its parser(s) and sets ``func`` to a
callable ``run(args) -> int``.  The top-level parser is built from the static
table :data:`COMMANDS` (name, module, one-line description), so ``synth
--help`` imports no command module, and ``synth COMMAND ...`` imports only the
module of that command: a command pays for its own dependencies only.

Exit statuses: 0 ok, 1 finished but unverified or partial, 2 bad input (any
:class:`~synth.errors.SynthError`: one line on stderr, never a traceback),
3 infeasible (:class:`~synth.errors.InfeasibleError`).

The CLI runs BLAS single-threaded unless ``OPENBLAS_NUM_THREADS`` /
``OMP_NUM_THREADS`` is set: synth's matrices are small, and threading them
costs more than it saves.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NamedTuple

from ..errors import InfeasibleError, SynthError
from ._common import EXIT_INFEASIBLE, EXIT_STATUS_HELP, OneLineParser, fail

__all__ = ["main", "build_parser", "COMMANDS", "Command"]


class Command(NamedTuple):
    """One row of the command table: the module implementing it and its summary."""

    module: str
    summary: str


# In the order ``synth --help`` lists them.  A module may register several commands.
COMMANDS: dict[str, Command] = {
    "reproduce": Command("reproduce", "recompute every number and figure of the paper, beside synth's results"),
    "margin": Command("margin", "exact delay margin, stability intervals and peak sensitivity of a loop"),
    "hmax": Command("hmax", "maximal tolerable delay h_max of the paper's construction at a zero z"),
    "hmax-curve": Command("hmax", "h_max against the zero z (paper Figs. 4 and 5) and the best z"),
    "sensor": Command("hmax", "h_max against the acrobot sensor position lr and the best position"),
    "reduce": Command("reduce", "finite-order controllers from the exact delay-maximizing optimal controller"),
    "design": Command("design", "maximize the delay margin of a low-order stable controller (CasADi/IPOPT)"),
    "pareto": Command("pareto", "Pareto front of peak sensitivity against delay margin (epsilon-constraint sweep)"),
    "simulate": Command("simulate", "simulate the nonlinear acrobot under a controller through an exact feedback delay"),
    "batch": Command("batch", "run a suite (problems x orders x bounds x seeds) into a resumable SQLite store"),
    "results": Command("batch", "show or export the runs of a result store (table, CSV or JSON)"),
    "limits": Command("limits", "certified limits: the delay-margin ceiling and the floors of ||S||, ||T||, ||KS||"),
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The top-level parser.

    Parameters
    ----------
    only : str, optional
        A command name: its module is imported and registers the full parser(s)
        of its commands. Every other command gets a placeholder carrying its
        one-line summary, so ``synth --help`` lists all commands without
        importing any of them.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = OneLineParser(
        prog="synth",
        description="Stable controllers for unstable plants with feedback delay: "
        "exact delay margins, maximal tolerable delay, sensor placement, design.",
        epilog=EXIT_STATUS_HELP + ". Run 'synth COMMAND --help' for the options of a command.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"synth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    sub.required = True
    owner = COMMANDS[only].module if only in COMMANDS else None
    for name, cmd in COMMANDS.items():
        if cmd.module == owner:
            if name == only:
                importlib.import_module(f"{__name__}.{owner}").register(sub)
            continue
        sub.add_parser(name, help=cmd.summary, description=cmd.summary, add_help=False)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``synth`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status (see the module docstring).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    try:
        parser = build_parser(first)
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # usage error (one line already printed), --help, --version
            return int(exc.code or 0) if not isinstance(exc.code, str) else fail(exc.code)
        code = args.func(args)
    except InfeasibleError as exc:
        return fail(str(exc), code=EXIT_INFEASIBLE)
    except SynthError as exc:
        return fail(str(exc))
    except KeyboardInterrupt:
        return fail("interrupted", code=130)
    except BrokenPipeError:  # e.g. `synth ... | head`
        return 0
    return int(code or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
