"""Results of the one-block solvers: the maximal delay at a level and ``gamma_h`` at a delay."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..core.display import Display
from ..core.status import SolveStatus

__all__ = ["HmaxResult", "GammaResult"]


@dataclass(frozen=True, kw_only=True)
class HmaxResult(Display):
    """Maximal tolerable delay at a level.

    Attributes
    ----------
    h_max : float
        Seconds.  ``0.0`` when infeasible, ``inf`` when unbounded.
    level : float
        The threshold ``L`` in ``gamma_h < L`` (the paper's small-gain bound is 1).
    status : SolveStatus
        ``OK``, ``INFEASIBLE`` (``L <= max(|R(inf)|, gamma_0)``: no ``h > 0``),
        ``UNBOUNDED`` (``||R||_inf < L``: every delay) or ``CAPPED`` (no root
        up to ``h_max``, the requested ``h_cap`` or the delay the scan reached
        within its step budget: the true value is at least ``h_max``).
    reason : str
        A sentence explaining the status.
    method : str
        ``"exact"``, ``"pade"`` or ``"convex"``.
    gamma0 : float
        ``gamma_h`` at ``h = 0``.
    feedthrough : float
        ``|R(inf)|``, the essential norm for ``h > 0``.
    evaluations : int
        Matrix-function evaluations (exact) or solves (cross-checks).
    details : dict
        Method-specific extras (Padé order, basis size, ...).
    """

    _headline = (("h_max", "s"), "status", "level", "method")

    h_max: float
    level: float
    status: SolveStatus
    reason: str
    method: str
    gamma0: float
    feedthrough: float
    evaluations: int = 0
    details: dict = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        """Whether some delay ``h > 0`` meets the level."""
        return self.status != SolveStatus.INFEASIBLE

    def to_dict(self) -> dict:
        """Every field as plain values."""
        return {
            "h_max": self.h_max,
            "level": self.level,
            "status": self.status.value,
            "reason": self.reason,
            "method": self.method,
            "gamma0": self.gamma0,
            "feedthrough": self.feedthrough,
            "evaluations": self.evaluations,
            "details": dict(self.details),
        }


@dataclass(frozen=True, kw_only=True)
class GammaResult(Display):
    """``gamma_h`` for one delay.

    Attributes
    ----------
    gamma : float
        ``inf_Q ||R - e^{-hs} N Q||_inf``.
    h : float
        Delay (s).
    method : str
        ``"exact"``, ``"pade"`` or ``"convex"`` (the last is an upper bound).
    gamma0 : float
        Value at ``h = 0``.
    status : SolveStatus
        ``OK``; ``UPPER_BOUND`` for the convex method.
    details : dict
        Method-specific extras.
    """

    _headline = ("gamma", ("h", "s"), "status", "method")

    gamma: float
    h: float
    method: str
    gamma0: float
    status: SolveStatus = SolveStatus.OK
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Every field as plain values."""
        return {"gamma": self.gamma, "h": self.h, "method": self.method, "gamma0": self.gamma0,
                "status": self.status.value, "details": dict(self.details)}
