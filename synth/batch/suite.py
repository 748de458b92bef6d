"""Suite files: a grid of runs (problems x orders x bounds x seeds x ...) for one task.

A suite is a TOML file, by convention in ``benchmarks/suites/``::

    [suite]
    name = "kappa-c3"            # optional, default: the file's stem
    task = "margin"              # a task of synth.batch.tasks.TASKS
    description = "kappa * C3 at z = 1.281"

    [grid]                       # every key is an axis; runs = cartesian product
    problems = ["../../problems/paper_c3.toml"]   # relative to this file
    kappa = { start = 0.5, stop = 1.5, num = 21 } # or a list of values
    # orders = [2, 3]            -> parameter "order"
    # bounds = [6.0, 10.0]       -> parameter "max_sensitivity"
    # seeds  = [0, 1, 2]         -> parameter "seed"

    [params]                     # fixed parameters of every run
    delay = 0.0

Any parameter the task declares may be an axis (in ``[grid]``) or fixed (in
``[params]``), not both.  Values are coerced to the parameter's type, so
``bounds = [10]`` and ``bounds = [10.0]`` are the same runs.

:func:`expand` turns a suite into run specs, each with a stable
``inputs_hash``: the SHA-256 of the task name, the parameters and the *content*
of the problem file (not its path), so moving a suite or re-running it on
another host finds the same results, and editing a problem file reruns it.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ProblemFileError
from .tasks import TASKS

__all__ = ["Suite", "load_suite", "expand", "inputs_hash", "AXIS_ALIASES"]

#: Plural axis names of a suite's ``[grid]`` and the parameter each one sets.
AXIS_ALIASES = {"orders": "order", "bounds": "max_sensitivity", "seeds": "seed"}

_HASH_VERSION = 1


@dataclass(frozen=True)
class Suite:
    """A validated suite file.

    Attributes
    ----------
    name, task, description : str
        From the ``[suite]`` table.
    path : pathlib.Path
        The suite file.
    problems : tuple of pathlib.Path
        Absolute problem-file paths (empty for tasks without a problem).
    axes : dict
        Parameter name -> tuple of values (grid order as in the file).
    fixed : dict
        Parameter name -> value, for every run.
    """

    name: str
    task: str
    description: str
    path: Path
    problems: tuple
    axes: dict = field(default_factory=dict)
    fixed: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        """Number of runs (before de-duplication of identical inputs)."""
        n = max(1, len(self.problems))
        for values in self.axes.values():
            n *= len(values)
        return n


def _err(path: Path, key: str, expected: str, got: Any = None) -> ProblemFileError:
    tail = "" if got is None else f", got {got!r}"
    return ProblemFileError(f"suite {path}: {key}: expected {expected}{tail}")


def _coerce(path: Path, key: str, kind: type, value: Any) -> Any:
    if kind is bool:
        if isinstance(value, bool):
            return value
        raise _err(path, key, "true or false", value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
            raise _err(path, key, "an integer", value)
        return int(value)
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise _err(path, key, "a finite number", value)
        return float(value)
    if kind is str:
        if not isinstance(value, str):
            raise _err(path, key, "a string", value)
        return value
    raise TypeError(kind)  # pragma: no cover


def _axis_values(path: Path, key: str, raw: Any) -> list:
    if isinstance(raw, dict):
        unknown = set(raw) - {"start", "stop", "num"}
        if unknown or not {"start", "stop", "num"} <= set(raw):
            raise _err(path, key, "a list of values or a table {start, stop, num}", raw)
        start = _coerce(path, f"{key}.start", float, raw["start"])
        stop = _coerce(path, f"{key}.stop", float, raw["stop"])
        num = _coerce(path, f"{key}.num", int, raw["num"])
        if num < 1:
            raise _err(path, f"{key}.num", "an integer >= 1", num)
        if num == 1:
            return [start]
        # 12 significant digits: 1.11, not 1.1099999999999999 (readable, and the same on every host)
        return [float(f"{start + (stop - start) * i / (num - 1):.12g}") for i in range(num - 1)] + [stop]
    if isinstance(raw, list):
        if not raw:
            raise _err(path, key, "a non-empty list")
        return list(raw)
    return [raw]


def load_suite(path: str | Path) -> Suite:
    """Read and validate a suite file.

    Parameters
    ----------
    path : str or pathlib.Path
        The suite's TOML file.

    Raises
    ------
    ProblemFileError
        Missing file, bad TOML, unknown task or parameter, wrong value type;
        the message names the file, the key and what was expected.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ProblemFileError(f"suite file {path} not found") from None
    except OSError as exc:
        raise ProblemFileError(f"suite file {path} cannot be read: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemFileError(f"suite {path}: not valid TOML: {exc}") from None

    unknown = set(data) - {"suite", "grid", "params"}
    if unknown:
        raise _err(path, sorted(unknown)[0], "only the tables [suite], [grid] and [params]")
    head = data.get("suite")
    if not isinstance(head, dict):
        raise _err(path, "[suite]", "a table with at least task = \"...\"")
    for key in set(head) - {"name", "task", "description"}:
        raise _err(path, f"suite.{key}", "one of the keys name, task, description")
    task = head.get("task")
    if task not in TASKS:
        raise _err(path, "suite.task", f"one of {', '.join(sorted(TASKS))}", task)
    info = TASKS[task]
    name = head.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise _err(path, "suite.name", "a non-empty string", name)
    description = head.get("description", "")
    if not isinstance(description, str):
        raise _err(path, "suite.description", "a string", description)

    grid = data.get("grid", {})
    fixed_raw = data.get("params", {})
    if not isinstance(grid, dict):
        raise _err(path, "[grid]", "a table of axes")
    if not isinstance(fixed_raw, dict):
        raise _err(path, "[params]", "a table of parameter values")
    known = ", ".join(sorted(info.params)) or "none"

    problems: list[Path] = []
    axes: dict[str, tuple] = {}
    for key, raw in grid.items():
        if key in ("problems", "problem"):
            if not info.needs_problem:
                raise _err(path, f"grid.{key}", f"no problems for task {task!r} (it takes none)")
            values = _axis_values(path, f"grid.{key}", raw)
            for v in values:
                if not isinstance(v, str):
                    raise _err(path, f"grid.{key}", "problem file paths (strings)", v)
                p = Path(v) if Path(v).is_absolute() else (path.parent / v)
                if not p.is_file():
                    raise _err(path, f"grid.{key}", "existing problem files", v)
                problems.append(p.resolve())
            continue
        param = AXIS_ALIASES.get(key, key)
        if param not in info.params:
            raise _err(path, f"grid.{key}", f"a parameter of task {task!r} ({known})")
        if param in axes:
            raise _err(path, f"grid.{key}", f"one axis for parameter {param!r}")
        kind = info.params[param].kind
        values = [_coerce(path, f"grid.{key}", kind, v) for v in _axis_values(path, f"grid.{key}", raw)]
        if len(set(values)) != len(values):
            raise _err(path, f"grid.{key}", "distinct values", values)
        axes[param] = tuple(values)
    if info.needs_problem and not problems:
        raise _err(path, "grid.problems", f"a list of problem files (task {task!r} needs one)")
    if len(set(problems)) != len(problems):
        raise _err(path, "grid.problems", "distinct problem files")

    fixed: dict[str, Any] = {}
    for key, raw in fixed_raw.items():
        param = AXIS_ALIASES.get(key, key)
        if param not in info.params:
            raise _err(path, f"params.{key}", f"a parameter of task {task!r} ({known})")
        if param in axes:
            raise _err(path, f"params.{key}", "a parameter that is not also an axis in [grid]")
        fixed[param] = _coerce(path, f"params.{key}", info.params[param].kind, raw)
    for param, spec in info.params.items():
        if spec.required and param not in axes and param not in fixed:
            raise _err(path, param, f"a value for required parameter {param!r} of task {task!r} in [grid] or [params]")
    return Suite(name, task, description, path.resolve(), tuple(problems), axes, fixed)


def inputs_hash(task: str, params: dict, problem_sha256: str | None) -> str:
    """Stable SHA-256 (hex) of everything that determines a run's result.

    Parameters
    ----------
    task : str
        The task name (a key of ``TASKS``).
    params : dict
        The run's parameters; ``None`` values are left out of the hash.
    problem_sha256 : str or None
        SHA-256 (hex) of the problem file's bytes, ``None`` for tasks without one.
    """
    payload = {
        "v": _HASH_VERSION,
        "task": task,
        "problem": problem_sha256,
        "params": {k: v for k, v in sorted(params.items()) if v is not None},
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _problem_name(p: Path, text: str) -> str:
    """The problem's name; also validates the file before any run starts."""
    try:
        from ..problems import loads
    except ImportError:  # problems module not available: the file name will do
        return p.stem
    return getattr(loads(text, source=str(p)), "name", None) or p.stem


def expand(suite: Suite) -> list[dict]:
    """The run specs of a suite, in grid order, runs with identical inputs merged.

    Each spec is a JSON-able dict: ``inputs_hash``, ``index``, ``suite``,
    ``task``, ``problem`` (its name), ``problem_path``, ``problem_sha256``,
    ``problem_text`` (so a remote worker needs no shared file system) and
    ``params`` (every parameter of the task, defaults filled in).

    Parameters
    ----------
    suite : Suite
        A suite from :func:`load_suite`.
    """
    info = TASKS[suite.task]
    problem_entries: list[dict | None] = []
    for p in suite.problems:
        raw = p.read_bytes()
        problem_entries.append(
            {
                "problem": _problem_name(p, raw.decode("utf-8")),
                "problem_path": str(p),
                "problem_sha256": hashlib.sha256(raw).hexdigest(),
                "problem_text": raw.decode("utf-8"),
            }
        )
    if not problem_entries:
        problem_entries = [None]
    names = list(suite.axes)
    specs: list[dict] = []
    seen: set[str] = set()
    for prob in problem_entries:
        for combo in itertools.product(*(suite.axes[n] for n in names)):
            params = {k: spec.default for k, spec in info.params.items()}
            params.update(suite.fixed)
            params.update(dict(zip(names, combo)))
            sha = prob["problem_sha256"] if prob else None
            h = inputs_hash(suite.task, params, sha)
            if h in seen:
                continue
            seen.add(h)
            spec = {"inputs_hash": h, "index": len(specs), "suite": suite.name, "task": suite.task}
            spec.update(prob or {"problem": None, "problem_path": None, "problem_sha256": None, "problem_text": None})
            spec["params"] = params
            specs.append(spec)
    return specs
