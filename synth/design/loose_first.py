"""Continuation in the effort goals: design without them first, then seed the design from that optimum.

A tight bound on ``||KS||_inf``, ``||C||_inf``, a roll-off or ``||T||_inf`` is
far from every structured seed (their ``||KS||`` is about 1e9 on the paper's
plant), and a local search that has to bring the bound down by six decades
ends in a poor local optimum.  The loop that maximizes the margin without the
bound, though, keeps what the margin needs at low frequency and spends its
gain far above the bandwidth, where moving its fastest poles down
(:mod:`synth.design.goal_seeds`) meets the bound at little cost in margin.
So :func:`loose_first_design` runs the design without the upper goals other
than ``||S||`` (the lower ones, gain and phase margins, stay) on a share
``loose_share`` of the budget, and passes its verified optimum as a seed to
the design with every goal, whose solver turns every seed into moved-pole
variants judged on their exact figures.  The first design is memoized per
process (plant, settings but the seed), so a sweep over goal levels runs it once.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Callable, Sequence

import numpy as np

from ..core.status import DesignStatus
from ..lti import as_rational
from .feasibility import check_goal_floors
from .goal_seeds import CONTINUATION_SEED, has_effort_goals
from .goals import MaxSensitivity
from .settings import DesignSettings
from .solver import DesignResult, MultiStartSolver

__all__ = ["loose_settings", "loose_first_design", "uses_loose_first", "check_loose_first", "MIN_FINAL_SHARE"]

#: The design with every goal keeps at least this share of the time limit.
MIN_FINAL_SHARE = 0.25

_LOOSE: dict = {}


def uses_loose_first(settings: DesignSettings) -> bool:
    """Whether a one-plant design with ``settings`` runs :func:`loose_first_design`.

    Parameters
    ----------
    settings : DesignSettings
        The settings (``loose_share > 0``, an upper goal other than ``||S||``,
        the delay margin maximized).

    Returns
    -------
    bool
    """
    return (settings.loose_share > 0 and settings.objective == "delay_margin"
            and has_effort_goals(settings.other_goals))


def loose_settings(settings: DesignSettings) -> DesignSettings:
    """The settings of the first design: no upper goal but ``||S||``, ``loose_share`` of the budget.

    Parameters
    ----------
    settings : DesignSettings
        The settings of the design.

    Returns
    -------
    DesignSettings
    """
    goals = tuple(g for g in settings.goals if isinstance(g, MaxSensitivity) or not g.upper)
    tl = settings.time_limit * settings.loose_share
    return settings.replace(goals=goals, time_limit=tl, start_time_limit=min(settings.start_time_limit, tl),
                            loose_share=0.0)


def check_loose_first(plant, settings: DesignSettings) -> None:
    """Every check of the design before any work: the goals' floors, then the plant and the bound on ``||S||``.

    Parameters
    ----------
    plant : SystemLike
        One plant.
    settings : DesignSettings
        The settings.

    Raises
    ------
    InfeasibleError, NotStronglyStabilizableError, InvalidSystemError
        As :class:`~synth.design.solver.MultiStartSolver` does.
    """
    P = as_rational(plant, "plant")
    check_goal_floors(P, settings.other_goals)
    MultiStartSolver(P, loose_settings(settings))  # parity interlacing, the Nevanlinna-Pick floor (memoized)


def loose_first_design(plant, settings: DesignSettings, *, extra_seeds: Sequence = (),
                       progress: Callable[[str], None] | None = None) -> DesignResult:
    """Design without the upper goals first, then with every goal seeded by that optimum.

    Parameters
    ----------
    plant : SystemLike
        One plant.
    settings : DesignSettings
        The settings (``loose_share > 0`` and at least one upper goal other than ``||S||``).
    extra_seeds : sequence of (name, controller)
        More seeds of the design with every goal.
    progress : callable, optional
        ``progress(message)``.

    Returns
    -------
    DesignResult
        The design with every goal (its ``settings`` those given); ``stats["loose_design"]``
        has the first design's margin, status, wall time and whether it was memoized.
    """
    t0 = time.perf_counter()
    say = progress or (lambda msg: None)
    P = as_rational(plant, "plant")
    check_goal_floors(P, settings.other_goals)  # an infeasible goal fails before any work
    ls = loose_settings(settings)
    # memoized per plant and settings but the seed (a sweep over goal levels changes the seed per point)
    key = (tuple(np.asarray(P.num, float)), tuple(np.asarray(P.den, float)),
           repr(sorted((k, v) for k, v in ls.to_dict().items() if k != "seed")))
    cached = key in _LOOSE
    if not cached:
        say(f"design without the effort goals first ({ls.time_limit:.3g} s)")
        _LOOSE[key] = MultiStartSolver(P, ls, progress=progress).solve()
    loose = _LOOSE[key]
    seeds = tuple(extra_seeds)
    if loose.controller is not None and loose.status == DesignStatus.VERIFIED:
        seeds += ((CONTINUATION_SEED, loose.controller),)
        say(f"without the effort goals: margin {loose.delay_margin:.5g} s; seeding the design with every goal")
    left = max(settings.time_limit - (time.perf_counter() - t0), MIN_FINAL_SHARE * settings.time_limit)
    res = MultiStartSolver(P, settings.replace(time_limit=left), extra_seeds=seeds, progress=progress).solve()
    stats = dict(res.stats)
    stats["loose_design"] = {"delay_margin": loose.delay_margin, "status": str(loose.status),
                             "wall_time": loose.wall_time, "memoized": cached}
    return dataclasses.replace(res, settings=settings, stats=stats, wall_time=time.perf_counter() - t0)
