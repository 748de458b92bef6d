"""Exact verification of a designed controller (never a frequency grid alone).

Every figure comes from :mod:`synth.analysis`: the controller's poles, the
closed-loop poles at zero delay, the delay margin from the exact crossover
frequencies, the stability intervals up to a horizon past the margin, and
``||S||_inf`` by the Hamiltonian method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


from ..analysis import delay_margin, peak_sensitivity, stability_intervals
from ..errors import InvalidSystemError
from ..lti import SystemLike, as_rational, series
from .scaling import loop_of

__all__ = ["Verification", "verify_controller"]


@dataclass(frozen=True, kw_only=True)
class Verification:
    """Exact figures of one controller on one plant.

    Attributes
    ----------
    controller_poles : tuple of complex
        Poles of ``C``.
    controller_stable : bool
        All controller poles in the open left half plane.
    stable_at_zero : bool
        Closed loop stable without delay.
    delay_margin : float
        Exact delay margin (s); 0 when unstable at zero delay.
    intervals : tuple of (float, float)
        Delay intervals of stability in ``[0, horizon]`` (empty when the loop
        is unstable at zero delay).
    horizon : float
        Horizon of ``intervals`` (0 when they were not computed).
    peak_sensitivity : float
        ``||S||_inf`` at zero delay (inf if unstable).
    max_sensitivity : float or None
        The bound checked, if any.
    verified : bool
        Stable controller, stable loop, positive margin, first interval
        starting at 0 and ending at the margin, bound met.
    reason : str
        Why not verified ("" when verified).
    """

    controller_poles: tuple
    controller_stable: bool
    stable_at_zero: bool
    delay_margin: float
    intervals: tuple
    horizon: float
    peak_sensitivity: float
    max_sensitivity: float | None
    verified: bool
    reason: str

    def to_dict(self) -> dict:
        return {
            "controller_poles": [[float(p.real), float(p.imag)] for p in self.controller_poles],
            "controller_stable": self.controller_stable,
            "stable_at_zero": self.stable_at_zero,
            "delay_margin": self.delay_margin,
            "intervals": [list(iv) for iv in self.intervals],
            "horizon": self.horizon,
            "peak_sensitivity": self.peak_sensitivity,
            "stable": self.stable_at_zero,  # the JSON schema's flag beside a norm (docs/json.md)
            "max_sensitivity": self.max_sensitivity,
            "verified": self.verified,
            "reason": self.reason,
        }


def verify_controller(plant: SystemLike, controller: SystemLike, max_sensitivity: float | None = None,
                      sensitivity_rtol: float = 1e-9) -> Verification:
    """Re-check ``controller`` on ``plant`` with the exact analysis.

    Parameters
    ----------
    plant, controller : SystemLike
        The plant and the controller (a :class:`~synth.lti.Rational` is used as
        given, with its degrees).
    max_sensitivity : float, optional
        Bound on ``||S||_inf`` to check.
    sensitivity_rtol : float
        Relative tolerance on the bound.

    Returns
    -------
    Verification
    """
    P = as_rational(plant, "plant")
    C = as_rational(controller, "controller")
    poles = tuple(complex(p) for p in C.poles())
    c_stable = all(p.real < 0 for p in poles)
    # polynomial models: the loop by products of the coefficient arrays, with the degrees they
    # have (no coefficient dropped for its size); state-space models stay state space
    L = loop_of(P, C) if P.ss is None and C.ss is None else series(P, C)
    try:
        dm = delay_margin(L)
    except InvalidSystemError as exc:
        return Verification(controller_poles=poles, controller_stable=c_stable, stable_at_zero=False,
                            delay_margin=0.0, intervals=(), horizon=0.0, peak_sensitivity=math.inf,
                            max_sensitivity=max_sensitivity, verified=False, reason=str(exc))
    margin = float(dm.margin)
    if dm.stable_at_zero:
        horizon = 2.0 * margin if math.isfinite(margin) and margin > 0 else 1.0
        ivs = stability_intervals(L, horizon)
        intervals = tuple((float(iv.lower), float(iv.upper)) for iv in ivs.intervals)
    else:
        # not needed to reject the controller, and the interval count grows with
        # horizon x crossover frequency (a random controller with a crossover near
        # 1e8 rad/s took 30 s for a horizon of 1 s)
        horizon, intervals = 0.0, ()
    ps = peak_sensitivity(L) if dm.stable_at_zero else None
    peak = float(ps.peak) if ps is not None else math.inf
    reasons = []
    if not c_stable:
        reasons.append("controller has a pole in the closed right half plane")
    if not dm.stable_at_zero:
        reasons.append(f"closed loop unstable at zero delay ({dm.unstable_poles_at_zero} poles in the RHP)")
    elif not margin > 0:
        reasons.append("zero delay margin")
    if dm.stable_at_zero and margin > 0 and math.isfinite(margin):
        if not intervals or intervals[0][0] > 0 or abs(intervals[0][1] - margin) > 1e-9 * max(1.0, margin):
            reasons.append("stability intervals disagree with the delay margin")
    if max_sensitivity is not None and not peak <= max_sensitivity * (1 + sensitivity_rtol):
        reasons.append(f"||S||_inf = {peak:.6g} exceeds the bound {max_sensitivity:.6g}")
    return Verification(controller_poles=poles, controller_stable=c_stable, stable_at_zero=bool(dm.stable_at_zero),
                        delay_margin=margin, intervals=intervals, horizon=horizon, peak_sensitivity=peak,
                        max_sensitivity=max_sensitivity, verified=not reasons, reason="; ".join(reasons))
