"""The multistart as a solver object; :func:`synth.design.design` is a thin wrapper around it.

Shaped like scipy's ``differential_evolution`` around its solver class: the
constructor converts and checks the inputs once (plant validated once, parity
interlacing, the Nevanlinna-Pick floor, the normalization to the plant's
characteristic frequency, the parameterization, the seeds), :meth:`plan`
lists the structured starts, :meth:`run_start` runs one start and
:meth:`solve` schedules them and verifies the result.

Start statuses (``StartRecord.status``)
---------------------------------------
``"ok"``
    the start ended at a stabilizing point meeting the bound;
``"bound not met"``
    stabilizing, but over the bound;
``"unstable"``
    no stabilizing point;
``"no start point"``
    no stabilizing starting point was found (a hop or random start);
``"error"``
    the start raised (``StartRecord.error`` says what); the other starts and the
    best verified controller so far are kept.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import control
import numpy as np

from ..core.serialize import controller_dict, norm
from ..core.display import Display
from ..core.status import DesignStatus
from ..errors import InfeasibleError, InvalidSystemError, NotStronglyStabilizableError, SynthError
from ..lti import Rational, SystemLike, as_rational
from ..plants import parity_interlacing
from ..plantset import PlantSet
from ..sensitivity_bound import min_sensitivity
from ..limits import CeilingResult
from .ceiling import ceiling_ratio, design_ceiling
from .local import Evaluation, LocalProblem, TrajectoryPoint
from .parameterize import Parameterization, characteristic_frequency, make_parameterization
from .scaling import coefficient_lists, structural_rational, time_scaled
from .seeds import paper_seeds, reduction_seeds
from .settings import DesignSettings
from .feasibility import check_goal_floors
from .goals import goals_to_table
from .goal_seeds import CONTINUATION_SEED, continuation_first, goal_seeds, has_effort_goals, seed_sources
from .verify import LoopFigureSet, Verification, verify_controller

__all__ = ["DesignResult", "StartRecord", "StartSpec", "MultiStartSolver", "START_STATUSES"]

#: Seeds stabilizing the nominal plant only that a set design tries to make stabilizing on the set.
SET_STABILIZED_SEEDS = 3

START_STATUSES = ("ok", "bound not met", "unstable", "no start point", "error")

#: Errors one start may raise without ending the design: synth's own, and the numerical
#: failures of LAPACK, CasADi/IPOPT (RuntimeError) and floating point.
START_ERRORS = (SynthError, np.linalg.LinAlgError, RuntimeError, FloatingPointError, ZeroDivisionError,
                OverflowError)


@dataclass(frozen=True, kw_only=True)
class StartRecord:
    """One start of the multistart: where it came from and what it reached (exact figures, seconds).

    Attributes
    ----------
    seed : str
        Name of the start (its seed and kind).
    status : str
        One of :data:`START_STATUSES`.
    delay_margin, peak_sensitivity : float
        Exact figures of the point the start ended at (s, and ``||S||_inf``).
    rounds, iterations : int
        Trust-region rounds and IPOPT iterations.
    time : float
        Wall time of the start (s).
    cpu_time : float
        CPU time of the start (s, in the process that ran it, its starting
        point included): what the budgets count.
    kkt : bool
        The start ended at a KKT point of its NLP.
    error : str
        The exception of a start with status ``"error"`` ("" otherwise).
    joined : str
        The earlier start whose optimum this start reached and ended at
        (``"start 1"``...; ``""``: none; see ``DesignSettings.stop_join``).
    """

    seed: str
    status: str
    delay_margin: float
    peak_sensitivity: float
    rounds: int
    iterations: int
    time: float
    cpu_time: float = 0.0
    kkt: bool = False
    error: str = ""
    joined: str = ""

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True, kw_only=True)
class DesignResult(Display):
    """Outcome of :func:`synth.design.design`.

    Attributes
    ----------
    controller : control.TransferFunction or None
        Best verified controller (the best candidate if none verified, ``None``
        if no start produced a stabilizing controller).
    status : DesignStatus
        ``VERIFIED`` (every exact check passed), ``UNVERIFIED`` (a candidate
        that failed a check, see ``reason``) or ``FAILED``.
    reason : str
        Why not verified ("" when verified).
    structure : str
        The parameterization.
    order : int
        The controller's order.
    settings : DesignSettings
        The settings of the design.
    sensitivity_floor : float
        Nevanlinna-Pick lower bound of ``||S||_inf`` for this plant.
    ko : float
        The plant's high-frequency gain factor (leading numerator coefficient
        over leading denominator coefficient), stored beside the controller.
    frequency_scale : float
        The characteristic frequency ``w0`` (rad/s) the engine normalized by.
    seeds : tuple of str
        Names of the starts planned.
    best_seed : str
        The start of the returned controller.
    starts : tuple of StartRecord
    verification : Verification or None
        The exact checks of the returned controller.
    stats : dict
        Solver statistics: NLP solves, IPOPT iterations, starts run, number
        of parameters, ``time_to_best`` (wall s from the call to the end of
        the start that produced the returned controller), ``cpu_to_best``
        (the starts' CPU s up to that start), ``cpu_time`` (the starts' CPU
        s in all) and ``seed_notes`` (seeds that could not be built, and why).
    wall_time : float
        Seconds.
    stop_reason : str
        Why the multistart ended: ``"converged: N starts agree"`` or
        ``"converged: N starts without improvement"`` (the stopping rules of
        :class:`DesignSettings`), ``"starts exhausted"``, ``"iteration budget"``,
        ``"CPU budget"``
        (``settings.time_limit`` CPU seconds used by the starts) or
        ``"wall-time cap"`` (``settings.wall_cap``, a last resort).
    plant_verifications : tuple of Verification
        Over a plant set, the exact checks on every plant in the set's order
        (``verification`` is then the one with the smallest margin, so
        ``delay_margin`` is the worst case); empty for one plant.
    ceiling : CeilingResult or None
        The certified delay-margin ceiling of the plant under the design's
        bound (:func:`synth.limits.delay_margin_ceiling`); ``None`` for a plant
        outside its hypotheses.
    """

    _headline = (("delay_margin", "s"), "peak_sensitivity", "status", "order", "structure", "stop_reason")

    controller: control.TransferFunction | None
    status: DesignStatus
    reason: str
    structure: str
    order: int
    settings: DesignSettings
    sensitivity_floor: float
    ko: float
    frequency_scale: float
    seeds: tuple
    best_seed: str
    starts: tuple
    verification: Verification | None
    stats: dict
    wall_time: float
    stop_reason: str = ""
    plant_verifications: tuple = ()
    ceiling: CeilingResult | None = None

    @property
    def ceiling_ratio(self) -> float:
        """``delay_margin / ceiling`` (NaN without a ceiling)."""
        return ceiling_ratio(self.delay_margin, self.ceiling)

    @property
    def delay_margin(self) -> float:
        """Exact delay margin (s) of the controller (0 without one); over a plant set the worst case."""
        return self.verification.delay_margin if self.verification is not None else 0.0

    @property
    def peak_sensitivity(self) -> float:
        """Exact ``||S||_inf`` of the controller (inf without one); over a plant set the worst case."""
        if self.plant_verifications:
            return max(v.peak_sensitivity for v in self.plant_verifications)
        return self.verification.peak_sensitivity if self.verification is not None else math.inf

    @property
    def max_sensitivity(self) -> float | None:
        """The bound on ``||S||_inf`` imposed (``settings.sensitivity_bound``)."""
        return self.settings.sensitivity_bound

    @property
    def figures(self) -> LoopFigureSet | None:
        """Every exact figure of the loop and the check of every goal (``verification.figures``)."""
        return self.verification.figures if self.verification is not None else None

    def to_dict(self) -> dict:
        # the JSON schema (docs/json.md): controller {num, den, ko}; ||S|| null when infinite,
        # ``stable``: the closed loop of the returned controller is stable without delay
        ctrl = controller_dict(coefficient_lists(self.controller), self.ko) if self.controller is not None else None
        return {
            "status": self.status,
            "reason": self.reason,
            "controller": ctrl,
            "ko": self.ko,
            "delay_margin": self.delay_margin,
            "peak_sensitivity": norm(self.peak_sensitivity),
            "stable": bool(self.verification is not None and self.verification.stable_at_zero),
            "structure": self.structure,
            "order": self.order,
            "max_sensitivity": self.max_sensitivity,
            "sensitivity_floor": self.sensitivity_floor,
            "frequency_scale": self.frequency_scale,
            "seeds": list(self.seeds),
            "best_seed": self.best_seed,
            "starts": [s.to_dict() for s in self.starts],
            "verification": self.verification.to_dict() if self.verification is not None else None,
            "figures": self.figures.to_dict() if self.figures is not None else None,
            "goals": goals_to_table(self.settings.all_goals),
            "settings": self.settings.to_dict(),
            "stats": dict(self.stats),
            "stop_reason": self.stop_reason,
            "wall_time": self.wall_time,
            "plant_verifications": [v.to_dict() for v in self.plant_verifications],
            "ceiling": self.ceiling.to_dict() if self.ceiling is not None else None,
            "ceiling_ratio": self.ceiling_ratio,
        }


@dataclass(frozen=True, kw_only=True)
class StartSpec:
    """A start of the plan.

    Attributes
    ----------
    kind : str
        ``"seed"``, ``"homotopy"`` (in ``M``), ``"set homotopy"`` (growing a
        plant set from its nominal plant) or ``"hop"``.
    index : int
        Its seed (index into the seed list of its kind).
    """

    kind: str
    index: int = 0


@dataclass(frozen=True, kw_only=True)
class _Outcome:
    name: str
    start: Evaluation | None
    best: Evaluation | None
    rounds: int = 0
    nlp_solves: int = 0
    iterations: int = 0
    kkt: bool = False
    error: str = ""
    trajectory: tuple = ()  # TrajectoryPoint, counts from the start of the start
    joined: str = ""


def _offset(traj, rounds: int, solves: int, iters: int) -> tuple:
    """A run's trajectory with the counts of the levels before it added."""
    return tuple(TrajectoryPoint(best=t.best, rounds=t.rounds + rounds, nlp_solves=t.nlp_solves + solves,
                                 iterations=t.iterations + iters, cpu=t.cpu) for t in traj)


@functools.lru_cache(maxsize=32)
def _floor(num: tuple, den: tuple):
    """The Nevanlinna-Pick floor and controller of a normalized plant, memoized per process
    (every point of a Pareto sweep needs the same one)."""
    return min_sensitivity(Rational(np.array(num), np.array(den)), rtol=0.01)


@functools.lru_cache(maxsize=256)
def _floor_bound(num: tuple, den: tuple) -> float:
    """The Nevanlinna-Pick floor alone (no controller) of a normalized plant, memoized."""
    return float(min_sensitivity(Rational(np.array(num), np.array(den)), rtol=0.01, build_controller=False).bound)


def _to_normalized(C: SystemLike, w0: float, name: str) -> Rational:
    r = as_rational(C, name)
    return time_scaled(structural_rational(r.num, r.den), w0)


def plants_of(plant) -> tuple[bool, list, list | None]:
    """``(is a set, plants, labels)`` of a design's plant argument.

    A :class:`synth.plantset.PlantSet`, a problem with a ``plant_set``, or a
    list/tuple whose entries are all systems (``control`` LTI objects or
    :class:`~synth.lti.Rational`) is a plant set; anything else (a
    ``(num, den)`` pair included) is one plant.

    Parameters
    ----------
    plant : object
        What the caller passed as ``plant``.
    """
    if getattr(plant, "plant_set", None) is not None:
        plant = plant.plant_set
    if isinstance(plant, PlantSet):
        return True, list(plant.plants), [m.label for m in plant.members]
    if isinstance(plant, (list, tuple)) and (
            not plant or all(isinstance(p, (control.LTI, Rational)) for p in plant)):
        return True, list(plant), None
    if getattr(plant, "plant", None) is not None and hasattr(plant, "family"):
        return False, [plant.plant], None  # a problem without a plant set
    return False, [plant], None


class MultiStartSolver:
    """Maximize the delay margin of a stable controller by a multistart of local NLP runs.

    Parameters
    ----------
    plant : SystemLike or plant set
        The plant ``P`` (unity negative feedback, loop ``P C e^{-hs}``); validated once here.
        A plant set (see :func:`plants_of`) makes one NLP block per plant: the
        merit is the worst case over the set, the bound holds on every plant,
        the result is verified on every plant.
    settings : DesignSettings
        Every knob of the design.
    extra_seeds : sequence of (name, controller)
        More seed controllers (stable; mapped into the parameterization).
    progress : callable, optional
        ``progress(message)`` for one line per start.
    labels : sequence of str, optional
        Names of the plants of a set (in messages and ``DesignResult.reason``).

    Raises
    ------
    NotStronglyStabilizableError
        When the plant violates parity interlacing (no stable controller stabilizes it).
    InfeasibleError
        When ``max_sensitivity`` is at or below the Nevanlinna-Pick bound, or
        a goal is below its floor for every stabilizing controller
        (:func:`synth.design.feasibility.check_goal_floors`).
    InvalidSystemError
        For a bad plant, order or structure.
    """

    def __init__(self, plant: SystemLike | Sequence[SystemLike], settings: DesignSettings, *, extra_seeds=(),
                 progress: Callable[[str], None] | None = None, labels: Sequence[str] | None = None):
        self.t_start = time.perf_counter()
        self.settings = settings
        self.say = progress or (lambda msg: None)
        self.plant_input = plant
        several, raw, set_labels = plants_of(plant)
        if labels is None:
            labels = set_labels
        self.labels = labels
        if not raw:
            raise InvalidSystemError("a design needs at least one plant (got an empty plant set)")
        names = list(labels) if labels is not None else [f"plant {i + 1}" for i in range(len(raw))]
        if len(names) != len(raw):
            raise InvalidSystemError(f"{len(names)} labels for {len(raw)} plants")
        self.plant_labels = tuple(names) if several else ("plant",)
        self.plants = tuple(as_rational(p, "plant" if not several else f"plant {n!r}") for p, n in zip(raw, names))
        P = self.plants[0]
        self.plant = P
        for Pi, name in zip(self.plants, names):
            pip = parity_interlacing(Pi)
            if not pip.holds:
                raise NotStronglyStabilizableError(pip.reason if not several else f"{name}: {pip.reason}")
        M = settings.sensitivity_bound
        self.bound = M
        self.goals = settings.other_goals
        for Pi in self.plants:
            check_goal_floors(Pi, self.goals)
        # the engine works in sigma = s / w0 (w0 of the nominal plant, the first): grids, bounds
        # and tolerances become unit-free
        self.w0 = characteristic_frequency(P)
        self.Pns = tuple(time_scaled(structural_rational(Pi.num, Pi.den), self.w0) for Pi in self.plants)
        self.Pn = self.Pns[0]
        self.nps = _floor(tuple(self.Pn.num), tuple(self.Pn.den))
        floors = [self.nps.bound] + [_floor_bound(tuple(Q.num), tuple(Q.den)) for Q in self.Pns[1:]]
        self.floor = max(floors)
        if M is not None:
            for f, name in zip(floors, names):
                if M <= f * (1 + 1e-9):
                    where = "this plant" if not several else f"plant {name!r} of the set"
                    raise InfeasibleError(
                        f"max_sensitivity = {M:g} is below the Nevanlinna-Pick bound {f:.6g} of {where}: "
                        "no stabilizing controller reaches it")
        # the roll-off time constant of the paper's structure, in normalized time
        self.par: Parameterization = make_parameterization(
            self.Pn, settings.structure, settings.order, settings.strictly_proper, settings.eps * self.w0)
        self.problem = LocalProblem(self.Pns if several else self.Pn, self.par, settings, self.w0)
        self.extra_seeds = tuple(extra_seeds)
        self.notes: list[str] = []
        self.nominal_problem = LocalProblem(self.Pn, self.par, settings, self.w0) if several else self.problem
        extra_named = [(n, _to_normalized(C, self.w0, f"seed controller {n!r}")) for n, C in extra_seeds]
        lean = self._continuation_only(extra_named)
        if lean is not None:
            # one start from the designated continuation seed's best moved-pole variant: the
            # structured seeds could not change it (the plan's one start uses base[0] only)
            self.base, self.nominal_base, self.continuation_feasible = lean, [], False
            return
        named = [(n, _to_normalized(C, self.w0, "seed controller")) for n, C in paper_seeds(P)]
        if self.nps.controller is not None and self.nps.controller_stable:
            named.append(("Nevanlinna-Pick", self.nps.controller))
        named += extra_named
        red, notes = reduction_seeds(P, settings.order)
        self.notes += notes
        named += [(n, _to_normalized(C, self.w0, "reduction seed")) for n, C in red]
        base, nominal_only = self._stabilizing_seeds(named)
        if has_effort_goals(self.goals):
            # seeds meeting the effort goals: the seeds with their fastest poles moved down
            src = seed_sources(base, [n for n, _ in extra_seeds], M, settings.penalty)
            base += goal_seeds(self.problem, self.par, src, M, settings.penalty)
        # most promising seeds first: exact merit (margin, or the penalized margin over the bound)
        base.sort(key=lambda nxe: nxe[2].merit(M, settings.penalty), reverse=True)
        if has_effort_goals(self.goals):
            base = continuation_first(base, CONTINUATION_SEED)
        self.base = [(n, x) for n, x, _ in base]
        # the best seed is a caller's seed (a continuation point: the previous point of a sweep)
        # that already meets the bound and every goal: without continuation_homotopy its own
        # start comes first and the homotopy in M (a way to feasibility) is not run
        given = {n for n, _ in extra_seeds}
        self.continuation_feasible = bool(base) and base[0][0] in given and base[0][2].meets(M)
        nominal_only.sort(key=lambda nxe: nxe[2].merit(M, settings.penalty)[1], reverse=True)
        self.nominal_base = [(n, x) for n, x, _ in nominal_only]
        # the best few seeds that stabilize the nominal plant only: a phase-one solve of the pole
        # equalities of every plant, started at the seed (its unstable roots mirrored)
        for j, (name, x, _) in enumerate(nominal_only[:SET_STABILIZED_SEEDS]):
            xs, _, _ = self.problem.phase_one(np.random.default_rng([settings.seed, 7919, j]), x0=x, tries=1)
            if xs is not None:
                self.base.append((f"{name} (stabilized on the set)", xs))
            else:
                self.notes.append(f"seed {name!r}: stabilizes the nominal plant only; phase one on the set failed")

    def _stabilizing_seeds(self, named) -> tuple[list, list]:
        """``(base, nominal_only)``: the named controllers this parameterization represents, with
        their exact figures, that stabilize every plant, and (over a set) those that stabilize the
        nominal plant only."""
        base, nominal_only = [], []
        for name, C in named:
            x = self.par.from_controller(C)
            if x is None:
                continue
            ev = self.problem.evaluate(x)
            if ev.stable:
                base.append((name, x, ev))
            elif self.nominal_problem is not self.problem:
                # a plant set: stabilizing the nominal plant only: made stabilizing on the set below, or a
                # start of the homotopy over the set
                ev0 = self.nominal_problem.evaluate(x)
                if ev0.stable:
                    nominal_only.append((name, x, ev0))
        return base, nominal_only

    def _continuation_only(self, extra_named) -> list | None:
        """The seed list of a one-start continuation, or ``None`` when the full seed pool is needed.

        With one start, effort goals and the designated continuation seed
        (:data:`~synth.design.goal_seeds.CONTINUATION_SEED`) among the caller's
        seeds, the start is the best moved-pole variant of that seed whenever
        one exists (:func:`~synth.design.goal_seeds.continuation_first`), so the
        structured seeds (paper, Nevanlinna-Pick, reductions) and their variants
        are not built; without such a variant the full pool decides the start.
        """
        st, M = self.settings, self.bound
        if not (st.starts == 1 and len(self.plants) == 1 and has_effort_goals(self.goals)
                and any(n == CONTINUATION_SEED for n, _ in extra_named)):
            return None
        base, _ = self._stabilizing_seeds(extra_named)
        src = seed_sources(base, [n for n, _ in extra_named], M, st.penalty)
        base += goal_seeds(self.problem, self.par, src, M, st.penalty)
        base.sort(key=lambda nxe: nxe[2].merit(M, st.penalty), reverse=True)
        base = continuation_first(base, CONTINUATION_SEED)
        if not base or not base[0][0].startswith(CONTINUATION_SEED + " + "):
            return None
        return [(n, x) for n, x, _ in base]

    # -- plan ---------------------------------------------------------------
    def plan(self) -> list[StartSpec]:
        """The starts in order: with a bound (or goals) the homotopy from the best seed first,
        then that seed itself, the other seeds, then basin hops up to ``settings.starts`` in all.

        The homotopy comes first because it is the most promising start of a bounded
        design: over the report's sweep (bounds 6 to 40 at ``z = 1.281``) it reached a
        margin at least that of the plain seed's start at every bound, higher at most."""
        kinds: list[StartSpec] = []
        if len(self.plants) > 1 and self.nominal_base and not self.base:
            # over a plant set without a seed stabilizing every plant: grow the set from the
            # nominal plant, from the best nominal seed
            kinds.append(StartSpec(kind="set homotopy", index=0))
        if self.base:
            skip = self.continuation_feasible and not self.settings.continuation_homotopy
            if (self.bound is not None or self.goals) and not skip:
                kinds.append(StartSpec(kind="homotopy", index=0))
            kinds.append(StartSpec(kind="seed", index=0))
            kinds += [StartSpec(kind="seed", index=i) for i in range(1, len(self.base))]
        n = self.settings.starts
        kinds = kinds[:n]
        kinds += [StartSpec(kind="hop", index=k) for k in range(len(kinds), n)]
        return kinds

    # -- one start ----------------------------------------------------------
    def _start_point(self, spec: StartSpec, k: int, hop: int, best: Evaluation | None, best_name: str,
                     rng: np.random.Generator) -> tuple[str, np.ndarray | None, int, int]:
        """Name and starting point of start ``k`` (plus NLP solves/iterations of a phase one)."""
        par, prob = self.par, self.problem
        if spec.kind == "seed":
            name, x0 = self.base[spec.index]
            return name, x0, 0, 0
        if spec.kind == "homotopy":
            name, x0 = self.base[spec.index]
            return name + (" + homotopy in M" if self.bound is not None else " + homotopy in the goals"), x0, 0, 0
        if spec.kind == "set homotopy":
            name, x0 = self.nominal_base[spec.index]
            return name + " + homotopy over the set", x0, 0, 0
        if best is not None and best.stable:
            # basin hopping: perturb the best point so far (log parameters by +-scale, gains
            # by a factor e^{+-scale}), alternating two scales
            scale = (0.05, 0.15)[hop % 2]
            for _ in range(30):
                cand = par.random(rng, best.x, scale)
                if prob.evaluate(cand).stable:
                    return f"{best_name.split(' + ')[0]} + hop #{hop}", cand, 0, 0
        # no stable point near the best one (an unbounded design ends at the edge of stability):
        # a random perturbation of a seed, or a random point made stabilizing by a phase-one
        # solve when no structured seed fits
        if self.base:
            name, xb = self.base[k % len(self.base)]
            for _ in range(30):
                cand = par.random(rng, xb, 0.3)
                if prob.evaluate(cand).stable:
                    return f"{name} + random #{k + 1}", cand, 0, 0
            return f"{name} + random #{k + 1}", None, 0, 0
        x0, solves, iters = prob.phase_one(rng)
        return f"random #{k + 1}", x0, solves, iters

    def _level_problem(self, factor: float) -> LocalProblem:
        """The local problem with every upper goal bound loosened by ``factor`` (memoized)."""
        if factor == 1.0 or not self.goals:
            return self.problem
        cache = self.__dict__.setdefault("_level_problems", {})
        key = round(factor, 12)
        if key not in cache:
            goals = tuple(g.loosened(factor) for g in self.settings.goals)
            # every plant of a set (the nominal plant alone would walk the start off the set's stability)
            cache[key] = LocalProblem(self.Pns if len(self.Pns) > 1 else self.Pn, self.par,
                                      self.settings.replace(goals=goals), self.w0)
        return cache[key]

    def _homotopy(self, x0: np.ndarray, budget: float, deadline: float | None = None,
                  iterations: int | None = None, join: Callable[[Evaluation], str] | None = None) -> _Outcome:
        """Maximize under ``homotopy_ratio * M`` first, then tighten geometrically to ``M``,
        each level starting from the previous solution (intermediate levels: a few rounds).
        The upper bounds of the other goals follow the same path from ``homotopy_goal_ratio``
        times their bound (no bound on ``||S||``: their path alone)."""
        st, M = self.settings, self.bound
        nl = st.homotopy_levels
        res = self.problem.evaluate(x0)
        ratio = st.homotopy_goal_ratio
        if self.goals and res.stable:
            # start at least as loose as the seed: from a seed far over a bound (an unbounded
            # design's ||KS|| is ~1e9 times a practical bound) the path has a level per factor 4
            over = [v / g.bound for g, v in zip(self.problem.goals, res.goal_values)
                    if g.upper and math.isfinite(v) and g.bound > 0]
            ratio = max([ratio] + over)
            nl = max(nl, int(math.ceil(math.log(ratio) / math.log(4.0))) + 1)
        if M is not None:
            levels = [float(v) for v in np.geomspace(st.homotopy_ratio * M, M, nl)]
            levels[-1] = M
        else:
            levels = [None] * nl
        factors = [float(v) for v in np.geomspace(ratio, 1.0, nl)] if self.goals else [1.0] * nl
        factors[-1] = 1.0
        c0 = time.process_time()
        rounds = solves = iters = 0
        kkt = False
        traj, joined = (), ""
        for j, Mj in enumerate(levels):
            left = budget - (time.process_time() - c0)
            if left <= 0 or not res.stable or _past(deadline) or (iterations is not None and iters >= iterations):
                break
            last = j == len(levels) - 1
            run = self._level_problem(factors[j]).run(res.x, Mj, max_rounds=st.max_rounds if last else min(st.max_rounds, st.homotopy_rounds),
                                   time_limit=left if last else left / (len(levels) - j), deadline=deadline,
                                   max_iterations=_share(iterations, iters, 1 if last else len(levels) - j),
                                   join=join if last else None)
            if last:
                # only the last level has the design's bound: there a start can join an optimum
                traj, joined = _offset(run.trajectory, rounds, solves, iters), run.joined
            rounds, solves, iters = rounds + run.rounds, solves + run.nlp_solves, iters + run.iterations
            res, kkt = run.best, run.kkt and last
        return _Outcome(name="", start=None, best=self.problem.evaluate(res.x), rounds=rounds,
                        nlp_solves=solves, iterations=iters, kkt=kkt, trajectory=traj, joined=joined)

    def interpolated_problem(self, t: float) -> LocalProblem:
        """The local problem over the set shrunk towards the nominal plant by ``t`` in [0, 1].

        Member ``i`` becomes ``P_0 + t (P_i - P_0)`` coefficient by coefficient
        (normalized, monic denominators of equal degree; numerators padded),
        so ``t = 1`` is the set itself.

        Parameters
        ----------
        t : float
            The homotopy parameter.
        """
        P0 = self.Pn
        plants = [P0]
        for Q in self.Pns[1:]:
            if len(Q.den) != len(P0.den):
                raise InvalidSystemError("the homotopy over a plant set needs plants of equal degree")
            k = max(len(Q.num), len(P0.num))
            n0 = np.concatenate([np.zeros(k - len(P0.num)), P0.num])
            nq = np.concatenate([np.zeros(k - len(Q.num)), Q.num])
            plants.append(structural_rational(n0 + t * (nq - n0), P0.den + t * (Q.den - P0.den)))
        return LocalProblem(plants, self.par, self.settings, self.w0)

    def _set_homotopy(self, x0: np.ndarray, budget: float, deadline: float | None = None,
                      iterations: int | None = None) -> _Outcome:
        """Grow the set from the nominal plant (``t = 0``) to itself (``t = 1``), maximizing the
        worst-case margin at each size from the previous solution; a step the current point does
        not survive (a member unstable) is halved."""
        st, M = self.settings, self.bound
        c0 = time.process_time()
        x = x0
        t_prev, step = 0.0, 1.0 / st.homotopy_levels
        rounds = solves = iters = 0
        kkt = False
        while t_prev < 1.0:
            left = budget - (time.process_time() - c0)
            if left <= 0 or _past(deadline) or (iterations is not None and iters >= iterations):
                break
            t = min(1.0, t_prev + step)
            prob = self.problem if t == 1.0 else self.interpolated_problem(t)
            if not prob.evaluate(x).stable:
                # repair: the pole equalities of the grown set from the current point, else a
                # smaller step
                xr, s1, i1 = prob.phase_one(np.random.default_rng([st.seed, 104729, rounds]), x0=x, tries=1)
                solves, iters = solves + s1, iters + i1
                if xr is None:
                    step *= 0.5
                    if step < 1e-3:
                        break
                    continue
                x = xr
            last = t == 1.0
            levels_left = float(min(st.homotopy_levels, max(1, round((1.0 - t_prev) / step))))
            it_left = None if iterations is None else iterations - iters
            run = prob.run(x, M, max_rounds=st.max_rounds if last else min(st.max_rounds, st.homotopy_rounds),
                           time_limit=left if last else left / levels_left, deadline=deadline,
                           max_iterations=it_left if last or it_left is None else max(1, int(it_left // levels_left)))
            rounds, solves, iters = rounds + run.rounds, solves + run.nlp_solves, iters + run.iterations
            x, kkt = run.best.x, run.kkt and last
            self.say(f"  set homotopy: size {t:.3g} of the set, worst margin {run.best.margin / self.w0:.5g} s, "
                     f"||S|| {run.best.peak:.4g}, {run.rounds} rounds")
            t_prev = t
            step = min(1.5 * step, 1.0 - t_prev) if t_prev < 1.0 else step
        final = self.problem.evaluate(x)
        if t_prev < 1.0:
            self.notes.append(f"homotopy over the set reached {t_prev:.3g} of the set's size "
                              f"(deviation from the nominal plant) within its budget")
        return _Outcome(name="", start=None, best=final, rounds=rounds,
                        nlp_solves=solves, iterations=iters, kkt=kkt)

    def run_start(self, spec: StartSpec, x0: np.ndarray, budget: float, deadline: float | None = None,
                  iterations: int | None = None, join: Callable[[Evaluation], str] | None = None) -> _Outcome:
        """Run one start from ``x0`` for at most ``budget`` CPU seconds (exceptions are the caller's).

        Parameters
        ----------
        spec : StartSpec
            The start (a ``"homotopy"`` start tightens the bound in levels).
        x0 : numpy.ndarray
            Its starting parameters (normalized frequency).
        budget : float
            CPU-time budget (s, ``time.process_time`` of the process running
            the start): the result does not depend on the machine's load.
        deadline : float, optional
            Wall-time cap (a ``time.perf_counter()`` value; ``None``: none).
        iterations : int, optional
            Budget in IPOPT iterations (exactly reproducible; ``None``: none).
        join : callable, optional
            The test of :meth:`LocalProblem.run` ending the start where it
            reaches an earlier start's optimum (at the design's bound: the plain
            run, the homotopy's last level; not the homotopy over a set).

        Returns
        -------
        _Outcome
            The start point's and the end point's exact figures and the solver counts.
        """
        st = self.settings
        first = self.problem.evaluate(x0)
        if spec.kind == "set homotopy":
            out = self._set_homotopy(x0, budget, deadline, iterations)
            best = out.best
        elif spec.kind == "homotopy":
            out = self._homotopy(x0, budget, deadline, iterations, join=join)
            best = out.best
        else:
            run = self.problem.run(x0, self.bound, max_rounds=st.max_rounds, time_limit=budget, deadline=deadline,
                                   max_iterations=iterations, join=join)
            best = self.problem.evaluate(run.best.x)
            out = _Outcome(name="", start=None, best=best, rounds=run.rounds, nlp_solves=run.nlp_solves,
                           iterations=run.iterations, kkt=run.kkt, trajectory=run.trajectory, joined=run.joined)
        if first.merit(self.bound, st.penalty) > best.merit(self.bound, st.penalty):
            best = first
        return _Outcome(name="", start=first, best=best, rounds=out.rounds, nlp_solves=out.nlp_solves,
                        iterations=out.iterations, kkt=out.kkt, trajectory=out.trajectory, joined=out.joined)

    # -- the whole multistart ------------------------------------------------
    def _physical(self, ev: Evaluation) -> control.TransferFunction:
        Cn = self.par.controller_rational(ev.x)
        C = time_scaled(Cn, 1.0 / self.w0)  # C(s) = C~(s / w0)
        return C

    def _waves(self) -> list[list[tuple[int, StartSpec]]]:
        """The plan cut into waves: the structured starts, then hops by ``hop_batch``."""
        plan = list(enumerate(self.plan()))
        structured = [p for p in plan if p[1].kind != "hop"]
        hops = [p for p in plan if p[1].kind == "hop"]
        b = self.settings.hop_batch
        waves = [structured] if structured else []
        return waves + [hops[i:i + b] for i in range(0, len(hops), b)]

    def solve(self) -> DesignResult:
        """Run the planned starts within the budget and return the verified best.

        The starts run in waves (the structured starts, then basin hops drawn
        from the best point of the waves before); within a wave they are
        independent, so ``settings.workers > 1`` runs them in processes, and
        the outcomes are merged in plan order, exactly as a serial run merges
        them.  The design stops when the stopping rule holds (see
        :class:`DesignSettings`), when the starts are exhausted or on the time
        budget; ``DesignResult.stop_reason`` says which.

        Returns
        -------
        DesignResult
        """
        st = self.settings
        state = _MergeState(self.bound, st, self.w0)
        deadline = self.t_start + st.wall_cap
        pool = None
        if st.workers > 1:
            pool = self._pool()
        try:
            hop = 0
            for wave in self._waves():
                if state.stop_reason or self._out_of_budget(state, deadline):
                    break
                jobs = []
                for k, spec in wave:
                    if spec.kind == "hop" and state.best is not None and state.best.stable:
                        hop += 1
                    rng = np.random.default_rng([st.seed, k])
                    c0 = time.process_time()
                    try:
                        name, x0, s0, i0 = self._start_point(spec, k, hop, state.best, state.best_name, rng)
                        err = ""
                    except START_ERRORS as exc:
                        name, x0, s0, i0 = f"start {k + 1}", None, 0, 0
                        err = f"{type(exc).__name__}: {exc}"
                    jobs.append((spec, name, x0, s0, i0, time.process_time() - c0, err))
                # every start of a wave gets its budget from the CPU time used before the wave, so
                # the budgets (and the results) are the same with any number of workers
                budgets = [self._budget(job[0], state) for job in jobs]
                if pool is None:
                    for job, budget in zip(jobs, budgets):
                        if state.stop_reason or self._out_of_budget(state, deadline):
                            break
                        self._merge(state, job, *self._run_guarded(job, *budget, deadline,
                                                                   join=self._join_test(state)))
                else:
                    futs = [pool.submit(_worker_run, job[0], job[2], *budget, deadline)
                            if job[2] is not None else None for job, budget in zip(jobs, budgets)]
                    for job, fut in zip(jobs, futs):
                        out = fut.result() if fut is not None else (None, 0.0, 0.0)
                        if not state.stop_reason and not self._out_of_budget(state, deadline):
                            self._merge(state, job, *out)
        finally:
            if pool is not None:
                pool.shutdown(wait=True, cancel_futures=True)
                _release_worker()
        if not state.stop_reason:
            state.stop_reason = "starts exhausted"
        return self._result(state)

    def _pool(self):
        """The worker processes: forked from this one (they inherit the solver, no rebuild) where
        the platform forks, else each builds its own from the inputs."""
        import concurrent.futures as cf
        import multiprocessing as mp

        global _WORKER
        if "fork" in mp.get_all_start_methods():
            _WORKER = self  # until the pool is shut down (its processes start at the first submit)
            return cf.ProcessPoolExecutor(max_workers=self.settings.workers, mp_context=mp.get_context("fork"))
        return cf.ProcessPoolExecutor(max_workers=self.settings.workers, initializer=_worker_init,
                                      initargs=(self.plant_input, self.settings, self.extra_seeds, self.labels))

    def _out_of_budget(self, state: "_MergeState", deadline: float) -> bool:
        """Set ``state.stop_reason`` when the CPU budget (the starts' CPU seconds summed in plan
        order) or the wall-time cap is used up; whether it is."""
        st = self.settings
        if not state.stop_reason and state.records:  # the first start always runs
            if st.iteration_limit is not None and state.iters >= st.iteration_limit:
                state.stop_reason = "iteration budget"
            elif state.cpu >= st.time_limit:
                state.stop_reason = "CPU budget"
            elif time.perf_counter() >= deadline:
                state.stop_reason = "wall-time cap"
        return state.stop_reason in ("iteration budget", "CPU budget", "wall-time cap")

    def _budget(self, spec: StartSpec, state: "_MergeState") -> tuple[float, int | None]:
        """``(CPU seconds, IPOPT iterations)`` of one start: its own budgets, at most what the
        design has left after the starts merged so far."""
        st = self.settings
        k = 2 if spec.kind in ("homotopy", "set homotopy") else 1
        its = [v for v in (None if st.start_iteration_limit is None else k * st.start_iteration_limit,
                           None if st.iteration_limit is None else st.iteration_limit - state.iters) if v is not None]
        return min(st.start_time_limit * k, st.time_limit - state.cpu), (max(1, min(its)) if its else None)

    def _run_guarded(self, job, budget: float, iterations: int | None, deadline: float | None,
                     join: Callable[[Evaluation], str] | None = None) -> tuple:
        """Run one start: ``(outcome, wall seconds, CPU seconds)``; its exception (one of
        :data:`START_ERRORS`) comes back as text, a start without a starting point as ``None``."""
        spec, x0 = job[0], job[2]
        if x0 is None:
            return None, 0.0, 0.0
        return _timed_start(self, spec, x0, budget, deadline, iterations, join)

    def _join_test(self, state: "_MergeState") -> Callable[[Evaluation], str] | None:
        """``evaluation -> label`` of the earlier optimum it has joined (``""``: none), over the
        locally converged optima merged so far (``None`` when the rule is off or there are none)."""
        st, M = self.settings, self.bound
        if not (st.stop_on_convergence and st.stop_join > 0 and state.optima):
            return None
        optima = tuple(state.optima)

        def join(ev: Evaluation) -> str:
            if not (ev.stable and ev.meets(M)):
                return ""
            x = np.asarray(ev.x, float)
            for label, xs, margin in optima:
                if (ev.margin >= margin * (1 - st.stop_tol) and x.shape == xs.shape
                        and bool(np.all(np.abs(x - xs) <= st.stop_join * (1 + np.abs(xs))))):
                    return label
            return ""

        return join

    def _joined(self, state: "_MergeState", out: _Outcome, run_cpu: float) -> tuple[_Outcome, float]:
        """The outcome cut at its first accepted point that joined an earlier optimum, exactly
        where the run would have ended with the test (starts run in workers do not have it)."""
        test = self._join_test(state)
        if test is None or out.joined or not out.trajectory:
            return out, run_cpu
        pen = self.settings.penalty
        for tp in out.trajectory:
            label = test(tp.best)
            if label:
                best = tp.best
                if out.start is not None and out.start.merit(self.bound, pen) > best.merit(self.bound, pen):
                    best = out.start
                return (dataclasses.replace(out, best=best, rounds=tp.rounds, nlp_solves=tp.nlp_solves,
                                            iterations=tp.iterations, kkt=True, trajectory=(), joined=label),
                        min(run_cpu, tp.cpu))
        return out, run_cpu

    def _merge(self, state: "_MergeState", job, out, run_time: float, run_cpu: float) -> None:
        """Record one start (in plan order), add its CPU time and apply the stopping rule."""
        spec, name, x0, s0, i0, prep_cpu, err = job
        st, M = self.settings, self.bound
        if isinstance(out, _Outcome) and not err:
            out, run_cpu = self._joined(state, out, run_cpu)
        state.names.append(name)
        state.solves += s0
        state.iters += i0
        dt = run_time
        cpu = prep_cpu + run_cpu
        state.cpu += cpu
        if isinstance(out, str) or err:
            msg = err or out
            state.records.append(StartRecord(seed=name, status="error", delay_margin=0.0,
                                             peak_sensitivity=math.inf, rounds=0, iterations=0, time=dt, cpu_time=cpu,
                                             error=msg))
            self.say(f"start {len(state.records)}/{st.starts} [{name}]: error ({msg}); continuing")
            return
        if out is None:
            state.records.append(StartRecord(seed=name, status="no start point", delay_margin=0.0,
                                             peak_sensitivity=math.inf, rounds=0, iterations=i0, time=dt,
                                             cpu_time=cpu))
            return
        state.solves += out.nlp_solves
        state.iters += out.iterations
        res = out.best
        ok = res.meets(M)
        rec = StartRecord(seed=name, status="ok" if ok else ("bound not met" if res.stable else "unstable"),
                          delay_margin=res.margin / self.w0, peak_sensitivity=res.peak, rounds=out.rounds,
                          iterations=out.iterations + i0, time=dt, cpu_time=cpu, kkt=out.kkt, joined=out.joined)
        state.records.append(rec)
        self.say(f"start {len(state.records)}/{st.starts} [{name}]: margin {rec.delay_margin:.5g} s, "
                 f"||S|| {res.peak:.4g}, {rec.status}, {rec.cpu_time:.1f} s CPU"
                 + (f", joined the optimum of {out.joined}" if out.joined else ""))
        if ok and out.kkt and not out.joined:
            state.optima.append((f"start {len(state.records)}", np.asarray(res.x, float), res.margin))
        if res.stable:
            state.found.append((res, name, (time.perf_counter() - self.t_start, state.cpu)))
        if state.best is None or res.merit(M, st.penalty) > state.best.merit(M, st.penalty):
            state.best, state.best_name = res, name
        # stopping rules: converged starts that did not raise the best margin meeting the bound
        # (stop_patience), or converged starts that reached that best margin (stop_agree)
        if ok and (state.top is None or res.margin > state.top * (1 + st.stop_tol)):
            state.quiet = 0
            state.agree = 1 if out.kkt else 0
        elif out.kkt and state.top is not None:
            state.quiet += 1
            if ok and res.margin >= state.top * (1 - st.stop_tol):
                state.agree += 1
        if ok:
            state.top = res.margin if state.top is None else max(state.top, res.margin)
        if st.stop_on_convergence and state.top is not None:
            if st.stop_agree and state.agree >= st.stop_agree:
                state.stop_reason = f"converged: {state.agree} starts agree"
            elif state.quiet >= st.stop_patience:
                state.stop_reason = f"converged: {state.quiet} starts without improvement"

    def _result(self, state: "_MergeState") -> DesignResult:
        st, M = self.settings, self.bound
        stats = {"nlp_solves": state.solves, "ipopt_iterations": state.iters, "starts_run": len(state.records),
                 "parameters": self.par.size, "time_to_best": math.nan, "cpu_to_best": math.nan,
                 "cpu_time": state.cpu, "seed_notes": list(self.notes)}
        common = dict(structure=st.structure, order=self.par.controller_order, settings=st,
                      sensitivity_floor=self.floor, ko=float(self.plant.num[0]), frequency_scale=self.w0,
                      seeds=tuple(state.names), starts=tuple(state.records), stop_reason=state.stop_reason,
                      ceiling=design_ceiling(self.plant, M))
        if not state.found:
            return DesignResult(controller=None, status=DesignStatus.FAILED,
                                reason="no start gave a stabilizing controller", best_seed="", verification=None,
                                stats=stats, wall_time=time.perf_counter() - self.t_start, **common)
        # verify the candidates best first: a candidate failing an exact check never hides a
        # verified one behind it, and one whose verified margin is below the engine's figure
        # does not hide a candidate behind it whose figure could beat it
        def merit(ev):
            return ev.merit(M, st.penalty)

        def verify(ev):
            C = self._physical(ev)
            return C, tuple(verify_controller(Pi, C, M, goals=self.goals) for Pi in self.plants)

        found = sorted(state.found, key=lambda e: merit(e[0]), reverse=True)
        C, vers, name, t_found = choose_verified(found, verify, merit, self.w0)
        stats["time_to_best"], stats["cpu_to_best"] = t_found
        # the verification reported is that of the plant with the smallest exact margin (the
        # only plant with one plant); every plant's is in plant_verifications
        worst = min(range(len(vers)), key=lambda i: vers[i].delay_margin)
        ok = all(v.verified for v in vers)
        reason = "" if ok else "; ".join(v.reason if len(vers) == 1 else f"{lab}: {v.reason}"
                                         for v, lab in zip(vers, self.plant_labels) if not v.verified)
        return DesignResult(controller=control.tf(C.num, C.den),
                            status=DesignStatus.VERIFIED if ok else DesignStatus.UNVERIFIED,
                            reason=reason, best_seed=name, verification=vers[worst], stats=stats,
                            wall_time=time.perf_counter() - self.t_start,
                            plant_verifications=vers if len(vers) > 1 else (), **common)


#: Relative margin by which a later candidate must beat the chosen one's verified margin.
CHOICE_TOL = 1e-9


def choose_verified(found: list, verify: Callable, merit: Callable, w0: float) -> tuple:
    """The candidate a design reports: the largest verified worst-case margin among those that could have it.

    Candidates are verified in the order of their engine merit (``found``,
    best first).  After the first verified one, a later candidate is verified
    too while its engine figure (a merit meeting every bound, margin above the
    best verified margin so far) could beat it.  The engine's figures (its
    own time unit) and the verification's agree to rounding; they were seen
    to disagree where ``|L(jw)|`` touches 1 to round-off, which the analysis
    now decides exactly (:mod:`synth.core.exact`), so this is the safety net
    for what that does not cover (loops above its order cap, a crossover pair
    the float finder loses entirely).
    A later candidate replaces the chosen one only when its verified margin
    is larger by more than :data:`CHOICE_TOL` (relative), so two starts at
    the same optimum do not trade places on round-off.

    Parameters
    ----------
    found : list of (Evaluation, str, tuple)
        ``(evaluation, start name, (wall, CPU) when found)``, best merit first.
    verify : callable
        ``evaluation -> (controller, verifications)``, one verification per plant.
    merit : callable
        ``evaluation -> merit`` (:meth:`Evaluation.merit` under the design's bound).
    w0 : float
        The engine's frequency scale (its margins are in units of ``1 / w0``).

    Returns
    -------
    tuple
        ``(controller, verifications, start name, (wall, CPU))`` of the chosen
        candidate; with none verified, the first candidate's.
    """
    first = chosen = None
    best = -math.inf
    for ev, name, t_found in found:
        if chosen is not None:
            m = merit(ev)
            if m[0] < 1.0 or m[1] / w0 <= best * (1 + CHOICE_TOL):
                break
        C, vers = verify(ev)
        if first is None:
            first = (C, vers, name, t_found)
        if all(v.verified for v in vers):
            margin = min(v.delay_margin for v in vers)
            if chosen is None or margin > best * (1 + CHOICE_TOL):
                chosen, best = (C, vers, name, t_found), margin
    return chosen or first


class _MergeState:
    """What the merge of the starts has gathered so far (plan order)."""

    def __init__(self, bound, settings, w0):
        self.records: list[StartRecord] = []
        self.names: list[str] = []
        self.found: list[tuple[Evaluation, str, tuple[float, float]]] = []
        self.best: Evaluation | None = None
        self.best_name = ""
        self.solves = 0
        self.iters = 0
        self.top: float | None = None   # best margin meeting the bound (normalized)
        self.quiet = 0                  # converged starts in a row without improving it
        self.agree = 0                  # converged starts that reached it (within stop_tol)
        self.optima: list[tuple[str, np.ndarray, float]] = []  # converged optima meeting the bound
        self.stop_reason = ""
        self.cpu = 0.0                  # CPU seconds of the starts merged so far


def _past(deadline: float | None) -> bool:
    return deadline is not None and time.perf_counter() >= deadline


def _share(budget: int | None, used: int, parts: int) -> int | None:
    """What is left of an iteration budget, split over ``parts`` levels (at least 1)."""
    return None if budget is None else max(1, (budget - used) // parts)


def _timed_start(solver: "MultiStartSolver", spec, x0, budget, deadline, iterations=None, join=None) -> tuple:
    """``(outcome or error text, wall seconds, CPU seconds)`` of one start in this process."""
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        out = solver.run_start(spec, x0, budget, deadline, iterations, join=join)
    except START_ERRORS as exc:
        out = f"{type(exc).__name__}: {exc}"
    return out, time.perf_counter() - t0, time.process_time() - c0


# -- worker processes (settings.workers > 1) -----------------------------------
_WORKER: "MultiStartSolver | None" = None


def _release_worker() -> None:
    global _WORKER
    _WORKER = None


def _worker_init(plant, settings, extra_seeds, labels=None) -> None:
    global _WORKER
    _WORKER = MultiStartSolver(plant, settings.replace(workers=1), extra_seeds=extra_seeds, labels=labels)


def _worker_run(spec, x0, budget, iterations, deadline):
    return _timed_start(_WORKER, spec, x0, budget, deadline, iterations)
