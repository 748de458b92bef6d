"""The report's long computations, each computed once per report and read by the sections.

The design table quotes the third-order designs at ``||S||_inf <= 13`` and
``<= 20`` at ``z = 1.281``; the Pareto sweep designs exactly those (same plant,
order, structure and bounds) as two of its points, so both sections read the
one sweep.  The table's other designs are a shared computation too, so the
table section only assembles.

The sweep is :func:`synth.pareto.pareto_sweep` over :data:`SWEEP_BOUNDS` in
two warm-started chains (6..10 and 13..40, ``chains = 2``), computed here in
the parts of :data:`SWEEP_PARTS`: the second chain's first point (13, the
practical section's seed) is a part of its own, and the rest of that chain
(20, 40) a part that continues from it.  Every point gets the seed and the
warm starts it gets in ``pareto_sweep(..., chains=2)`` (point ``i`` of the
bounds seed ``seed + i + 1``, warm-started from the last three verified points
before it in its chain), so the points are the same; a section that reads
one part starts as soon as that part is done.

Each entry of :data:`SHARED_JOBS` is a computation a section can declare in
its module attribute ``NEEDS``; a computation can itself need others
(:data:`SHARED_NEEDS`).  :func:`synth.report.build_report` runs them in
dependency order, in their own processes when the report runs in parallel,
and hands the results to the computations and sections that need them
(:func:`adopt`).  Run serially, the first call of :func:`shared` computes the
value (and those it needs) and later calls reuse it.  Either way the value
does not depend on where it is computed: every budget that decides a design
is counted in IPOPT iterations (exactly reproducible), the CPU and wall
budgets are caps set above them.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

from ..core.status import DesignStatus
from ..design import DesignResult, design
from ..errors import SynthError
from ..pareto import ParetoPoint, ParetoResult, dominance_filter, pareto_sweep
from ..plants import paper_plant
from ..problems import load
from .paths import problem_path

__all__ = ["SWEEP_BOUNDS", "SWEEP_ORDER", "SWEEP_SETTINGS", "SWEEP_POINT_SETTINGS", "SWEEP_CHAINS", "SWEEP_PARTS",
           "SWEEP_WARM_STARTS", "TABLE_CASES", "TABLE_SETTINGS", "SHARED_JOBS", "SHARED_NEEDS",
           "shared", "adopt", "begin_job", "report_sweep", "sweep_point", "sweep_part", "sweep_part_of",
           "sweep_segment", "join_sweeps", "table_designs",
           "is_sweep_case"]

#: Bounds of the report's sweep (geometric 6..40); 13 and 20 are also rows of the design table.
SWEEP_BOUNDS = (6.0, 7.0, 8.5, 10.0, 13.0, 20.0, 40.0)
SWEEP_ORDER = 3
#: Settings of every point: two starts (the homotopy in M from the best seed, then that seed),
#: stop on convergence, the default budgets: IPOPT iterations decide (the same result on a
#: loaded and an idle machine), the CPU budget and the wall-time cap are caps above them.
SWEEP_SETTINGS = {"structure": "general", "starts": 2, "seed": 0}
#: Settings of single points (bound -> settings).  At 10, 20 and 40 the best seed is the
#: previous point's controller, which already meets the bound: its own start reaches the point's
#: margin (measured: within 1.1e-6 s of the run with the homotopy first) and the homotopy in M from
#: it was the point's costliest start, so it is not run there (``continuation_homotopy``).  At 8.5
#: the homotopy from the previous point is what reaches the margin (0.1186 s against 0.0947 s from
#: the plain start), so it stays.
SWEEP_POINT_SETTINGS = {b: {"continuation_homotopy": False} for b in (10.0, 20.0, 40.0)}
#: The sweep's two warm-started chains (as ``pareto_sweep(..., chains=2)`` cuts the bounds).
SWEEP_CHAINS = ((6.0, 7.0, 8.5, 10.0), (13.0, 20.0, 40.0))
#: The sweep's parts, each a shared computation: name -> (bounds, the part it continues or None).
#: A part that continues another is warm-started from the points of the parts before it in its chain.
SWEEP_PARTS = {
    "sweep_low": ((6.0, 7.0, 8.5, 10.0), None),
    "sweep_13": ((13.0,), None),
    "sweep_high": ((20.0, 40.0), "sweep_13"),
}
#: Warm starts of a sweep point: the last this many verified points before it in its chain
#: (what :func:`synth.pareto.pareto_sweep` passes each point).
SWEEP_WARM_STARTS = 3

#: (label, z, order, M) of the design table's designs.
TABLE_CASES = (
    ("order 3, no bound", 1.281, 3, None),
    ("order 3, ‖S‖∞ <= 20", 1.281, 3, 20.0),
    ("order 3, ‖S‖∞ <= 13", 1.281, 3, 13.0),
    ("order 3, no bound", 1.7321, 3, None),
    ("order 2, no bound", 1.7321, 2, None),
)
#: Settings of the table's own designs (those that are not sweep points): iteration budgets
#: decide, CPU and wall budgets are caps; they stop on convergence when their starts agree.
TABLE_SETTINGS = {"starts": 3}


def is_sweep_case(z: float, order: int, M: float | None) -> bool:
    """Whether the table's design ``(z, order, M)`` is a point of the report's sweep.

    Parameters
    ----------
    z : float
        The plant's zero.
    order : int
        Controller order.
    M : float or None
        Bound on ``||S||_inf``.
    """
    return M is not None and z == 1.281 and order == SWEEP_ORDER and M in SWEEP_BOUNDS


def sweep_segment(plant, bounds: Sequence[float], *, first: int, before: Sequence[ParetoPoint] = (),
                  point_settings=None, progress: Callable[[str], None] | None = None, **settings) -> ParetoResult:
    """Points ``first, first + 1, ...`` of a warm-started sweep chain, each as :func:`~synth.pareto.pareto_sweep` designs it.

    Point ``i`` of a sweep has the seed ``seed + i + 1`` and is warm-started from
    the last :data:`SWEEP_WARM_STARTS` verified points before it in its chain;
    given the chain's points before ``first`` (``before``), the points returned
    are those of ``pareto_sweep`` over the whole chain, bit for bit.

    Parameters
    ----------
    plant : SystemLike
        The plant.
    bounds : sequence of float
        The segment's bounds, ascending (points ``first, first + 1, ...`` of the sweep).
    first : int
        Index in the whole sweep of the segment's first point.
    before : sequence of ParetoPoint
        The points of the chain before the segment, in order (its verified ones are warm starts).
    point_settings : mapping, optional
        Bound -> settings of that point only (as ``pareto_sweep``'s).
    progress : callable, optional
        ``progress(message)``, one line per point.
    **settings
        The sweep's settings by name (``order``, ``starts``, ``seed``...; ``seed`` defaults to 0).

    Returns
    -------
    ParetoResult
        A sweep result holding the segment's points.
    """
    say = progress or (lambda msg: None)
    seed = settings.pop("seed", 0)
    warm = [(f"sweep M={p.bound:.4g}", p.controller) for p in before if p.verified]
    results = []
    for j, M in enumerate(bounds):
        i = first + j  # pareto_sweep gives its point k (from 1) the seed seed + k
        res = pareto_sweep(plant, [M], extra_seeds=warm[-SWEEP_WARM_STARTS:], point_settings=point_settings,
                           progress=lambda m, i=i: say(f"point {i + 1}: {m}"), seed=seed + i, **settings)
        results.append(res)
        if res.points[0].verified:
            warm.append((f"sweep M={M:.4g}", res.points[0].controller))
    return join_sweeps(results)


def join_sweeps(results: Sequence[ParetoResult], wall_time: float | None = None) -> ParetoResult:
    """One sweep result from sweeps of consecutive bounds of one plant (as ``pareto_sweep`` joins its chains).

    Parameters
    ----------
    results : sequence of ParetoResult
        Sweeps of ascending, consecutive runs of bounds, in order.
    wall_time : float, optional
        The joined sweep's wall time (default: the sum of theirs).

    Returns
    -------
    ParetoResult
        Their points in order, the front of all of them, the plant's facts
        (``ko``, Nevanlinna-Pick floor, order) from the first with a designed
        (not infeasible) point.
    """
    points = tuple(p for r in results for p in r.points)
    facts = next((r for r in results if any(p.status != DesignStatus.INFEASIBLE for p in r.points)), results[0])
    return ParetoResult(points=points, front=dominance_filter(points), order=facts.order,
                        structure=facts.structure, ko=facts.ko, sensitivity_floor=facts.sensitivity_floor,
                        wall_time=sum(r.wall_time for r in results) if wall_time is None else wall_time,
                        plants=facts.plants, ceiling=facts.ceiling)


def _chain_before(part: str) -> list[ParetoPoint]:
    """The points of the parts ``part`` continues (read through :func:`shared`), in sweep order."""
    before = SWEEP_PARTS[part][1]
    return [] if before is None else _chain_before(before) + list(shared(before).points)


def _compute_sweep_part(part: str, say: Callable[[str], None]) -> ParetoResult:
    bounds = SWEEP_PARTS[part][0]
    return sweep_segment(load(problem_path("c3.toml")).plant, bounds, first=SWEEP_BOUNDS.index(bounds[0]),
                         before=_chain_before(part), point_settings=SWEEP_POINT_SETTINGS, order=SWEEP_ORDER,
                         progress=lambda m: say(f"pareto: {m}"), **SWEEP_SETTINGS)


def _compute_sweep(say: Callable[[str], None]) -> ParetoResult:
    # pareto_sweep(chains=2) also designs again a point that a tighter bound beat (the first point
    # of a later chain starts from the structured seeds only); here the later chain starts at 13,
    # whose margin (0.2059 s) is above every point of the first chain, so no point is designed
    # again and the parts are the sweep's points as they are
    parts = [shared(part, say) for part in SWEEP_PARTS]
    # the chains run side by side: the sweep's wall time is its longest chain's
    chain_of = {M: k for k, chain in enumerate(SWEEP_CHAINS) for M in chain}
    chain_time = [0.0] * len(SWEEP_CHAINS)
    for part in parts:
        chain_time[chain_of[part.points[0].bound]] += part.wall_time
    return join_sweeps(parts, wall_time=max(chain_time))


def _compute_table_designs(say: Callable[[str], None]) -> tuple[DesignResult | None, ...]:
    out = []
    for label, z, order, M in TABLE_CASES:
        if is_sweep_case(z, order, M):
            out.append(None)  # read from the sweep
            continue
        say(f"design: z = {z}, {label}")
        out.append(design(paper_plant(z), order=order, max_sensitivity=M, **TABLE_SETTINGS))
    return tuple(out)


#: The shared computations by name, longest first.
SHARED_JOBS: dict[str, Callable[[Callable[[str], None]], Any]] = {
    **{part: (lambda say, part=part: _compute_sweep_part(part, say)) for part in SWEEP_PARTS},
    "table_designs": _compute_table_designs,
    "sweep": _compute_sweep,
}
#: The shared computations each shared computation reads (computed before it, handed to it).
SHARED_NEEDS: dict[str, tuple[str, ...]] = {
    **{part: (before,) for part, (_, before) in SWEEP_PARTS.items() if before is not None},
    "sweep": tuple(SWEEP_PARTS),
}

_MEMO: dict[str, Any] = {}
#: In a job of the parallel report: the shared computations it may read (None: any, computed on demand).
_ALLOWED: set[str] | None = None


def shared(name: str, progress: Callable[[str], None] | None = None) -> Any:
    """The shared computation ``name`` of :data:`SHARED_JOBS` (computed on the first call, then reused).

    Parameters
    ----------
    name : str
        A key of :data:`SHARED_JOBS`.
    progress : callable, optional
        ``progress(message)`` for its lines (used by the call that computes it).

    Returns
    -------
    object
        What the computation returns.
    """
    if name not in _MEMO:
        if _ALLOWED is not None and name not in _ALLOWED:
            raise SynthError(f"shared computation {name!r} read by a job of the report that does not declare "
                             "it (a section's NEEDS, a shared computation's SHARED_NEEDS)")
        _MEMO[name] = SHARED_JOBS[name](progress or (lambda msg: None))
    return _MEMO[name]


def begin_job(values: dict[str, Any], computes: str | None = None) -> None:
    """Make this process a job of the parallel report: it holds exactly ``values`` (and computes ``computes``).

    What the process held from an earlier job is dropped, and reading any other
    shared computation raises, so a job that forgot one in its ``NEEDS`` fails
    instead of silently computing it again.

    Parameters
    ----------
    values : dict
        Name -> value of the shared computations the job needs (computed by other jobs).
    computes : str, optional
        The shared computation the job computes (none for a section).
    """
    global _ALLOWED
    _MEMO.clear()
    for name, value in values.items():
        adopt(name, value)
    _ALLOWED = set(values) | ({computes} if computes is not None else set())


def adopt(name: str, value: Any) -> None:
    """Hand this process the value of ``name`` computed elsewhere (another process of the report).

    Parameters
    ----------
    name : str
        A key of :data:`SHARED_JOBS`.
    value : object
        Its value.
    """
    if name not in SHARED_JOBS:
        raise KeyError(f"unknown shared computation {name!r}")
    _MEMO[name] = value


def report_sweep(progress=None) -> ParetoResult:
    """The report's Pareto sweep at ``z = 1.281`` (computed on the first call, then reused).

    Parameters
    ----------
    progress : callable, optional
        ``progress(message)`` for the sweep's lines (used by the call that computes it).

    Returns
    -------
    ParetoResult
    """
    return shared("sweep", progress)


def table_designs(progress=None) -> tuple[DesignResult | None, ...]:
    """The design table's own designs, one per :data:`TABLE_CASES` entry (``None`` for a sweep point).

    Parameters
    ----------
    progress : callable, optional
        ``progress(message)`` for their lines (used by the call that computes them).

    Returns
    -------
    tuple
    """
    return shared("table_designs", progress)


def sweep_part_of(bound: float) -> str | None:
    """The part of :data:`SWEEP_PARTS` that designs the sweep's point at ``bound`` (``None`` if not swept).

    Parameters
    ----------
    bound : float
        A bound on ``||S||_inf``.
    """
    for part, (bounds, _) in SWEEP_PARTS.items():
        if any(abs(b - bound) <= 1e-12 * bound for b in bounds):
            return part
    return None


def sweep_part(bound: float, progress=None) -> ParetoResult | None:
    """The part of the report's sweep that designs its point at ``bound`` (``None`` if not swept).

    Parameters
    ----------
    bound : float
        A bound of :data:`SWEEP_BOUNDS`.
    progress : callable, optional
        ``progress(message)`` for the part's lines (used by the call that computes it).

    Returns
    -------
    ParetoResult or None
        A sweep result holding the part's points only.
    """
    part = sweep_part_of(bound)
    return None if part is None else shared(part, progress)


def sweep_point(bound: float, progress=None):
    """The point of :func:`report_sweep` at ``bound`` (``None`` if the bound is not swept).

    Reads only the part of the sweep that designs it (:func:`sweep_part_of`),
    so a section that reads one point needs only that part.

    Parameters
    ----------
    bound : float
        A bound of :data:`SWEEP_BOUNDS`.
    progress : callable, optional
        ``progress(message)`` for the lines of the part (used by the call that computes it).

    Returns
    -------
    ParetoPoint or None
    """
    res = sweep_part(bound, progress)
    for p in res.points if res is not None else ():
        if abs(p.bound - bound) <= 1e-12 * bound:
            return p
    return None
