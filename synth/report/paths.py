"""Where the report finds the shipped problem files."""

from __future__ import annotations

from pathlib import Path

from ..errors import ProblemFileError


def problem_path(name: str) -> Path:
    """Path of a problem file shipped in the repository's ``problems/`` folder.

    Looks in ``./problems`` first (a checkout), then next to the package.

    Parameters
    ----------
    name : str
        File name inside ``problems/`` (for example ``"c3.toml"``).
    """
    for base in (Path.cwd() / "problems", Path(__file__).resolve().parents[2] / "problems"):
        p = base / name
        if p.exists():
            return p
    raise ProblemFileError(f"problems/{name}: shipped problem file not found (run from the repository)")
