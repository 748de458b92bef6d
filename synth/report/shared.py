"""Designs the report needs in more than one section, computed once per process.

The design table quotes the third-order designs at ``||S||_inf <= 13`` and
``<= 20`` at ``z = 1.281``; the Pareto sweep designs exactly those (same plant,
order, structure and bounds) as two of its points.  :func:`report_sweep` runs
the sweep once and both sections read it, so ``synth reproduce`` designs each
(plant, order, bound) once.
"""

from __future__ import annotations

import functools

from ..pareto import ParetoResult, pareto_sweep
from ..problems import load
from .paths import problem_path

__all__ = ["SWEEP_BOUNDS", "SWEEP_ORDER", "SWEEP_SETTINGS", "report_sweep", "sweep_point"]

#: Bounds of the report's sweep (geometric 6..40); 13 and 20 are also rows of the design table.
SWEEP_BOUNDS = (6.0, 7.0, 8.5, 10.0, 13.0, 20.0, 40.0)
SWEEP_ORDER = 3
#: Settings of every point: two starts, stop on convergence (the default), a 30 s cap per point.
#: On an unloaded machine the points reach the front quoted in the README; under heavy load the
#: cap binds earlier and points can fall short (at load average 8 on 2 cores: M = 7 gave 0.0520 s
#: instead of 0.0542 s).  Without binding caps (600 s) the same sweep reached the quoted front
#: under that load but took about 20 to 70 s of CPU per point (300 s in all).
SWEEP_SETTINGS = {"structure": "general", "starts": 2, "seed": 0, "time_limit": 30.0}


@functools.lru_cache(maxsize=1)
def _sweep() -> ParetoResult:
    P = load(problem_path("c3.toml")).plant
    return pareto_sweep(P, SWEEP_BOUNDS, order=SWEEP_ORDER, progress=_say, **SWEEP_SETTINGS)


def _say(msg: str) -> None:
    if _PROGRESS[0] is not None:
        _PROGRESS[0](f"pareto: {msg}")


_PROGRESS: list = [None]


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
    _PROGRESS[0] = progress
    try:
        return _sweep()
    finally:
        _PROGRESS[0] = None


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
