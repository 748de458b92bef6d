"""Where and with what a report was computed: date, synth version and commit, dependencies, machine."""

from __future__ import annotations

import os
import platform
import subprocess
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

__all__ = ["DEPENDENCIES", "provenance", "provenance_rows"]

# Distributions whose versions decide the report's numbers and figures.
DEPENDENCIES = ("numpy", "scipy", "control", "slycot", "casadi", "cvxpy", "clarabel", "matplotlib", "markdown")


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def _git(root: Path, *args: str) -> str | None:
    try:
        r = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def _git_state() -> dict[str, Any]:
    """Commit of the checkout synth is imported from (``None`` outside a git checkout)."""
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return {"commit": None, "dirty": None}
    commit = _git(root, "rev-parse", "HEAD")
    status = _git(root, "status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": None if status is None else bool(status)}


def _processor() -> str | None:
    """CPU model: ``platform.processor()``, else the first ``model name`` of /proc/cpuinfo (Linux)."""
    name = platform.processor()
    if name and name != platform.machine():
        return name
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if line.startswith("model name") and ":" in line:
                return line.split(":", 1)[1].strip()
    return name or None


def provenance() -> dict[str, Any]:
    """What a reader needs to reproduce a report: when, which code, which libraries, which machine.

    Returns
    -------
    dict
        ``date`` (UTC, ISO 8601), ``synth`` (version), ``git`` (``commit`` and
        ``dirty``, both ``None`` outside a git checkout), ``python``,
        ``packages`` (distribution -> version, ``None`` if not installed) and
        ``machine`` (``platform``, ``machine``, ``processor``, ``cpu_count``).
    """
    from .. import __version__

    return {
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "synth": __version__,
        "git": _git_state(),
        "python": platform.python_version(),
        "packages": {name: _version(name) for name in DEPENDENCIES},
        "machine": {
            "platform": platform.platform(),
            "machine": platform.machine(),
            "processor": _processor(),
            "cpu_count": os.cpu_count(),
        },
    }


def provenance_rows(prov: dict[str, Any]) -> list[list[str]]:
    """The provenance as ``[item, value]`` rows of a two-column table.

    Parameters
    ----------
    prov : dict
        The output of :func:`provenance`.

    Returns
    -------
    list of list of str
        One row per item, missing values spelled ``-``.
    """
    git = prov["git"]
    commit = git["commit"] or "-"
    if git["commit"] and git["dirty"]:
        commit += " (with uncommitted changes)"
    m = prov["machine"]
    rows = [["date (UTC)", prov["date"]], ["synth", prov["synth"]], ["git commit", commit],
            ["python", prov["python"]]]
    rows += [[name, v or "-"] for name, v in prov["packages"].items()]
    rows += [["platform", m["platform"]], ["machine", f"{m['machine']}, {m['processor'] or '-'}"],
             ["CPU count", str(m["cpu_count"])]]
    return rows
