"""The report's long computations, each computed once per report and read by the sections.

The design table quotes the third-order designs at ``||S||_inf <= 13`` and
``<= 20`` at ``z = 1.281``; the Pareto sweep designs exactly those (same plant,
order, structure and bounds) as two of its points, so both sections read the
one sweep.  The table's other designs are a shared computation too, so the
table section only assembles.

Each entry of :data:`SHARED_JOBS` is a computation a section can declare in
its module attribute ``NEEDS``; :func:`synth.report.build_report` runs them
first, in their own processes when the report runs in parallel, and hands the
results to the sections that need them (:func:`adopt`).  Run serially, the
first call of :func:`shared` computes the value and later calls reuse it.
Either way the value does not depend on where it is computed: every budget
that decides a design is counted in IPOPT iterations (exactly reproducible),
the CPU and wall budgets are caps set above them.
"""

from __future__ import annotations

from typing import Any, Callable

from ..design import DesignResult, design
from ..pareto import ParetoResult, pareto_sweep
from ..plants import paper_plant
from ..problems import load
from .paths import problem_path

__all__ = ["SWEEP_BOUNDS", "SWEEP_ORDER", "SWEEP_SETTINGS", "SWEEP_POINT_SETTINGS", "SWEEP_CHAINS", "TABLE_CASES", "TABLE_SETTINGS", "SHARED_JOBS",
           "shared", "adopt", "report_sweep", "sweep_point", "table_designs", "is_sweep_case"]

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
#: The sweep runs as two warm-started chains (bounds 6..10 and 13..40) in two processes.
SWEEP_CHAINS = 2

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


def _compute_sweep(say: Callable[[str], None]) -> ParetoResult:
    P = load(problem_path("c3.toml")).plant
    return pareto_sweep(P, SWEEP_BOUNDS, order=SWEEP_ORDER, progress=lambda m: say(f"pareto: {m}"),
                        chains=SWEEP_CHAINS, point_settings=SWEEP_POINT_SETTINGS, **SWEEP_SETTINGS)


def _compute_table_designs(say: Callable[[str], None]) -> tuple[DesignResult | None, ...]:
    out = []
    for label, z, order, M in TABLE_CASES:
        if is_sweep_case(z, order, M):
            out.append(None)  # read from the sweep
            continue
        say(f"design: z = {z}, {label}")
        out.append(design(paper_plant(z), order=order, max_sensitivity=M, **TABLE_SETTINGS))
    return tuple(out)


#: The shared computations by name, longest first (the order the parallel report starts them).
SHARED_JOBS: dict[str, Callable[[Callable[[str], None]], Any]] = {
    "sweep": _compute_sweep,
    "table_designs": _compute_table_designs,
}

_MEMO: dict[str, Any] = {}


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
        _MEMO[name] = SHARED_JOBS[name](progress or (lambda msg: None))
    return _MEMO[name]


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


def sweep_point(bound: float, progress=None):
    """The point of :func:`report_sweep` at ``bound`` (``None`` if the bound is not swept).

    Parameters
    ----------
    bound : float
        A bound of :data:`SWEEP_BOUNDS`.
    progress : callable, optional
        Passed to :func:`report_sweep`.

    Returns
    -------
    ParetoPoint or None
    """
    for p in report_sweep(progress).points:
        if abs(p.bound - bound) <= 1e-12 * bound:
            return p
    return None
