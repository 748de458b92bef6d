"""Export stored runs to CSV (one flat row per run), JSON and pandas."""

from __future__ import annotations

import csv
import io
import json
import math
from typing import Any, TextIO

from ..core.serialize import controller_dict
from ..core.serialize import dumps as _dumps
from ..errors import SynthError

__all__ = ["flatten", "json_row", "to_csv", "to_json", "to_pandas"]

#: How the store writes non-finite numbers inside its JSON columns (strict JSON).
_NON_FINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}


def dumps(obj: Any) -> str:
    """Strict JSON (``inf`` as the string ``"inf"``), keys sorted, compact: the store's form.

    Parameters
    ----------
    obj : object
        Any value :func:`synth.core.serialize.to_jsonable` accepts (results, arrays, dicts, lists,
        numbers).
    """
    return _dumps(obj, compact=True)

_FIRST = ("inputs_hash", "suite", "task", "problem", "status", "error", "error_type")
_LAST = ("controller_num", "controller_den", "controller_ko", "wall_time", "cpu_time", "started_at",
         "finished_at", "host", "pid", "executor", "versions", "problem_sha256")


def _cell(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, (list, dict)):
        return dumps(v)
    return v


def flatten(row: dict) -> dict:
    """One run as a flat dict: ``param.<name>``, ``fig.<name>`` and the plain columns.

    Parameters
    ----------
    row : dict
        One stored run as returned by :meth:`synth.batch.store.ResultStore.rows` (``params`` and ``figures`` as
        dicts).
    """
    out: dict[str, Any] = {k: row.get(k) for k in _FIRST}
    for k, v in sorted((row.get("params") or {}).items()):
        out[f"param.{k}"] = v
    for k, v in sorted((row.get("figures") or {}).items()):
        out[f"fig.{k}"] = v
    for k in _LAST:
        out[k] = row.get(k)
    return out


def to_csv(rows: list[dict], stream: TextIO | None = None) -> str:
    """Write ``rows`` as CSV (header = union of the flattened keys); returns the text if no stream.

    Parameters
    ----------
    rows : list of dict
        Stored runs as returned by :meth:`synth.batch.store.ResultStore.rows`.
    stream : file-like, optional
        Text stream to write to; when omitted the CSV text is returned instead.
    """
    flat = [flatten(r) for r in rows]
    header: list[str] = []
    seen = set()
    for f in flat:
        for k in f:
            if k not in seen:
                seen.add(k)
                header.append(k)
    if not header:
        header = list(_FIRST) + list(_LAST)
    buf = stream if stream is not None else io.StringIO()
    w = csv.DictWriter(buf, fieldnames=header, lineterminator="\n")
    w.writeheader()
    for f in flat:
        w.writerow({k: _cell(f.get(k)) for k in header})
    return "" if stream is not None else buf.getvalue()


def to_json(rows: list[dict], store: str = "") -> str:
    """``{"store": ..., "count": n, "runs": [...]}`` as strict JSON (each run through :func:`json_row`).

    Parameters
    ----------
    rows : list of dict
        Stored runs as returned by :meth:`synth.batch.store.ResultStore.rows`.
    store : str
        Path of the store, recorded under ``"store"``.
    """
    text = dumps({"store": store, "count": len(rows), "runs": [json_row(r) for r in rows]})
    return json.dumps(json.loads(text), indent=2) + "\n"


def json_row(row: dict) -> dict:
    """One stored run in the JSON schema's shape (docs/json.md).

    The store's flat ``controller_num``, ``controller_den`` and ``controller_ko``
    columns become one ``controller`` object ``{"num", "den", "ko"}`` (``None``
    for a run without a controller); every other column is kept as it is.

    Parameters
    ----------
    row : dict
        One stored run as returned by :meth:`synth.batch.store.ResultStore.rows`.

    Returns
    -------
    dict
    """
    out = {k: v for k, v in row.items() if k not in ("controller_num", "controller_den", "controller_ko")}
    num, den = row.get("controller_num"), row.get("controller_den")
    out["controller"] = (None if num is None or den is None else
                         controller_dict({"num": num, "den": den}, row.get("controller_ko")))
    return out


def _number(v: Any) -> Any:
    """``"inf"``, ``"-inf"`` and ``"nan"`` (the store's JSON spelling) back to floats."""
    if isinstance(v, str) and v in _NON_FINITE:
        return _NON_FINITE[v]
    return v


def to_pandas(rows: list[dict]):
    """Stored runs as a :class:`pandas.DataFrame`, one flat row per run.

    Parameters
    ----------
    rows : list of dict
        Rows of :meth:`synth.batch.store.ResultStore.rows`.

    Returns
    -------
    pandas.DataFrame
        Columns as in :func:`flatten`: ``inputs_hash``, ``suite``, ``task``,
        ``problem``, ``status``, ``error``, ``error_type``, one
        ``param.<name>`` per parameter, one ``fig.<name>`` per figure, then the
        controller, timing and provenance columns.  Non-finite figures stored as
        ``"inf"`` / ``"nan"`` are floats again; list-valued figures (stability
        intervals) and the controller coefficients stay Python lists.

    Raises
    ------
    SynthError
        pandas is not installed (``pip install 'synth[pandas]'``).
    """
    try:
        import pandas as pd
    except ImportError:
        raise SynthError("to_pandas() needs pandas, which is not installed: pip install 'synth[pandas]'") from None
    flat = [{k: _number(v) for k, v in flatten(r).items()} for r in rows]
    columns: list[str] = []
    seen: set[str] = set()
    for f in flat:
        for k in f:
            if k not in seen:
                seen.add(k)
                columns.append(k)
    if not columns:
        columns = list(_FIRST) + list(_LAST)
    return pd.DataFrame.from_records(flat, columns=columns)
