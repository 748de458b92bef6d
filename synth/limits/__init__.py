"""Certified limits of feedback for a SISO plant: what no LTI controller can beat.

* :func:`delay_margin_ceiling`: an upper bound on the delay margin of every
  finite-dimensional LTI controller (stable or not), optionally under bounds on
  ``||S||_inf`` and ``||KS||_inf`` (Pick tests; see :mod:`synth.limits.ceiling`).
* :func:`sensitivity_floor`, :func:`complementary_floor`,
  :func:`control_sensitivity_floor`: lower bounds on ``||S||``, ``||T||`` and
  ``||KS||`` over all stabilizing controllers (:mod:`synth.limits.floors`).
* :func:`limits`: all of them in one :class:`LimitsResult`.

Modules: ``points`` (interpolation data), ``pick`` (certified Pick tests and
extension intervals), ``joint`` (the joint Pick test of ``G`` and ``S`` under
``||S|| <= M``: a certified semidefinite relaxation), ``ceiling``, ``floors``,
``summary``.
"""

from .ceiling import CeilingResult, delay_margin_ceiling
from .floors import (
           FloorResult,
           complementary_floor,
           control_sensitivity_floor,
           sensitivity_floor,
)
from .points import InterpolationData, interpolation_data
from .summary import LimitsResult, limits

__all__ = ["CeilingResult", "FloorResult", "InterpolationData", "LimitsResult", "complementary_floor",
           "control_sensitivity_floor", "delay_margin_ceiling", "interpolation_data", "limits",
           "sensitivity_floor"]
