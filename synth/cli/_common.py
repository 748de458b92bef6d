"""The grammar shared by the sub-commands: options, validators, exit statuses, output.

Every command builds its parser from the same pieces so that the same flag
means the same thing everywhere:

- :func:`output_options` adds ``--json``, ``--quiet`` and ``--out PATH`` (and
  ``--plot PATH`` with ``plot=True``) as one argparse parent parser;
- the ``type=`` factories (:func:`finite_float`, :func:`bounded_int`,
  :data:`seed_type`) refuse NaN, infinities and out-of-range values while
  argparse parses, so a bad flag is one line and exit status 2 before any work;
- :func:`check_output_file`, :func:`check_plot_path` and :func:`check_output_dir`
  check where results will go before the run starts;
- :func:`emit` writes the command's text or JSON to ``--out`` or stdout.

Exit statuses (:data:`EXIT_STATUS_HELP`): 0 ok, 1 finished but unverified or
partial, 2 bad input, 3 infeasible.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..errors import SynthError

__all__ = [
    "POSITIVE",
    "NONNEGATIVE",
    "EXIT_OK",
    "EXIT_PARTIAL",
    "EXIT_BAD_INPUT",
    "EXIT_INFEASIBLE",
    "EXIT_STATUS_HELP",
    "OneLineParser",
    "fail",
    "finite_float",
    "bounded_int",
    "seed_type",
    "output_options",
    "check_output_file",
    "check_plot_path",
    "check_output_dir",
    "check_outputs",
    "emit",
    "parse_range",
    "parse_float_list",
    "print_json",
    "to_jsonable",
    "CHECK_JSON_ENV",
]

EXIT_OK = 0
EXIT_PARTIAL = 1
EXIT_BAD_INPUT = 2
EXIT_INFEASIBLE = 3

EXIT_STATUS_HELP = (
    "exit status: 0 ok; 1 finished but unverified or partial (e.g. a design without a verified "
    "controller, a sweep with unverified points); 2 bad input (usage, file, value: one line on "
    "stderr); 3 infeasible (a bound or level no controller can meet)"
)

#: Largest seed accepted by ``--seed`` (NumPy's legacy seeding range).
MAX_SEED = 2**32 - 1


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line and exit status 2."""

    def error(self, message: str):
        msg = " ".join(str(message).split())
        sys.stderr.write(f"{self.prog}: error: {msg}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def fail(message: str, code: int = EXIT_BAD_INPUT) -> int:
    """Print ``synth: error: message`` (one line) on stderr and return ``code``.

    Parameters
    ----------
    message : str
        What went wrong; whitespace (newlines included) is collapsed to spaces.
    code : int, optional
        Exit status to return (default 2, bad input).

    Returns
    -------
    int
        ``code``.
    """
    msg = " ".join(str(message).split())
    sys.stderr.write(f"synth: error: {msg}\n")
    return code


# ---------------------------------------------------------------- value types


def _describe(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return "finite"


def finite_float(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> Callable[[str], float]:
    """An argparse ``type=`` accepting finite floats within optional bounds.

    Parameters
    ----------
    lo, hi : float, optional
        Bounds of the accepted values.
    lo_open, hi_open : bool, optional
        Exclude the bound itself (``lo_open=True`` with ``lo=0`` means positive).

    Returns
    -------
    callable
        ``parse(text) -> float`` raising :class:`argparse.ArgumentTypeError`
        (one line naming the flag, through :class:`OneLineParser`).
    """
    want = _describe(lo, hi, lo_open, hi_open)

    def parse(text: str) -> float:
        try:
            val = float(text)
        except ValueError:
            if _is_complex(text):
                raise argparse.ArgumentTypeError(f"complex values are not accepted, got {text!r}") from None
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(val):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
        if (lo is not None and (val < lo or (lo_open and val == lo))) or (
            hi is not None and (val > hi or (hi_open and val == hi))
        ):
            raise argparse.ArgumentTypeError(f"expected a number {want}, got {text!r}")
        return val

    parse.__name__ = "number"
    return parse


#: ``type=`` of a flag that takes a finite positive number.
POSITIVE = finite_float(0.0, lo_open=True)
#: ``type=`` of a flag that takes a finite number ``>= 0``.
NONNEGATIVE = finite_float(0.0)


def bounded_int(lo: int | None = None, hi: int | None = None) -> Callable[[str], int]:
    """An argparse ``type=`` accepting integers in ``[lo, hi]``.

    Parameters
    ----------
    lo, hi : int, optional
        Inclusive bounds.

    Returns
    -------
    callable
        ``parse(text) -> int`` raising :class:`argparse.ArgumentTypeError`.
    """
    want = _describe(lo, hi, False, False)

    def parse(text: str) -> int:
        try:
            val = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if (lo is not None and val < lo) or (hi is not None and val > hi):
            raise argparse.ArgumentTypeError(f"expected an integer {want}, got {text!r}")
        return val

    parse.__name__ = "integer"
    return parse


#: ``--seed``: an integer in ``[0, 2**32 - 1]``.
seed_type = bounded_int(0, MAX_SEED)


def _is_complex(text: str) -> bool:
    try:
        complex(text.strip().replace(" ", ""))
    except ValueError:
        return False
    return True


def parse_range(text: str, name: str) -> tuple[float, float]:
    """Parse ``"a:b"`` into two finite floats with ``a < b``.

    Parameters
    ----------
    text : str
        The flag's value.
    name : str
        The flag, for the error message.

    Returns
    -------
    (float, float)

    Raises
    ------
    SynthError
        When the text is not two finite numbers in increasing order.
    """
    parts = text.split(":")
    if len(parts) != 2:
        raise SynthError(f"{name} must look like START:STOP, got {text!r}")
    try:
        a, b = float(parts[0]), float(parts[1])
    except ValueError:
        raise SynthError(f"{name} must look like START:STOP with numbers, got {text!r}") from None
    if not (math.isfinite(a) and math.isfinite(b)) or a >= b:
        raise SynthError(f"{name} needs finite START < STOP, got {text!r}")
    return a, b


def parse_float_list(text: str, name: str, max_count: int = 10_000) -> list[float]:
    """Parse ``"1,2,3"`` (or space separated) into finite floats.

    Parameters
    ----------
    text : str
        The flag's value.
    name : str
        The flag, for the error message.
    max_count : int, optional
        Most numbers accepted (default 10000).

    Returns
    -------
    list of float

    Raises
    ------
    SynthError
        On an empty list, a non-number, a complex number, NaN or infinity.
    """
    tokens = text.replace(",", " ").split()
    vals = []
    for t in tokens:
        try:
            vals.append(float(t))
        except ValueError:
            if _is_complex(t):
                raise SynthError(f"{name}: complex coefficients are not accepted, got {t!r}") from None
            raise SynthError(f"{name} must be a comma-separated list of numbers, got {text!r}") from None
    if not vals:
        raise SynthError(f"{name} is empty")
    if len(vals) > max_count:
        raise SynthError(f"{name} has {len(vals)} numbers, at most {max_count} are accepted")
    if not all(math.isfinite(v) for v in vals):
        raise SynthError(f"{name} has NaN or infinite entries: {text!r}")
    return vals


# ---------------------------------------------------------------- shared options


def output_options(*, plot: bool = False, out: str | None = "file", json: bool = True,
                   quiet: bool = True, plot_help: str = "write the figure to PATH (PNG, PDF, SVG, ...)",
                   out_help: str | None = None) -> argparse.ArgumentParser:
    """A parent parser with the output options every command shares.

    Parameters
    ----------
    plot : bool, optional
        Add ``--plot PATH`` (a figure; the extension picks the format).
    out : {"file", "dir", None}, optional
        Add ``--out PATH``: ``"file"`` writes the command's text or JSON there
        instead of stdout, ``"dir"`` names an output folder; ``None`` omits it.
    json : bool, optional
        Add ``--json`` (one JSON object instead of text).
    quiet : bool, optional
        Add ``--quiet`` (no progress lines on stderr).
    plot_help, out_help : str, optional
        Help texts of ``--plot`` and ``--out``.

    Returns
    -------
    argparse.ArgumentParser
        Pass it in ``parents=[...]`` of ``add_parser``.
    """
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("output")
    if json:
        g.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    if quiet:
        g.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    if out == "file":
        g.add_argument("--out", metavar="PATH", default=None,
                       help=out_help or "write the result (text or JSON) to PATH instead of stdout")
    elif out == "dir":
        g.add_argument("--out", metavar="DIR", default=None, help=out_help or "output folder")
    if plot:
        g.add_argument("--plot", metavar="PATH", default=None, help=plot_help)
    return p


def _writable_parent(path: Path, flag: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.exists():
        raise SynthError(f"{flag} {path}: folder {parent} does not exist")
    if not parent.is_dir():
        raise SynthError(f"{flag} {path}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise SynthError(f"{flag} {path}: folder {parent} is not writable")


def check_output_file(path: str | os.PathLike, flag: str = "--out") -> Path:
    """Check, before any work, that a result file can be written at ``path``.

    Parameters
    ----------
    path : str or path-like
        The file to be written (created or replaced).
    flag : str, optional
        The option that named it, for the error message.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    SynthError
        When the folder is missing or not writable, or ``path`` is a folder.
    """
    p = Path(path)
    if not str(path).strip():
        raise SynthError(f"{flag} is empty")
    if p.is_dir():
        raise SynthError(f"{flag} {p}: is a folder, expected a file name")
    if p.exists() and not os.access(p, os.W_OK):
        raise SynthError(f"{flag} {p}: file is not writable")
    _writable_parent(p, flag)
    return p


def plot_formats() -> dict[str, str]:
    """File extensions matplotlib can save to (without the dot) and their descriptions."""
    from matplotlib.backend_bases import FigureCanvasBase

    return dict(FigureCanvasBase.get_supported_filetypes())


def check_plot_path(path: str | os.PathLike, flag: str = "--plot") -> Path:
    """Check, before any work, that a figure can be saved at ``path``.

    Parameters
    ----------
    path : str or path-like
        The figure file; its extension must be a format matplotlib saves.
    flag : str, optional
        The option that named it, for the error message.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    SynthError
        As :func:`check_output_file`, and for a missing or unknown extension.
    """
    p = check_output_file(path, flag)
    ext = p.suffix.lower().lstrip(".")
    formats = plot_formats()
    if ext not in formats:
        known = ", ".join(sorted(formats))
        what = f"unknown figure format '.{ext}'" if ext else "no file extension"
        raise SynthError(f"{flag} {p}: {what} (known: {known})")
    return p


def check_output_dir(path: str | os.PathLike, flag: str = "--out") -> Path:
    """Check, before any work, that an output folder exists or can be created.

    Parameters
    ----------
    path : str or path-like
        The folder (missing parents are created by the command).
    flag : str, optional
        The option that named it, for the error message.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    SynthError
        When ``path`` is a file, or the nearest existing ancestor is not a
        writable folder.
    """
    p = Path(path)
    if not str(path).strip():
        raise SynthError(f"{flag} is empty")
    if p.exists():
        if not p.is_dir():
            raise SynthError(f"{flag} {p}: is a file, expected a folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise SynthError(f"{flag} {p}: folder is not writable")
        return p
    anc = p.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise SynthError(f"{flag} {p}: {anc} is a file, expected a folder")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise SynthError(f"{flag} {p}: folder {anc} is not writable")
    return p


def check_outputs(args: argparse.Namespace) -> None:
    """Check ``args.out`` (a file) and ``args.plot`` where the command has them.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a command built with :func:`output_options`.
    """
    out, plot = getattr(args, "out", None), getattr(args, "plot", None)
    if out is not None:
        check_output_file(out, "--out")
    if plot is not None:
        check_plot_path(plot, "--plot")
    if out is not None and plot is not None and Path(out).resolve() == Path(plot).resolve():
        raise SynthError(f"--out and --plot name the same file {out}")


def emit(text: str, args: argparse.Namespace | None = None) -> None:
    """Write a command's output to ``args.out`` (when given) or stdout.

    Parameters
    ----------
    text : str
        The text or JSON; a final newline is added when missing.
    args : argparse.Namespace, optional
        Parsed arguments; ``args.out`` (if present and set) names the file.
    """
    if not text.endswith("\n"):
        text += "\n"
    out = getattr(args, "out", None) if args is not None else None
    if out is None:
        sys.stdout.write(text)
        return
    try:
        Path(out).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise SynthError(f"cannot write {out}: {exc.strerror}") from None
    if not getattr(args, "quiet", False):
        sys.stderr.write(f"wrote {out}\n")


#: Set this environment variable to a non-empty value to check every ``--json`` output
#: against :mod:`synth.schema` before it is written (needs ``jsonschema``; for tests and CI).
CHECK_JSON_ENV = "SYNTH_CHECK_JSON"


def print_json(obj: Any, args: argparse.Namespace | None = None) -> None:
    """Write one JSON object (through :func:`synth.core.serialize.dumps`).

    With the environment variable :data:`CHECK_JSON_ENV` set, the object is
    first validated against the command's entry of :mod:`synth.schema`
    (``args.command``); a mismatch is a :class:`~synth.errors.SynthError`.

    Parameters
    ----------
    obj : Any
        The result; NumPy values, enums and non-finite floats are converted.
    args : argparse.Namespace, optional
        With ``args.out`` set, the JSON goes to that file instead of stdout.
    """
    import json

    from ..core.serialize import dumps

    text = dumps(obj)
    command = getattr(args, "command", None) if args is not None else None
    if os.environ.get(CHECK_JSON_ENV) and command is not None:
        from ..schema import validate

        validate(command, json.loads(text))
    emit(text, args)


def to_jsonable(obj: Any) -> Any:
    """:func:`synth.core.serialize.to_jsonable`, imported when first used (NumPy stays unloaded).

    Parameters
    ----------
    obj : Any
        A result, dict, list, NumPy value or enum.

    Returns
    -------
    Any
        Built from dict, list, str, float, int, bool and None only.
    """
    from ..core.serialize import to_jsonable as convert

    return convert(obj)
