"""Feasibility before work: goals below their floor for every stabilizing controller.

A bound on a closed-loop norm that no stabilizing controller (stable or not,
any order) meets is refused before the first NLP with
:class:`~synth.errors.InfeasibleError` naming the floor (the CLI exits with
status 3):

* ``||S||_inf``: the Nevanlinna-Pick floor (:func:`synth.limits.sensitivity_floor`;
  the solver checks the bound on ``S`` itself with the same floor),
* ``||K S||_inf``: Glover's floor ``1 / sigma_min`` of the mirrored
  antistable part (:func:`synth.limits.control_sensitivity_floor`),
* ``||T||_inf``: the Nevanlinna-Pick floor with ``T(p) = 1``, ``T(z) = 0``
  (:func:`synth.limits.complementary_floor`),

and the same floors divided by ``|W|`` for a :class:`~synth.design.goals.WeightedBound`
with a constant weight.
"""

from __future__ import annotations

from typing import Sequence

from ..errors import InfeasibleError
from ..lti import Rational
from .goals import Goal, MaxComplementarySensitivity, MaxControlSensitivity, MaxSensitivity, WeightedBound

__all__ = ["check_goal_floors", "goal_floor"]

_FLOOR_RTOL = 1e-9


def goal_floor(plant: Rational, goal: Goal) -> tuple[float, str] | None:
    """The infimum of the goal's figure over every stabilizing controller, when one is known.

    Parameters
    ----------
    plant : Rational
        The plant.
    goal : Goal
        The goal.

    Returns
    -------
    tuple of (float, str) or None
        ``(floor, method)`` in the goal's own units (for a weighted bound the
        floor of ``||W X||``), ``None`` when no floor applies.
    """
    from ..limits import complementary_floor, control_sensitivity_floor, sensitivity_floor

    funs = {"S": sensitivity_floor, "T": complementary_floor, "KS": control_sensitivity_floor}
    if isinstance(goal, (MaxSensitivity, MaxControlSensitivity, MaxComplementarySensitivity)):
        fl = funs[goal.signal](plant)
        return float(fl.floor), fl.method
    if isinstance(goal, WeightedBound) and goal.signal in funs and len(goal.num) == 1 and len(goal.den) == 1:
        fl = funs[goal.signal](plant)
        return abs(goal.num[0] / goal.den[0]) * float(fl.floor), fl.method
    return None


def check_goal_floors(plant: Rational, goals: Sequence[Goal]) -> None:
    """Raise :class:`~synth.errors.InfeasibleError` for a goal at or below its floor.

    Parameters
    ----------
    plant : Rational
        The plant.
    goals : sequence of Goal
        The goals of the design.

    Raises
    ------
    InfeasibleError
        Naming the goal, its bound and the floor.
    """
    for g in goals:
        fl = goal_floor(plant, g)
        if fl is not None and g.bound <= fl[0] * (1 + _FLOOR_RTOL):
            raise InfeasibleError(
                f"goal {g.describe()} is below its floor {fl[0]:.6g} ({fl[1]}): no stabilizing controller reaches it")
