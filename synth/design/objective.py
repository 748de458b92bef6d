"""The other objective: minimize one norm subject to a required delay margin.

``objective = "ks"`` (or ``"s"``, ``"t"``, ``"controller_gain"``) with
``min_delay_margin = H`` asks for the smallest ``||K S||_inf`` (resp.
``||S||``, ``||T||``, ``||C||``) of a stable controller whose exact delay
margin is at least ``H``, under the other goals.  It is solved on top of the
delay-margin engine by a bisection in ``ln`` of the bound (an epsilon-constraint
in the other direction): a first design without a bound on that norm gives an
upper end (its exact norm, when its margin reaches ``H``), the floor of the
norm over every stabilizing controller (:mod:`synth.design.feasibility`) the
lower end, and each step designs under the geometric mean, warm-started from
the best verified controllers so far.  Every answer is a verified design; the
bound reported is the exact norm of the returned controller.  A bisection
between local optima is a heuristic for the minimum: what is certified is that
the returned controller meets every goal and the margin, not that no smaller
norm is possible (the floor is certified).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable, Sequence

from ..errors import SynthError
from .goals import MaxComplementarySensitivity, MaxControllerGain, MaxControlSensitivity

__all__ = ["OBJECTIVES", "minimize_norm"]

#: ``objective`` values: the default, and the norms that can be minimized (-> figure attribute).
OBJECTIVES = {"delay_margin": None, "s": "sensitivity", "ks": "control_sensitivity",
              "t": "complementary_sensitivity", "controller_gain": "controller_norm"}
_GOAL = {"ks": MaxControlSensitivity, "t": MaxComplementarySensitivity, "controller_gain": MaxControllerGain}


def _with_bound(settings, objective: str, level: float | None):
    goals = tuple(g for g in settings.goals if not isinstance(g, _GOAL.get(objective, ())))
    if objective == "s":
        return settings.replace(max_sensitivity=level, goals=goals, objective="delay_margin",
                                min_delay_margin=None)
    extra = () if level is None else (_GOAL[objective](level),)
    return settings.replace(goals=goals + extra, objective="delay_margin", min_delay_margin=None)


def minimize_norm(plant, settings, *, extra_seeds: Sequence = (),
                  progress: Callable[[str], None] | None = None):
    """The smallest norm ``settings.objective`` with a delay margin of at least ``settings.min_delay_margin``.

    Parameters
    ----------
    plant : SystemLike
        The plant.
    settings : DesignSettings
        With ``objective`` one of ``"s"``, ``"ks"``, ``"t"``, ``"controller_gain"``
        and ``min_delay_margin`` set; ``objective_steps`` bisection steps.
    extra_seeds : sequence of (name, controller)
        More seeds for every design.
    progress : callable, optional
        ``progress(message)``, one line per design.

    Returns
    -------
    DesignResult
        The best verified design meeting the margin (``stats["objective"]``
        lists every level tried); when none does, the first design with
        ``status`` ``"unverified"`` and the reason.
    """
    from ..core.status import DesignStatus
    from ..lti import as_rational
    from .feasibility import goal_floor
    from .goals import MaxSensitivity
    from .solver import MultiStartSolver

    obj, H = settings.objective, settings.min_delay_margin
    if obj not in OBJECTIVES or obj == "delay_margin" or H is None:
        raise SynthError("minimize_norm needs objective in s, ks, t, controller_gain and min_delay_margin")
    say = progress or (lambda m: None)
    attr = OBJECTIVES[obj]
    P = as_rational(plant, "plant")
    cls = {"s": MaxSensitivity, **_GOAL}[obj]
    fl = goal_floor(P, cls(1.0)) if obj != "controller_gain" else None
    lo = fl[0] if fl is not None else 0.0
    tried: list[dict] = []
    seeds = list(extra_seeds)

    def run(level):
        res = MultiStartSolver(P, _with_bound(settings, obj, level), extra_seeds=tuple(seeds)).solve()
        fig = res.figures
        value = float(getattr(fig, attr)) if fig is not None else math.inf
        ok = res.status == DesignStatus.VERIFIED and res.delay_margin >= H
        tried.append({"bound": level, "value": value, "delay_margin": res.delay_margin, "meets": ok})
        say(f"{obj} <= {level if level is not None else 'none'}: margin {res.delay_margin:.5g} s, "
            f"{obj} {value:.5g}, {'meets' if ok else 'misses'} {H:g} s")
        if res.status == DesignStatus.VERIFIED and res.controller is not None:
            seeds.append((f"{obj} level {len(tried)}", res.controller))
        return res, value, ok

    first, value, ok = run(None)
    if not ok:
        reason = (f"no verified design reaches the delay margin {H:g} s even without a bound on {obj}"
                  + (f" ({first.reason})" if first.reason else ""))
        return dataclasses.replace(first, status=DesignStatus.UNVERIFIED, reason=reason,
                                   stats={**first.stats, "objective": tried})
    best, hi = first, value
    for _ in range(settings.objective_steps):
        mid = math.sqrt(max(lo, hi * 1e-6) * hi) if lo > 0 else hi / 4.0
        if mid <= lo * (1 + 1e-9) or mid >= hi * (1 - 1e-9):
            break
        res, value, ok = run(mid)
        if ok and value < hi:
            best, hi = res, value
        else:
            lo = mid
    return dataclasses.replace(best, stats={**best.stats, "objective": tried})
