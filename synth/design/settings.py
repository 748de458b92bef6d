"""Every knob of the design engine, with its default, in one frozen object.

:class:`DesignSettings` is what :func:`synth.design.design`,
:func:`synth.pareto.pareto_sweep`, ``synth design``, ``synth pareto``, the
``[design]`` table of a problem file and the batch tasks ``design`` read their
settings from; nothing else states a default.  Values are validated on
construction (types, ranges, NaN and infinity refused, booleans must be
booleans), so a bad setting fails before any work with a message naming the
field.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

from ..errors import InvalidSystemError, ProblemFileError
from .goals import Goal, MaxSensitivity, goals_from_table, goals_to_table

__all__ = ["DesignSettings", "SETTING_DOCS", "STRUCTURES", "OBJECTIVE_NAMES", "MAX_STARTS", "MAX_ORDER"]

MAX_STARTS = 10_000
#: Values of ``DesignSettings.objective`` (see :mod:`synth.design.objective`).
OBJECTIVE_NAMES = ("delay_margin", "s", "ks", "t", "controller_gain")
MAX_ORDER = 12

#: IPOPT options of a warm-started trust-region round (``DesignSettings.ipopt_warm_start``):
#: move a start on its bounds (and the slacks of its active rows) at most 1e-4 into the
#: interior, and start the barrier there, decreasing monotonically.
WARM_START_IPOPT: dict[str, float | str] = {
    "bound_push": 1e-4, "bound_frac": 1e-4, "slack_bound_push": 1e-4, "slack_bound_frac": 1e-4,
    "mu_strategy": "monotone", "mu_init": 1e-4,
}

#: The controller parameterizations of :mod:`synth.design.parameterize`.
STRUCTURES = ("general", "paper", "pid", "leadlag")

#: One line per field (used by ``--help``-like listings and the batch task declaration).
SETTING_DOCS: dict[str, str] = {
    "order": "controller order (general, leadlag) or order of Co (paper); pid is always 2",
    "structure": "parameterization: general, paper, pid or leadlag",
    "max_sensitivity": "bound M on ||S||_inf at zero delay (none: unbounded); shortcut of the goal MaxSensitivity(M)",
    "goals": "tuning goals (synth.design.goals), or a [design.goals] table of them",
    "objective": "delay_margin (maximize it, default) or a norm to minimize: s, ks, t, controller_gain",
    "min_delay_margin": "required delay margin (s) when a norm is minimized",
    "objective_steps": "bisection steps of a minimized norm",
    "starts": "number of starts of the multistart",
    "seed": "seed of the random draws (a non-negative integer)",
    "strictly_proper": "strictly proper controller core",
    "time_limit": "CPU-time budget (s) of the whole design: its starts' CPU seconds summed in plan order (a cap)",
    "start_time_limit": "CPU-time budget (s) of one start, in the process running it (twice that for the homotopy start)",
    "wall_time_limit": "wall-time cap (s) of the whole design, a last resort (none: 4 x time_limit)",
    "iteration_limit": "IPOPT iterations of the whole design, summed over its starts in plan order (exactly reproducible)",
    "start_iteration_limit": "IPOPT iterations of one start (twice that for the homotopy start; exactly reproducible)",
    "max_rounds": "trust-region rounds per start (a budget independent of speed)",
    "eps": "roll-off time constant (s) of the paper's structure",
    "track_peaks": "track the local maxima of |S| as NLP variables (local reduction of the bound)",
    "peak_level": "track the peaks of |S| above this fraction of the bound",
    "guard_tau": "side guards where the phase would destabilize within guard_tau x margin",
    "cross_box": "relative box of a tracked crossover frequency per round",
    "stop_gain": "a start ends when the NLP predicts a relative gain below this (KKT point)",
    "track_extrema": "track the local extrema of |L| as NLP variables",
    "bound_safety": "relative safety margin on the bound inside the NLP",
    "penalty": "exact-penalty weight over the bound: margin in units of 1/w0 per unit of ln ||S||",
    "homotopy_ratio": "first bound of the homotopy start, relative to M",
    "homotopy_goal_ratio": "first upper bounds of the other goals in the homotopy start, relative to theirs",
    "homotopy_levels": "bounds on the homotopy's geometric path down to M (M included)",
    "homotopy_rounds": "trust-region rounds at each intermediate homotopy level",
    "continuation_homotopy": "run the homotopy in M also from a caller's seed that already meets every bound "
                             "(false: that seed's own start first, no homotopy)",
    "ipopt_max_iter": "IPOPT iterations per NLP solve",
    "ipopt_max_cpu_time": "IPOPT CPU-time cap (s) per NLP solve",
    "ipopt_tol": "IPOPT convergence tolerance",
    "ipopt_acceptable_tol": "IPOPT acceptable tolerance",
    "ipopt_acceptable_iter": "IPOPT acceptable iterations",
    "ipopt_options": "further IPOPT options passed through as is (names without the 'ipopt.' prefix)",
    "ipopt_warm_start": "start each trust-region round's NLP warm: IPOPT keeps the accepted point within 1e-4 "
                        "of its bounds and starts with a small barrier (default false: IPOPT's cold start)",
    "stop_on_convergence": "end the design when its starts agree (false: run every start within the budget)",
    "stop_tol": "relative margin improvement below which a start does not count as an improvement",
    "stop_patience": "converged starts in a row without improvement that end the design",
    "stop_agree": "converged starts reaching the best margin (within stop_tol) that end the design (0: off)",
    "stop_join": "relative parameter distance at which a start has joined an earlier start's optimum (0: off)",
    "hop_batch": "basin hops drawn per wave from the best point of the previous waves",
    "workers": "processes running the starts of a wave (results identical to workers = 1)",
    "loose_share": "with effort goals (||KS||, ||C||, roll-off, ||T||...): share of the budget for a first design "
                   "without them, whose optimum seeds the design (0: none)",
}


def _fail(name: str, expected: str, value: Any) -> InvalidSystemError:
    return InvalidSystemError(f"design setting {name!r} must be {expected}, got {value!r}")


def _int(name: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        # numpy integers are accepted; floats such as 2.9 or 3.0 are not
        if type(v).__module__ == "numpy" and hasattr(v, "dtype") and v.dtype.kind in "iu":
            v = int(v)
        else:
            raise _fail(name, f"an integer in {lo}..{hi}", v)
    if not lo <= v <= hi:
        raise _fail(name, f"an integer in {lo}..{hi}", v)
    return int(v)


def _float(name: str, v: Any, *, lo: float = -math.inf, hi: float = math.inf, open_lo: bool = True) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        if not (type(v).__module__ == "numpy" and hasattr(v, "dtype") and v.dtype.kind in "iuf"):
            raise _fail(name, "a finite number", v)
    f = float(v)
    if not math.isfinite(f):
        raise _fail(name, "a finite number", v)
    if (f <= lo if open_lo else f < lo) or f > hi:
        rng = f"{'>' if open_lo else '>='} {lo:g}" + (f" and <= {hi:g}" if math.isfinite(hi) else "")
        raise _fail(name, f"a finite number {rng}", v)
    return f


def _bool(name: str, v: Any) -> bool:
    if not isinstance(v, bool):
        if type(v).__module__ == "numpy" and hasattr(v, "dtype") and v.dtype.kind == "b":
            return bool(v)
        raise _fail(name, "true or false (a boolean)", v)
    return v


@dataclass(frozen=True, kw_only=True)
class DesignSettings:
    """Settings of one design (and of each point of a Pareto sweep).

    Parameters
    ----------
    order : int
        Controller order (``general``, ``leadlag``) or order of ``Co``
        (``paper``); ``pid`` is always order 2.  Default 3.
    structure : {"general", "paper", "pid", "leadlag"}
        Parameterization, see :mod:`synth.design.parameterize`.
    max_sensitivity : float or None
        Bound ``M`` on ``||S||_inf`` at zero delay; ``None`` for none.  A
        shortcut of the goal ``MaxSensitivity(M)`` (the tighter one counts
        when both are given).
    goals : tuple of Goal or mapping
        Tuning goals of :mod:`synth.design.goals` every result must meet
        exactly, or a ``[design.goals]`` table of them
        (:func:`synth.design.goals.goals_from_table`).
    objective : {"delay_margin", "s", "ks", "t", "controller_gain"}
        Maximize the delay margin (default), or minimize that norm subject to
        ``min_delay_margin`` (:func:`synth.design.objective.minimize_norm`).
    min_delay_margin : float or None
        The required delay margin (s) of a minimized norm.
    objective_steps : int
        Bisection steps (designs after the first) of a minimized norm.
    starts : int
        Number of starts (default 6; the same for designs and Pareto points).
    seed : int
        Seed of the random draws (non-negative).
    strictly_proper : bool
        Strictly proper controller core.
    time_limit : float
        CPU-time budget (s) of the whole design: a cap, not a target.  The
        CPU seconds of the starts (``time.process_time`` in the process that
        runs each, its starting point included) are summed in plan order, and
        no start begins once they reach it, so the count is the same with any
        number of workers and does not depend on the machine's load.
    start_time_limit : float
        CPU-time budget (s) of one start, checked between trust-region rounds
        (twice that for the homotopy start; at most what the design has left
        before the start's wave).  A CPU budget is independent of the load but
        not bit-exact: a run whose result is decided by a binding CPU budget
        can end a round earlier or later on another run; ``max_rounds`` is the
        budget that is exactly reproducible.
    wall_time_limit : float or None
        Wall-time cap (s) of the whole design, a last resort against an
        overloaded machine (``None``, the default: four times ``time_limit``;
        see :attr:`wall_cap`).  Results depend on the load only when it binds
        (``stop_reason = "wall-time cap"``).
    iteration_limit : int or None
        Budget of the whole design in IPOPT iterations, summed over its starts
        in plan order (default 7500; ``None``: none).  The budget that decides
        results: it is exactly reproducible (the same on a loaded and an idle
        machine, with any number of workers).  The CPU budgets above (defaults
        120 s and 40 s) are caps set to bind after it on this project's
        2-core reference machine, where an iteration of a third-order design
        costs about 5 to 10 ms of CPU (7500 iterations: 40 to 75 s; the more the
        machine is loaded, the more an iteration costs).
    start_iteration_limit : int or None
        Budget of one start in IPOPT iterations, checked between trust-region
        rounds (twice that for the homotopy start; default 2500; ``None``: none).
    max_rounds : int
        Trust-region rounds per start.
    eps : float
        Roll-off time constant (s) of the paper's structure.
    track_peaks, track_extrema : bool
        Track the local maxima of ``|S|`` / the local extrema of ``|L|`` as
        variables of the NLP (see :mod:`synth.design`).
    peak_level : float
        Peaks of ``|S|`` above ``peak_level * M`` are tracked.
    guard_tau : float
        Side guards where the phase would destabilize within ``guard_tau``
        times the current margin.
    cross_box : float
        Relative box of a tracked crossover frequency per round.
    stop_gain : float
        A start ends when the NLP, from a point meeting the bound, predicts a
        relative gain below this (a KKT point at the exact figures).
    bound_safety : float
        Relative safety margin on the bound inside the NLP.
    penalty : float
        Exact-penalty weight over the bound, per unit of ``ln ||S||``, in the
        engine's normalized time (units of ``1 / w0``, ``w0`` the plant's
        characteristic frequency, so the merit does not depend on the time
        unit).  The default 7.8 is 3 s for the paper's plant (``w0 = 2.596``
        rad/s): above the trade-off slope ``d margin / d ln M`` there (about
        0.3 s), so a step that buys feasibility with margin is accepted.
    homotopy_ratio, homotopy_levels, homotopy_rounds : float, int, int
        The homotopy start: first bound ``homotopy_ratio * M``, tightened
        geometrically to ``M`` in ``homotopy_levels`` bounds, with
        ``homotopy_rounds`` rounds at each intermediate one.
    homotopy_goal_ratio : float
        The homotopy start's first upper bounds of the other goals (``||KS||``,
        ``||T||``, ``||C||``, roll-off, weighted), relative to theirs; they
        tighten on the same geometric path.
    continuation_homotopy : bool
        Whether the homotopy start runs when the best seed is a caller's seed
        (``extra_seeds``: a warm start, such as the previous point of a Pareto
        sweep) that already meets the bound and every goal (default ``True``);
        ``False``: that seed's own start comes first and the homotopy is not run.
    ipopt_max_iter, ipopt_max_cpu_time, ipopt_tol, ipopt_acceptable_tol, ipopt_acceptable_iter
        IPOPT options of every NLP solve.
    ipopt_options : mapping
        Further IPOPT options passed through as is (``{"linear_solver": "mumps"}``).
    ipopt_warm_start : bool
        Start the NLP of each trust-region round warm (default ``False``).
        A round starts at the last accepted point, which often has
        parameters on their bounds (a controller pole at the edge of its
        box at an all-pass-like optimum).  IPOPT's cold start moves such a
        variable 1 % into the interior and starts with the barrier parameter
        0.1, which breaks the closed-loop pole equalities (primal
        infeasibility near 1 at the first iterate) and costs tens of
        iterations to return.  The warm start (:data:`WARM_START_IPOPT`: a
        move of at most ``1e-4``, a monotone barrier from ``1e-4``) needs
        4,951 -> 2,866 IPOPT iterations on the homotopy start of the order-3
        ``||S|| <= 20`` design; over 15 whole designs (``DesignSettings``
        defaults, ``benchmarks/bench_warm_start.py``) 11 % less CPU, the
        same margins within 1e-5 s in 11 of them, higher in one and lower in
        three (by up to 0.0017 s); but it changes the path of every start, and a start
        near a supremum at the edge of the box can end far lower (the
        first-order design of ``1/(s - 1)``: 0.25 s instead of 1.89 s), so
        it is not the default.  Phase-one solves keep the cold start;
        ``ipopt_options`` override both.
    stop_on_convergence : bool
        End the design when its starts agree: ``stop_patience`` locally
        converged starts in a row (KKT point or collapsed trust region) have
        not raised the best margin meeting the bound by more than ``stop_tol``
        (relative).  The budgets stay caps.  ``False``: every start runs.
    stop_tol : float
        Relative tolerance of the stopping rule (default ``1e-4``).
    stop_patience : int
        Starts of the stopping rule (default 2).
    stop_agree : int
        Second stopping rule: the design also ends when this many locally
        converged starts (KKT point or collapsed trust region) have reached
        the best margin meeting the bound within ``stop_tol`` (default 2, the
        best start itself included: its optimum found twice, e.g. by the
        homotopy and by the plain seed); ``0`` turns it off.
        ``stop_reason`` names the rule that ended the design.
    stop_join : float
        A start whose accepted point meets the bound, is within ``stop_tol``
        of the margin of an earlier start's locally converged optimum and
        within this relative distance of its parameters (every parameter,
        ``|x - x*| <= stop_join (1 + |x*|)``) has joined that optimum: it ends
        there as converged (it would polish the same point) and counts for
        ``stop_agree`` (default ``1e-2``; ``0`` turns it off; only with
        ``stop_on_convergence``).  Merged in plan order, so the result is the
        same with any number of workers.
    hop_batch : int
        Basin hops per wave: each wave perturbs the best point of the waves
        before it (the structured starts form the first wave).
    workers : int
        Processes running the starts of a wave; the merge is in plan order and
        the budgets are CPU seconds fixed before each wave, so the result is
        the serial one (unless a CPU budget binds mid-start or the wall cap binds).
    loose_share : float
        With upper goals other than ``||S||`` (effort, roll-off, ``||T||``,
        weighted, bandwidth): the share of ``time_limit`` and of the starts
        given to a first design without them, whose verified optimum is
        turned into seeds meeting them (its fastest poles moved down,
        :mod:`synth.design.goal_seeds`); ``0`` skips it.

    Raises
    ------
    InvalidSystemError
        On a value of the wrong type or out of range (the message names the field).
    """

    order: int = 3
    structure: str = "general"
    max_sensitivity: float | None = None
    goals: tuple = ()
    objective: str = "delay_margin"
    min_delay_margin: float | None = None
    objective_steps: int = 6
    starts: int = 6
    seed: int = 0
    strictly_proper: bool = False
    time_limit: float = 120.0
    start_time_limit: float = 40.0
    wall_time_limit: float | None = None
    iteration_limit: int | None = 7500
    start_iteration_limit: int | None = 2500
    max_rounds: int = 150
    eps: float = 1e-3
    track_peaks: bool = True
    track_extrema: bool = True
    peak_level: float = 0.5
    guard_tau: float = 2.0
    cross_box: float = 0.15
    stop_gain: float = 1e-6
    bound_safety: float = 1e-5
    penalty: float = 7.8
    homotopy_ratio: float = 1.6
    homotopy_levels: int = 5
    homotopy_rounds: int = 12
    homotopy_goal_ratio: float = 10.0
    continuation_homotopy: bool = True
    ipopt_max_iter: int = 200
    ipopt_max_cpu_time: float = 30.0
    ipopt_tol: float = 1e-9
    ipopt_acceptable_tol: float = 1e-6
    ipopt_acceptable_iter: int = 8
    ipopt_options: Mapping[str, Any] = field(default_factory=dict)
    ipopt_warm_start: bool = False
    stop_on_convergence: bool = True
    stop_tol: float = 1e-4
    stop_patience: int = 2
    stop_agree: int = 2
    stop_join: float = 1e-2
    hop_batch: int = 2
    workers: int = 1
    loose_share: float = 0.4

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "order", _int("order", self.order, 0, MAX_ORDER))
        if not isinstance(self.structure, str) or self.structure not in STRUCTURES:
            raise _fail("structure", "one of " + ", ".join(STRUCTURES), self.structure)
        if self.max_sensitivity is not None:
            s(self, "max_sensitivity", _float("max_sensitivity", self.max_sensitivity, lo=0.0))
        goals = self.goals
        if isinstance(goals, Mapping):
            goals = goals_from_table(goals)
        elif isinstance(goals, Goal):
            goals = (goals,)
        if isinstance(goals, (str, bytes)) or not isinstance(goals, (tuple, list)) or not all(
                isinstance(g, Goal) for g in goals):
            raise _fail("goals", "a sequence of goals (synth.design.goals) or a table of them", goals)
        s(self, "goals", tuple(goals))
        if not isinstance(self.objective, str) or self.objective not in OBJECTIVE_NAMES:
            raise _fail("objective", "one of " + ", ".join(OBJECTIVE_NAMES), self.objective)
        if self.min_delay_margin is not None:
            s(self, "min_delay_margin", _float("min_delay_margin", self.min_delay_margin, lo=0.0))
        if self.objective != "delay_margin" and self.min_delay_margin is None:
            raise _fail("min_delay_margin", f"a positive number (s) when minimizing {self.objective!r}", None)
        s(self, "objective_steps", _int("objective_steps", self.objective_steps, 0, 100))
        s(self, "starts", _int("starts", self.starts, 1, MAX_STARTS))
        s(self, "seed", _int("seed", self.seed, 0, 2 ** 63 - 1))
        s(self, "strictly_proper", _bool("strictly_proper", self.strictly_proper))
        s(self, "time_limit", _float("time_limit", self.time_limit, lo=0.0))
        s(self, "start_time_limit", _float("start_time_limit", self.start_time_limit, lo=0.0))
        if self.wall_time_limit is not None:
            s(self, "wall_time_limit", _float("wall_time_limit", self.wall_time_limit, lo=0.0))
        for name in ("iteration_limit", "start_iteration_limit"):
            if getattr(self, name) is not None:
                s(self, name, _int(name, getattr(self, name), 1, 10 ** 9))
        s(self, "max_rounds", _int("max_rounds", self.max_rounds, 1, 100_000))
        s(self, "eps", _float("eps", self.eps, lo=0.0))
        s(self, "track_peaks", _bool("track_peaks", self.track_peaks))
        s(self, "track_extrema", _bool("track_extrema", self.track_extrema))
        s(self, "peak_level", _float("peak_level", self.peak_level, lo=0.0, hi=1.0))
        s(self, "guard_tau", _float("guard_tau", self.guard_tau, lo=0.0, open_lo=False))
        s(self, "cross_box", _float("cross_box", self.cross_box, lo=0.0))
        s(self, "stop_gain", _float("stop_gain", self.stop_gain, lo=0.0, open_lo=False))
        s(self, "bound_safety", _float("bound_safety", self.bound_safety, lo=0.0, hi=0.5, open_lo=False))
        s(self, "penalty", _float("penalty", self.penalty, lo=0.0))
        s(self, "homotopy_ratio", _float("homotopy_ratio", self.homotopy_ratio, lo=1.0, open_lo=False))
        s(self, "homotopy_goal_ratio", _float("homotopy_goal_ratio", self.homotopy_goal_ratio, lo=1.0, open_lo=False))
        s(self, "homotopy_levels", _int("homotopy_levels", self.homotopy_levels, 1, 100))
        s(self, "homotopy_rounds", _int("homotopy_rounds", self.homotopy_rounds, 1, 100_000))
        s(self, "ipopt_max_iter", _int("ipopt_max_iter", self.ipopt_max_iter, 1, 1_000_000))
        s(self, "ipopt_max_cpu_time", _float("ipopt_max_cpu_time", self.ipopt_max_cpu_time, lo=0.0))
        s(self, "ipopt_tol", _float("ipopt_tol", self.ipopt_tol, lo=0.0))
        s(self, "ipopt_acceptable_tol", _float("ipopt_acceptable_tol", self.ipopt_acceptable_tol, lo=0.0))
        s(self, "ipopt_acceptable_iter", _int("ipopt_acceptable_iter", self.ipopt_acceptable_iter, 0, 1_000_000))
        s(self, "ipopt_warm_start", _bool("ipopt_warm_start", self.ipopt_warm_start))
        s(self, "stop_on_convergence", _bool("stop_on_convergence", self.stop_on_convergence))
        s(self, "continuation_homotopy", _bool("continuation_homotopy", self.continuation_homotopy))
        s(self, "stop_tol", _float("stop_tol", self.stop_tol, lo=0.0, open_lo=False))
        s(self, "stop_patience", _int("stop_patience", self.stop_patience, 1, MAX_STARTS))
        s(self, "stop_agree", _int("stop_agree", self.stop_agree, 0, MAX_STARTS))
        s(self, "stop_join", _float("stop_join", self.stop_join, lo=0.0, open_lo=False))
        s(self, "hop_batch", _int("hop_batch", self.hop_batch, 1, MAX_STARTS))
        s(self, "workers", _int("workers", self.workers, 1, 256))
        s(self, "loose_share", _float("loose_share", self.loose_share, lo=0.0, hi=0.9, open_lo=False))
        opts = self.ipopt_options
        if not isinstance(opts, Mapping):
            raise _fail("ipopt_options", "a table of IPOPT options", opts)
        clean = {}
        for k, v in opts.items():
            if not isinstance(k, str) or not k:
                raise _fail("ipopt_options", "a table with option names as keys", opts)
            if isinstance(v, float) and not math.isfinite(v):
                raise _fail(f"ipopt_options.{k}", "a finite number or a string", v)
            if not isinstance(v, (str, int, float)) or isinstance(v, bool):
                raise _fail(f"ipopt_options.{k}", "a number or a string", v)
            clean[k.removeprefix("ipopt.")] = v
        s(self, "ipopt_options", clean)

    # -- construction ---------------------------------------------------------
    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of every setting, in declaration order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, source: str | None = None,
                     base: "DesignSettings | None" = None, table: str = "[design]") -> "DesignSettings":
        """Settings from a table (a problem file's ``[design]``, batch task parameters).

        Parameters
        ----------
        data : mapping
            Setting names to values; every key must be a field of this class.
        source : str, optional
            Where the table comes from (a file name); errors then are
            :class:`~synth.errors.ProblemFileError` prefixed with it.
        base : DesignSettings, optional
            Settings the table overrides (default: the defaults).
        table : str
            What to call the table in messages after ``source`` (default ``"[design]"``).

        Returns
        -------
        DesignSettings

        Raises
        ------
        InvalidSystemError, ProblemFileError
            On an unknown key (named, with the allowed ones) or a bad value.
        """
        if not isinstance(data, Mapping):
            msg = f"design settings must be a table, got {type(data).__name__}"
            raise ProblemFileError(f"{source}: {msg}") if source else InvalidSystemError(msg)
        names = cls.field_names()
        unknown = sorted(set(data) - set(names))
        if unknown:
            msg = (f"unknown design setting(s) {', '.join(map(repr, unknown))}; "
                   f"allowed: {', '.join(names)}")
            raise ProblemFileError(f"{source}: {table}: {msg}") if source else InvalidSystemError(msg)
        try:
            return dataclasses.replace(base if base is not None else cls(), **dict(data))
        except InvalidSystemError as exc:
            if source:
                raise ProblemFileError(f"{source}: {table}: {exc}") from None
            raise

    def replace(self, **changes: Any) -> "DesignSettings":
        """A copy with ``changes`` applied (validated; unknown names raise).

        Parameters
        ----------
        **changes
            Setting names and their new values.

        Returns
        -------
        DesignSettings
        """
        return self.from_mapping(changes, base=self)

    def to_dict(self) -> dict:
        """Every setting as a plain dict (``ipopt_options`` as a dict, ``goals`` as their table)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["ipopt_options"] = dict(self.ipopt_options)
        out["goals"] = goals_to_table(self.goals)
        return out

    @property
    def wall_cap(self) -> float:
        """The wall-time cap (s) of a design: ``wall_time_limit``, or four times ``time_limit``."""
        return self.wall_time_limit if self.wall_time_limit is not None else 4.0 * self.time_limit

    @property
    def all_goals(self) -> tuple[Goal, ...]:
        """Every goal, ``MaxSensitivity(max_sensitivity)`` first when the shortcut is set."""
        extra = () if self.max_sensitivity is None else (MaxSensitivity(self.max_sensitivity),)
        return extra + tuple(self.goals)

    @property
    def sensitivity_bound(self) -> float | None:
        """The tightest bound on ``||S||_inf`` over the shortcut and the goals (``None``: none)."""
        ms = [g.limit for g in self.all_goals if isinstance(g, MaxSensitivity)]
        return min(ms) if ms else None

    @property
    def other_goals(self) -> tuple[Goal, ...]:
        """The goals other than the bounds on ``||S||_inf``."""
        return tuple(g for g in self.goals if not isinstance(g, MaxSensitivity))

    def ipopt(self, warm: bool = False) -> dict:
        """The IPOPT options of an NLP solve (CasADi ``ipopt.`` prefixed names).

        Parameters
        ----------
        warm : bool
            The options of a solve from an accepted point (a trust-region
            round): with ``ipopt_warm_start`` they include
            :data:`WARM_START_IPOPT`.

        Returns
        -------
        dict
        """
        opts = {
            "max_iter": self.ipopt_max_iter,
            "max_cpu_time": self.ipopt_max_cpu_time,
            "tol": self.ipopt_tol,
            "acceptable_tol": self.ipopt_acceptable_tol,
            "acceptable_iter": self.ipopt_acceptable_iter,
        }
        if warm and self.ipopt_warm_start:
            opts.update(WARM_START_IPOPT)
        opts.update(self.ipopt_options)
        return {f"ipopt.{k}": v for k, v in opts.items()}
