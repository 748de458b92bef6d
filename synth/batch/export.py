"""Export stored runs to CSV (one flat row per run) and JSON."""

from __future__ import annotations

import csv
import io
import json
from typing import Any, TextIO

from .store import dumps

__all__ = ["flatten", "to_csv", "to_json"]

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
    """One run as a flat dict: ``param.<name>``, ``fig.<name>`` and the plain columns."""
    out: dict[str, Any] = {k: row.get(k) for k in _FIRST}
    for k, v in sorted((row.get("params") or {}).items()):
        out[f"param.{k}"] = v
    for k, v in sorted((row.get("figures") or {}).items()):
        out[f"fig.{k}"] = v
    for k in _LAST:
        out[k] = row.get(k)
    return out


def to_csv(rows: list[dict], stream: TextIO | None = None) -> str:
    """Write ``rows`` as CSV (header = union of the flattened keys); returns the text if no stream."""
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
    """``{"store": ..., "count": n, "runs": [...]}`` as strict JSON (``inf`` as ``"inf"``)."""
    text = dumps({"store": store, "count": len(rows), "runs": rows})
    return json.dumps(json.loads(text), indent=2) + "\n"
