"""Validation of scalar arguments, with errors that name the argument."""

from __future__ import annotations

import math

from .errors import InvalidSystemError

__all__ = ["nonnegative", "positive"]


def _number(value, name: str) -> float:
    if isinstance(value, bool):
        raise InvalidSystemError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidSystemError(f"{name} must be a number, got {value!r}") from None
    return x


def nonnegative(value, name: str) -> float:
    """``value`` as a float, or :class:`InvalidSystemError` unless it is finite and ``>= 0``.

    Parameters
    ----------
    value : object
        The value to check: anything :class:`float` accepts, finite and ``>= 0``.
    name : str
        Name of the quantity, used in the error message.
    """
    x = _number(value, name)
    if not math.isfinite(x) or x < 0:
        raise InvalidSystemError(f"{name} must be finite and >= 0, got {value!r}")
    return x


def positive(value, name: str) -> float:
    """``value`` as a float, or :class:`InvalidSystemError` unless it is finite and ``> 0``.

    Parameters
    ----------
    value : object
        The value to check: anything :class:`float` accepts, finite and ``> 0``.
    name : str
        Name of the quantity, used in the error message.
    """
    x = _number(value, name)
    if not math.isfinite(x) or x <= 0:
        raise InvalidSystemError(f"{name} must be a positive finite number, got {value!r}")
    return x
