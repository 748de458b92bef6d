"""Helpers shared by the sub-commands: one-line errors, ranges, JSON output."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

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


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats into JSON-safe values.

    ``inf`` becomes the string ``"inf"`` so that the output is strict JSON.
    """
    if hasattr(obj, "to_dict"):
        return to_jsonable(obj.to_dict())
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        if math.isnan(f):
            return "nan"
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        return f
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


def print_json(obj: Any) -> None:
    """Print one JSON object on stdout."""
    sys.stdout.write(json.dumps(to_jsonable(obj), indent=2) + "\n")
