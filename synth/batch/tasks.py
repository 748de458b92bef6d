"""The tasks a batch run can execute, and the worker function that runs one.

A task is a top-level function ``task(spec) -> dict`` taking a run spec (see
:mod:`synth.batch.suite`) and returning a JSON-able dict with the keys

``figures``
    flat dict of numbers (and a few strings/booleans) stored with the run,
    e.g. ``delay_margin`` and ``peak_sensitivity``;
``controller`` (optional)
    ``{"num": [...], "den": [...], "ko": ...}`` of the controller the run
    produced or analysed.

Each task declares the parameters it accepts in :data:`TASKS`; the suite
loader validates a suite file against that declaration, so a typo in a suite
is a :class:`~synth.errors.ProblemFileError` before anything runs.

:func:`execute` is what the executors ship to a worker: it never raises for a
failing task, it returns a row with ``status = "error"`` and the message.

Tasks
-----
selftest
    Sleeps ``sleep`` seconds and returns a deterministic function of ``x``
    and ``seed``.  Costs nothing to import; use it to smoke-test a cluster
    (``synth batch benchmarks/suites/selftest.toml --scheduler ADDR``).
margin
    Loads the problem file and analyses its controller, scaled by ``kappa``:
    exact delay margin, stability intervals up to ``h_max`` (optional) and the
    peak sensitivity at ``delay``.
design
    Runs the design engine :func:`synth.design.design` on the problem.
hmax
    Largest tolerable delay ``h_max(level)`` of the paper's construction
    (its weight ``Wo``) at the zero ``z`` (:func:`synth.placement.hmax_at_zero`).
"""

from __future__ import annotations

import math
import os
import socket
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any, Callable

from ..errors import SynthError
from ..plants import DEFAULT_P1, DEFAULT_P2

__all__ = ["TaskInfo", "Param", "TASKS", "DEFAULT_PRELOAD", "register_task", "execute", "execute_chunk",
           "package_versions"]


@dataclass(frozen=True)
class Param:
    """One parameter a task accepts.

    Attributes
    ----------
    kind : type
        ``int``, ``float``, ``str`` or ``bool``; suite values are coerced to it.
    default : Any
        Value used when the suite does not give one (``None``: not passed).
    required : bool
        The suite must give a value.
    doc : str
        One line for error messages and ``synth batch --list-tasks``.
    """

    kind: type
    default: Any = None
    required: bool = False
    doc: str = ""


#: Modules a worker imports before its first run when a task names none of its own.
DEFAULT_PRELOAD = ("numpy", "scipy.linalg", "control", "synth.lti", "synth.analysis", "synth.problems",
                   "synth.placement")


@dataclass(frozen=True)
class TaskInfo:
    """A registered task: its function, whether it needs a problem, its parameters.

    ``preload`` lists the modules a worker imports when it starts, so that the
    import cost is not paid inside the first runs (and a worker without synth
    is found before any run).

    Attributes
    ----------
    name : str
        The task's name in suite files (``task = "..."``).
    func : callable
        ``func(spec) -> dict``: runs one spec and returns its result row.
    needs_problem : bool
        Whether the suite must list problem files.
    params : dict of str to Param
        The parameters the task accepts.
    doc : str
        One line describing the task.
    preload : tuple of str
        Modules a worker imports at start-up.
    """

    name: str
    func: Callable[[dict], dict]
    needs_problem: bool
    params: dict = field(default_factory=dict)
    doc: str = ""
    preload: tuple = DEFAULT_PRELOAD


TASKS: dict[str, TaskInfo] = {}


def register_task(name: str, *, needs_problem: bool, params: dict[str, Param], doc: str = "",
                  preload: tuple[str, ...] = DEFAULT_PRELOAD):
    """Decorator adding a top-level task function to :data:`TASKS`.

    Parameters
    ----------
    name : str
        The task's name in suite files (``task = "..."``).
    needs_problem : bool
        Whether the suite must list problem files.
    params : dict of str to Param
        The parameters the task accepts.
    doc : str
        One line describing the task (default: the first line of its docstring).
    preload : tuple of str
        Modules a worker imports at start-up (default :data:`DEFAULT_PRELOAD`).
    """

    def deco(func: Callable[[dict], dict]) -> Callable[[dict], dict]:
        TASKS[name] = TaskInfo(name, func, needs_problem, dict(params),
                               doc or (func.__doc__ or "").strip().splitlines()[0], tuple(preload))
        return func

    return deco


# --------------------------------------------------------------------------- helpers


def _load_problem(spec: dict):
    """The :class:`synth.problems.Problem` of a run spec.

    Parsed from the text carried in the spec (the text the inputs hash was
    computed from), so a worker on another machine (Dask) needs no copy of the
    file and an edit of the file during a batch cannot mix two versions.
    """
    from ..problems import load, loads

    text = spec.get("problem_text")
    if text is None:
        return load(spec["problem_path"])
    return loads(text, source=spec.get("problem_path") or "<suite>")


def _controller_dict(ctrl, ko: float | None = None) -> dict:
    from ..lti import coeffs_to_lists

    out = coeffs_to_lists(ctrl)
    if ko is not None:
        out["ko"] = float(ko)
    return out


def _num(x) -> Any:
    """A JSON-able scalar (numpy scalars to Python)."""
    if isinstance(x, bool):
        return x
    if hasattr(x, "item"):
        x = x.item()
    return x


# --------------------------------------------------------------------------- tasks


@register_task(
    "selftest",
    needs_problem=False,
    preload=(),
    params={
        "x": Param(float, 0.0, doc="input value"),
        "seed": Param(int, 0, doc="seed"),
        "sleep": Param(float, 0.05, doc="seconds to sleep"),
        "fail": Param(str, "", doc="'synth' raises SynthError, 'crash' raises RuntimeError"),
    },
)
def task_selftest(spec: dict) -> dict:
    """Sleep, then return a deterministic function of ``x`` and ``seed`` (cluster smoke test)."""
    p = spec["params"]
    time.sleep(max(0.0, p["sleep"]))
    if p["fail"] == "synth":
        raise SynthError(f"selftest asked to fail at x = {p['x']}")
    if p["fail"] == "crash":
        raise RuntimeError(f"selftest crash at x = {p['x']}")
    x, seed = p["x"], p["seed"]
    value = math.sin(x + 0.1 * seed) * math.exp(-0.01 * x * x)
    return {
        "figures": {"value": value, "x_squared": x * x, "seed": seed},
        "controller": {"num": [1.0, x], "den": [1.0, float(seed) + 1.0]},
    }


@register_task(
    "margin",
    needs_problem=True,
    preload=("numpy", "scipy.linalg", "control", "synth.lti", "synth.analysis", "synth.problems"),
    params={
        "kappa": Param(float, 1.0, doc="gain applied to the problem's controller"),
        "delay": Param(float, 0.0, doc="delay (s) at which the peak sensitivity is computed"),
        "h_max": Param(float, None, doc="upper end (s) for the stability intervals (default: the problem's analysis.horizon)"),
    },
)
def task_margin(spec: dict) -> dict:
    """Delay margin, stability intervals and peak sensitivity of kappa * C for the problem's plant."""
    from ..analysis import delay_margin, peak_sensitivity, stability_intervals
    from ..lti import as_rational, series

    problem = _load_problem(spec)
    p = spec["params"]
    if getattr(problem, "controller", None) is None:
        raise SynthError(f"problem {problem.name!r} has no controller to analyse (task 'margin')")
    ctrl = as_rational(problem.controller, "controller").scaled(p["kappa"])
    loop = series(problem.plant, ctrl)
    dm = delay_margin(loop)
    ps = peak_sensitivity(loop, delay=p["delay"])
    figures: dict[str, Any] = {
        "delay_margin": float(dm.margin),
        "stable_at_zero": bool(dm.stable_at_zero),
        "unstable_poles_at_zero": int(dm.unstable_poles_at_zero),
        "crossings": len(dm.crossings),
        "peak_sensitivity": float(ps.peak),  # stored as null when infinite (unstable): see "stable"
        "stable": bool(ps.stable),
        "peak_frequency": float(ps.frequency),
    }
    horizon = p["h_max"] if p["h_max"] is not None else (getattr(problem, "analysis", None) or {}).get("horizon")
    if horizon is not None:
        ivs = stability_intervals(loop, float(horizon))
        figures["stability_intervals"] = [[float(iv.lower), float(iv.upper)] for iv in ivs.intervals]
    return {"figures": figures, "controller": _controller_dict(ctrl, getattr(problem, "ko", None))}


# The design task's parameters: the scalar fields of synth.design.DesignSettings, with their
# defaults there (None here: "not given", so DesignSettings decides).
_DESIGN_PARAM_KINDS = {
    "order": int, "structure": str, "max_sensitivity": float, "starts": int, "seed": int,
    "strictly_proper": bool, "time_limit": float, "start_time_limit": float, "max_rounds": int,
    "iteration_limit": int, "start_iteration_limit": int, "eps": float, "objective": str, "min_delay_margin": float,
}


# Scalar tuning goals a suite can grid over (keys of the [design.goals] table; the roll-off as
# its two numbers).
_DESIGN_GOAL_PARAMS = {
    "max_control_sensitivity": "goal: bound on ||C S||_inf",
    "max_complementary_sensitivity": "goal: bound on ||P C S||_inf",
    "max_controller_gain": "goal: bound on ||C||_inf",
    "max_controller_bandwidth": "goal: every controller pole in |s| <= this (rad/s)",
    "min_gain_margin": "goal: gain margin at the nominal delay",
    "min_phase_margin": "goal: phase margin (degrees) at the nominal delay",
    "nominal_delay": "goal: nominal delay (s) of the gain and phase margins",
    "min_decay_rate": "goal: every closed-loop root has Re s <= -this (rad/s)",
    "min_damping": "goal: every complex closed-loop root has damping >= this",
    "rolloff_frequency": "goal: |L| <= rolloff_gain above this frequency (rad/s)",
    "rolloff_gain": "goal: the roll-off bound on |L|",
}


def _design_params() -> dict[str, Param]:
    from ..design.settings import SETTING_DOCS, DesignSettings

    out = {k: Param(kind, None, doc=SETTING_DOCS[k]) for k, kind in _DESIGN_PARAM_KINDS.items()}
    out.update({k: Param(float, None, doc=doc) for k, doc in _DESIGN_GOAL_PARAMS.items()})
    # the seed's default is stated (it enters the run's inputs hash); its value is DesignSettings'
    out["seed"] = Param(int, DesignSettings().seed, doc=SETTING_DOCS["seed"])
    out["order"] = Param(int, None, required=True, doc=SETTING_DOCS["order"])
    out["time_limit"] = Param(float, None, doc=SETTING_DOCS["time_limit"] + "; results then depend on the CPU's speed")
    return out


@register_task(
    "design",
    needs_problem=True,
    params=_design_params(),
)
def task_design(spec: dict) -> dict:
    """Design a stable controller for the problem's plant with :func:`synth.design.design`."""
    try:
        from ..design import design
    except ImportError as exc:  # the engine is optional for the batch machinery
        raise SynthError(f"the design engine is not available: {exc}") from None
    from ..design.settings import DesignSettings

    problem = _load_problem(spec)
    # the task's parameters over the DesignSettings defaults (the problem's [design] table is not
    # read: a suite states its settings), validated before any work
    given = {k: v for k, v in spec["params"].items() if v is not None}
    goals = {k: given.pop(k) for k in list(given) if k in _DESIGN_GOAL_PARAMS}
    if "rolloff_frequency" in goals or "rolloff_gain" in goals:
        if not ("rolloff_frequency" in goals and "rolloff_gain" in goals):
            raise SynthError("task 'design': give both rolloff_frequency and rolloff_gain")
        goals["rolloff"] = {"frequency": goals.pop("rolloff_frequency"), "gain": goals.pop("rolloff_gain")}
    if goals:
        given["goals"] = goals
    settings = DesignSettings.from_mapping(given, source=problem.source, table="parameters of task 'design'")
    d = design(problem.plant, settings).to_dict()
    # timings are not figures: they live in the row's wall_time / cpu_time and differ between reruns
    skip = {"controller", "ko", "wall_time", "time", "elapsed", "cpu_time"}
    figures = {k: _num(v) for k, v in d.items()
               if k not in skip and (v is None or isinstance(v, (int, float, str, bool)) or hasattr(v, "item"))}
    if isinstance(d.get("starts"), list):
        figures["starts"] = len(d["starts"])
    for k, v in (d.get("figures") or {}).items():
        if isinstance(v, (int, float, bool)):
            figures[f"figure_{k}"] = _num(v)
    out: dict[str, Any] = {"figures": figures}
    ctrl = d.get("controller")
    if isinstance(ctrl, dict) and "num" in ctrl:
        out["controller"] = {"num": ctrl["num"], "den": ctrl["den"], "ko": float(d.get("ko", problem.ko))}
    return out


@register_task(
    "hmax",
    needs_problem=False,
    params={
        "z": Param(float, None, required=True, doc="right-half-plane zero of the paper's plant"),
        "level": Param(float, 1.0, doc="level L of gamma_h < L (the paper's numbers match 0.95)"),
        "p1": Param(float, DEFAULT_P1, doc="first unstable pole"),
        "p2": Param(float, DEFAULT_P2, doc="second unstable pole"),
        "method": Param(str, "exact", doc="synth.hinf.h_max method: exact, pade or convex"),
    },
)
def task_hmax(spec: dict) -> dict:
    """Largest delay h_max(level) of the paper's construction at zero z (:func:`synth.placement.hmax_at_zero`)."""
    try:
        from ..placement import hmax_at_zero
    except ImportError as exc:
        raise SynthError(f"synth.placement / synth.hinf is not available: {exc}") from None
    p = spec["params"]
    res = hmax_at_zero(p["z"], p["p1"], p["p2"], level=p["level"], method=p["method"])
    d = res.to_dict()
    figures = {k: _num(v) for k, v in d.items() if isinstance(v, (int, float, str, bool)) or hasattr(v, "item")}
    figures["h_max"] = float(res.h_max)
    return {"figures": figures}


# --------------------------------------------------------------------------- worker side

_VERSIONS: dict | None = None
_VERSION_PACKAGES = ("synth", "numpy", "scipy", "control", "slycot", "casadi", "cvxpy", "dask", "distributed")


def package_versions() -> dict:
    """Versions of Python and the packages that can change a result (cached per process)."""
    global _VERSIONS
    if _VERSIONS is None:
        from importlib import metadata

        out = {"python": sys.version.split()[0]}
        for name in _VERSION_PACKAGES:
            try:
                out[name] = metadata.version(name)
            except metadata.PackageNotFoundError:
                out[name] = None
        _VERSIONS = out
    return _VERSIONS


def _utcnow() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def _last_line(exc: BaseException) -> str:
    lines = traceback.format_exception_only(type(exc), exc)
    text = "".join(lines).strip().splitlines()
    return " ".join(text[-1].split()) if text else type(exc).__name__


def execute(spec: dict) -> dict:
    """Run one spec in a worker and return its result row (never raises for a task failure).

    Parameters
    ----------
    spec : dict
        A run spec from :func:`synth.batch.suite.expand`.

    Returns
    -------
    dict
        ``inputs_hash``, ``status`` (``"ok"`` or ``"error"``), ``error``,
        ``error_type``, ``figures``, ``controller``, ``wall_time``,
        ``cpu_time`` (seconds, this thread), ``started_at``, ``finished_at``
        (UTC ISO 8601), ``host``, ``pid``, ``versions``.
    """
    started = _utcnow()
    t0, c0 = time.perf_counter(), time.thread_time()
    status, error, error_type, result = "ok", None, None, {}
    try:
        info = TASKS.get(spec["task"])
        if info is None:
            raise SynthError(f"unknown task {spec['task']!r} (known: {', '.join(sorted(TASKS))})")
        result = info.func(spec) or {}
    except SynthError as exc:
        status, error, error_type = "error", " ".join(str(exc).split()), type(exc).__name__
    except Exception as exc:  # noqa: BLE001 - a run must become a row, not a crash
        status, error, error_type = "error", _last_line(exc), type(exc).__name__
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    return {
        "inputs_hash": spec["inputs_hash"],
        "status": status,
        "error": error,
        "error_type": error_type,
        "figures": result.get("figures", {}),
        "controller": result.get("controller"),
        "wall_time": wall,
        "cpu_time": cpu,
        "started_at": started,
        "finished_at": _utcnow(),
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "versions": package_versions(),
    }


def execute_chunk(specs: list[dict]) -> list[dict]:
    """Run several specs one after the other in a worker (one dispatch for many short runs).

    Parameters
    ----------
    specs : list of dict
        Run specs from :func:`synth.batch.suite.expand`.

    Returns
    -------
    list of dict
        The :func:`execute` row of each spec, in the same order; like
        :func:`execute` it never raises for a failing task.
    """
    return [execute(spec) for spec in specs]


def _watch_parent(parent_pid: int, interval: float = 0.5) -> None:
    while True:
        time.sleep(interval)
        if os.getppid() != parent_pid:
            os._exit(3)


def worker_init(preload: tuple[str, ...] = ()) -> None:
    """Initializer of the process-pool workers.

    Exits the worker when its parent dies (so a ``kill -9`` of ``synth batch``
    leaves no orphans) and imports the modules the tasks need once.
    """
    import signal

    # Ctrl-C is the parent's business: it stops dispatching and terminates the pool
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(os.getppid(),), daemon=True).start()
    import importlib

    for mod in preload:
        try:
            importlib.import_module(mod)
        except Exception:  # noqa: BLE001 - a missing optional module shows up in the row
            pass
