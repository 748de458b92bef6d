"""One result holding every limit of a plant: the three floors and the delay-margin ceilings."""

from __future__ import annotations

from dataclasses import dataclass

from ..core.display import Display
from ..core.status import SolveStatus
from ..lti import SystemLike
from .ceiling import CeilingResult, delay_margin_ceiling
from .floors import (
    FloorResult,
    complementary_floor,
    control_sensitivity_floor,
    sensitivity_floor,
)
from .points import InterpolationData, interpolation_data

__all__ = ["LimitsResult", "limits"]


@dataclass(frozen=True, kw_only=True)
class LimitsResult(Display):
    """Every certified limit of a plant.

    Attributes
    ----------
    data : InterpolationData
        The open right-half-plane poles and zeros the limits come from.
    sensitivity, complementary, control_sensitivity : FloorResult
        Floors of ``||S||``, ``||T||`` and ``||KS||`` over stabilizing controllers.
    ceiling : CeilingResult
        The delay-margin ceiling without norm bounds.
    bounded_ceiling : CeilingResult or None
        The ceiling under the given bounds (``None`` without bounds).
    status : SolveStatus
        ``INFEASIBLE`` when a bound is below its floor, else the unbounded ceiling's status.
    """

    _headline = ("sensitivity_floor", "complementary_floor", "control_sensitivity_floor", ("ceiling_value", "s"), ("bounded_ceiling_value", "s"), "status")

    data: InterpolationData
    sensitivity: FloorResult
    complementary: FloorResult
    control_sensitivity: FloorResult
    ceiling: CeilingResult
    bounded_ceiling: CeilingResult | None
    status: SolveStatus

    @property
    def sensitivity_floor(self) -> float:
        """Floor of ``||S||_inf`` over stabilizing controllers."""
        return self.sensitivity.floor

    @property
    def complementary_floor(self) -> float:
        """Floor of ``||T||_inf`` over stabilizing controllers."""
        return self.complementary.floor

    @property
    def control_sensitivity_floor(self) -> float:
        """Floor of ``||KS||_inf`` over stabilizing controllers."""
        return self.control_sensitivity.floor

    @property
    def ceiling_value(self) -> float:
        """The delay-margin ceiling without norm bounds (s)."""
        return self.ceiling.ceiling

    @property
    def bounded_ceiling_value(self) -> float | None:
        """The delay-margin ceiling under the given bounds (s; ``None`` without bounds)."""
        return None if self.bounded_ceiling is None else self.bounded_ceiling.ceiling

    def to_dict(self) -> dict:
        return {
            "status": self.status.value,
            **self.data.to_dict(),
            "floors": {"sensitivity": self.sensitivity.to_dict(), "complementary": self.complementary.to_dict(),
                       "control_sensitivity": self.control_sensitivity.to_dict()},
            "ceiling": _without_points(self.ceiling.to_dict()),
            "bounded_ceiling": None if self.bounded_ceiling is None else _without_points(self.bounded_ceiling.to_dict()),
        }


def _without_points(d: dict) -> dict:
    return {k: v for k, v in d.items() if k not in ("rhp_poles", "rhp_zeros", "axis_poles", "axis_zeros")}


def limits(plant: SystemLike, *, max_sensitivity: float | None = None,
           max_control_sensitivity: float | None = None) -> LimitsResult:
    """Floors of ``||S||``, ``||T||``, ``||KS||`` and the delay-margin ceiling of a plant.

    Parameters
    ----------
    plant : SystemLike
        A proper SISO plant (distinct open right-half-plane poles and zeros).
    max_sensitivity : float, optional
        Bound on ``||S||_inf`` for :attr:`LimitsResult.bounded_ceiling`.
    max_control_sensitivity : float, optional
        Bound on ``||KS||_inf`` for :attr:`LimitsResult.bounded_ceiling`.

    Returns
    -------
    LimitsResult
    """
    data: InterpolationData = interpolation_data(plant)
    ceil = delay_margin_ceiling(data.plant)
    bounded = None
    status = ceil.status
    if max_sensitivity is not None or max_control_sensitivity is not None:
        bounded = delay_margin_ceiling(data.plant, max_sensitivity=max_sensitivity,
                                       max_control_sensitivity=max_control_sensitivity)
        if bounded.status == SolveStatus.INFEASIBLE:
            status = SolveStatus.INFEASIBLE
    return LimitsResult(data=data, sensitivity=sensitivity_floor(data), complementary=complementary_floor(data),
                        control_sensitivity=control_sensitivity_floor(data), ceiling=ceil,
                        bounded_ceiling=bounded, status=status)
