"""Readable results: a one-line ``repr``, a small HTML table for Jupyter, optional pandas frames.

A result class opts in with the :class:`Display` mixin and one class attribute,
``_headline``: the fields (or properties) worth reading first, each a name or a
``(name, unit)`` pair::

    @dataclass(frozen=True, kw_only=True)
    class HmaxResult(Display):
        _headline = (("h_max", "s"), "status", "level")
        h_max: float
        ...

    HmaxResult(h_max=0.177269 s, status=ok, level=1)

The mixin also works under a plain ``@dataclass``: it installs its ``__repr__`` on
each subclass before the decorator runs, so the dataclass keeps it instead of
generating the long field-by-field one (set ``repr=False`` is not needed).
``to_dict()`` and the JSON output are untouched.

:func:`data_frame` builds a :class:`pandas.DataFrame` for the ``to_pandas()``
methods; pandas is optional (``pip install synth[pandas]``).
"""

from __future__ import annotations

import html
import math
from enum import Enum
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np

from ..errors import SynthError

__all__ = ["Display", "format_value", "headline_items", "data_frame"]

MAX_TEXT = 48  # characters of a string value kept in a repr (longer ones are cut with an ellipsis)
MAX_ITEMS = 4  # a sequence of at most this many scalars is shown in full


def _format_float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.6g}"


def _transfer_function_order(value: Any) -> int | None:
    """Order of a SISO ``control.TransferFunction`` (duck-typed: core does not import control)."""
    den = getattr(value, "den", None)
    try:
        return int(np.atleast_1d(np.asarray(den[0][0], dtype=float)).size - 1)
    except (TypeError, IndexError, ValueError):
        return None


def format_value(value: Any) -> str:
    """Short text for one headline value.

    Parameters
    ----------
    value : Any
        A number, bool, enum member, string, sequence, array, system or nested result.

    Returns
    -------
    str
        Floats with 6 significant digits, enum members by their value, long strings cut,
        arrays and long sequences by their length, transfer functions by their order,
        nested :class:`Display` results by their own ``repr``.
    """
    if value is None:
        return "None"
    if isinstance(value, Enum):
        return str(value.value)
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return _format_float(float(value))
    if isinstance(value, (complex, np.complexfloating)):
        z = complex(value)
        return f"{_format_float(z.real)}{'+' if z.imag >= 0 else '-'}{_format_float(abs(z.imag))}j"
    if isinstance(value, str):
        return value if len(value) <= MAX_TEXT else value[: MAX_TEXT - 1] + "\u2026"
    if isinstance(value, Display):
        return repr(value)
    if isinstance(value, np.ndarray):
        if value.size <= MAX_ITEMS and value.ndim <= 1:
            return format_value(value.tolist())
        if value.ndim == 1:
            return f"<{value.size} value{'' if value.size == 1 else 's'}>"
        return f"<array {'x'.join(map(str, value.shape))}>"
    if isinstance(value, Mapping):
        return f"<{len(value)} entr{'y' if len(value) == 1 else 'ies'}>"
    if isinstance(value, (list, tuple)):
        flat = all(isinstance(v, (int, float, complex, np.number)) and not isinstance(v, bool) for v in value)
        if len(value) <= MAX_ITEMS and (flat or all(isinstance(v, (list, tuple)) and len(v) <= 2 for v in value)):
            return "[" + ", ".join(format_value(v) for v in value) + "]"
        return f"<{len(value)} item{'' if len(value) == 1 else 's'}>"
    if type(value).__name__ == "TransferFunction":
        order = _transfer_function_order(value)
        return f"tf(order {order})" if order is not None else "tf"
    return f"<{type(value).__name__}>"


def headline_items(obj: Any) -> list[tuple[str, str, str]]:
    """``(name, text, unit)`` of each headline field of ``obj``, in the class's order.

    Parameters
    ----------
    obj : Any
        An instance of a class with a ``_headline`` attribute.

    Returns
    -------
    list of (str, str, str)
        Field name, formatted value (:func:`format_value`) and unit (``""`` if none).
    """
    out = []
    for entry in getattr(type(obj), "_headline", ()):
        name, unit = (entry, "") if isinstance(entry, str) else (entry[0], entry[1])
        value = getattr(obj, name)
        text = format_value(value)
        # a unit only on finite numbers ("inf s" reads fine, "None s" does not)
        if value is None or isinstance(value, (bool, str, Enum)):
            unit = ""
        out.append((name, text, unit))
    return out


def _display_repr(self) -> str:
    parts = [f"{name}={text}{' ' + unit if unit else ''}" for name, text, unit in headline_items(self)]
    return f"{type(self).__name__}({', '.join(parts)})"


class Display:
    """Mixin giving a result a one-line ``__repr__`` and a ``_repr_html_`` table.

    Subclasses list their headline fields in ``_headline`` (names, or ``(name, unit)``
    pairs; properties work too).  An empty ``_headline`` gives ``ClassName()``.
    """

    _headline: ClassVar[Sequence[str | tuple[str, str]]] = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # installed on the subclass itself so that @dataclass (which only skips
        # methods defined in the class body) keeps it instead of writing its own
        if "__repr__" not in cls.__dict__:
            cls.__repr__ = _display_repr

    def __repr__(self) -> str:
        return _display_repr(self)

    def _repr_html_(self) -> str:
        """A small HTML table of the headline figures (every value escaped)."""
        rows = "".join(
            f"<tr><th style=\"text-align:left\">{html.escape(name)}</th>"
            f"<td style=\"text-align:left\">{html.escape(text)}{html.escape(' ' + unit) if unit else ''}</td></tr>"
            for name, text, unit in headline_items(self)
        )
        return (f"<table class=\"synth-result\"><caption style=\"text-align:left\"><b>"
                f"{html.escape(type(self).__name__)}</b></caption><tbody>{rows}</tbody></table>")


def data_frame(columns: Mapping[str, Sequence[Any]], index: str | None = None):
    """A :class:`pandas.DataFrame` from equal-length columns (pandas imported on demand).

    Parameters
    ----------
    columns : mapping of str to sequence
        Column name to values, all of one length.
    index : str, optional
        Name of the column to use as the index.

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    SynthError
        When pandas is not installed (``pip install synth[pandas]``).
    """
    try:
        import pandas as pd
    except ImportError as exc:
        raise SynthError("to_pandas() needs pandas: pip install 'synth[pandas]' (or pip install pandas)") from exc
    frame = pd.DataFrame(dict(columns))
    return frame.set_index(index) if index is not None else frame
