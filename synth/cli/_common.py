"""Helpers shared by the sub-commands: one-line errors, ranges, JSON output."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any


from ..core.serialize import dumps, to_jsonable
from ..errors import SynthError

__all__ = ["OneLineParser", "fail", "parse_range", "parse_float_list", "print_json", "to_jsonable"]


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line and exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def fail(message: str, code: int = 2) -> int:
    """Print ``synth: error: message`` (one line) and return ``code``."""
    msg = " ".join(str(message).split())
    sys.stderr.write(f"synth: error: {msg}\n")
    return code


def parse_range(text: str, name: str) -> tuple[float, float]:
    """Parse ``"a:b"`` into two floats with ``a < b``."""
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


def parse_float_list(text: str, name: str) -> list[float]:
    """Parse ``"1,2,3"`` (or space separated) into floats."""
    try:
        vals = [float(t) for t in text.replace(",", " ").split()]
    except ValueError:
        raise SynthError(f"{name} must be a comma-separated list of numbers, got {text!r}") from None
    if not vals:
        raise SynthError(f"{name} is empty")
    if not all(math.isfinite(v) for v in vals):
        raise SynthError(f"{name} has NaN or infinite entries: {text!r}")
    return vals


def print_json(obj: Any) -> None:
    """Print one JSON object on stdout."""
    sys.stdout.write(dumps(obj) + "\n")
