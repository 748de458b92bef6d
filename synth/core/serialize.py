"""The one conversion of synth's results into strict JSON values."""

from __future__ import annotations

import json
import math
from enum import Enum
from typing import Any

import numpy as np

__all__ = ["NORM_KEYS", "to_jsonable", "dumps", "norm", "controller_dict", "finite_or_none"]

#: Keys whose values are norms (``||S||_inf`` and friends): a norm is a number, or
#: ``null`` when it is infinite (the closed loop it belongs to is unstable, which the
#: ``stable`` flag beside it says). :func:`to_jsonable` applies this under these keys
#: anywhere in a result; every other non-finite float stays the string ``"inf"``,
#: ``"-inf"`` or ``"nan"`` (see ``docs/json.md``).
NORM_KEYS = frozenset({
    "peak_sensitivity",
    "worst_peak_sensitivity",
})


def norm(value: float | None) -> float | None:
    """A norm as the JSON schema writes it: a finite float, or ``None`` when infinite or undefined.

    Parameters
    ----------
    value : float or None
        The norm (``inf`` for an unstable closed loop).

    Returns
    -------
    float or None
    """
    if value is None:
        return None
    f = float(value)
    return f if math.isfinite(f) else None


def finite_or_none(values: Any) -> list:
    """A sampled curve as the JSON schema writes it: ``None`` where a value is not finite.

    Parameters
    ----------
    values : array_like
        The samples.

    Returns
    -------
    list of float or None
    """
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, dtype=float).ravel()]


def controller_dict(coefficients: dict | None, ko: float | None) -> dict | None:
    """A controller as every JSON output writes it: ``{"num": [...], "den": [...], "ko": ko}``.

    Parameters
    ----------
    coefficients : dict or None
        ``{"num": [...], "den": [...]}`` (highest power first), e.g. from
        :func:`synth.lti.coeffs_to_lists`; ``None`` for no controller.
    ko : float or None
        The plant gain the controller is quoted for (``None`` when the result
        does not know it).

    Returns
    -------
    dict or None
        ``None`` when ``coefficients`` is ``None``.
    """
    if coefficients is None:
        return None
    return {"num": [float(c) for c in coefficients["num"]], "den": [float(c) for c in coefficients["den"]],
            "ko": None if ko is None else float(ko)}


def to_jsonable(obj: Any) -> Any:
    """Convert results, numpy values and non-finite floats into JSON-safe values.

    Objects with ``to_dict()`` are converted through it; enums become their
    value; a non-finite float under a key of :data:`NORM_KEYS` becomes ``None``
    (JSON ``null``), any other ``inf`` and ``nan`` the strings ``"inf"``,
    ``"-inf"`` and ``"nan"``, so that the output is strict JSON.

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
        return {str(k): (_norm_value(v) if k in NORM_KEYS else to_jsonable(v)) for k, v in obj.items()}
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


def _norm_value(v: Any) -> Any:
    if isinstance(v, (float, np.floating)) and not isinstance(v, bool):
        return norm(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_norm_value(x) for x in (v.tolist() if isinstance(v, np.ndarray) else v)]
    return to_jsonable(v)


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
