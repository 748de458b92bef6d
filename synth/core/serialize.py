"""The one conversion of synth's results into strict JSON values."""

from __future__ import annotations

import json
import math
from enum import Enum
from typing import Any

import numpy as np

__all__ = ["to_jsonable", "dumps"]


def to_jsonable(obj: Any) -> Any:
    """Convert results, numpy values and non-finite floats into JSON-safe values.

    Objects with ``to_dict()`` are converted through it; enums become their
    value; ``inf`` and ``nan`` become the strings ``"inf"``, ``"-inf"`` and
    ``"nan"`` so that the output is strict JSON.

    Parameters
    ----------
    obj : Any
        A result, mapping, sequence, numpy array or scalar.

    Returns
    -------
    Any
        Built of ``dict``, ``list``, ``str``, ``int``, ``float``, ``bool`` and ``None`` only.
    """
    if isinstance(obj, Enum):
        return to_jsonable(obj.value)
    if hasattr(obj, "to_dict"):
        return to_jsonable(obj.to_dict())
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        if math.isnan(f):
            return "nan"
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        return f
    return obj


def dumps(obj: Any, *, compact: bool = False) -> str:
    """Strict JSON text of ``obj`` (see :func:`to_jsonable`).

    Parameters
    ----------
    obj : Any
        What to serialize.
    compact : bool
        Sorted keys and no white space (the batch store's form); otherwise
        indented for people.

    Returns
    -------
    str
    """
    data = to_jsonable(obj)
    if compact:
        return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return json.dumps(data, indent=2, allow_nan=False)
