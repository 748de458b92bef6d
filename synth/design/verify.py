"""Exact verification of a designed controller (never a frequency grid alone).

Every figure comes from :mod:`synth.analysis`: the controller's poles, the
closed-loop poles at zero delay, the delay margin from the exact crossover
frequencies, the stability intervals up to a horizon past the margin, and
``||S||_inf`` by the Hamiltonian method.  Beside them every result carries
every figure of the loop whatever goals were set (:class:`LoopFigureSet`:
``||S||``, ``||T||``, ``||KS||``, ``|C(inf)|``, ``||C||_inf``, the largest
controller pole, the gain crossovers, the gain and phase margins, the slowest
closed-loop root's decay rate and the smallest closed-loop damping) and the exact
check of every tuning goal (:class:`synth.design.goals.GoalCheck`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


from ..analysis import delay_margin, peak_sensitivity, stability_intervals
from ..errors import InvalidSystemError
from ..loop import is_stable
from ..lti import SystemLike, as_rational, series
from .goals import Goal, LoopFigures, damping, decay_rate
from .scaling import loop_of

__all__ = ["Verification", "LoopFigureSet", "loop_figures", "verify_controller"]


def _finite_or_none(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


@dataclass(frozen=True, kw_only=True)
class LoopFigureSet:
    """Every exact figure of a loop ``P C`` at zero delay, whatever goals were set.

    Attributes
    ----------
    delay_margin : float
        Exact delay margin (s).
    sensitivity, complementary_sensitivity, control_sensitivity : float
        ``||S||_inf``, ``||T||_inf``, ``||K S||_inf`` (Hamiltonian; ``inf`` when unstable).
    controller_high_frequency_gain : float
        ``|C(inf)|``.
    controller_norm : float
        ``||C||_inf``.
    controller_pole_magnitude : float
        Largest ``|p|`` over the controller poles (rad/s).
    gain_crossover_frequencies : tuple of float
        Every ``w > 0`` with ``|L(jw)| = 1`` (rad/s).
    phase_margins_deg : tuple of float
        The phase margin at each gain crossover (degrees).
    gain_margins : tuple of float
        ``1 / |L|`` at each phase crossover.
    gain_margin : float
        The smallest destabilizing gain factor ``min_i max(g_i, 1 / g_i)`` (``inf`` without phase crossover).
    phase_margin_deg : float
        The smallest ``|phase margin|`` (degrees; 180 without gain crossover).
    closed_loop_decay_rate : float
        ``-max Re`` of the closed-loop roots at zero delay (rad/s; the slowest
        time constant is its inverse; negative when unstable).
    closed_loop_damping : float
        The smallest damping ``-Re r / |r|`` of the complex closed-loop roots (1 without any).
    goals : tuple of GoalCheck
        The exact check of every goal (``active``: binding at this point).
    """

    delay_margin: float
    sensitivity: float
    complementary_sensitivity: float
    control_sensitivity: float
    controller_high_frequency_gain: float
    controller_norm: float
    controller_pole_magnitude: float
    gain_crossover_frequencies: tuple
    phase_margins_deg: tuple
    gain_margins: tuple
    gain_margin: float
    phase_margin_deg: float
    closed_loop_decay_rate: float
    closed_loop_damping: float
    goals: tuple = field(default=())

    @property
    def active_goals(self) -> tuple[str, ...]:
        """The goals binding at this point."""
        return tuple(g.goal for g in self.goals if g.active)

    def to_dict(self) -> dict:
        return {
            "delay_margin": self.delay_margin,
            "sensitivity": self.sensitivity,
            "complementary_sensitivity": self.complementary_sensitivity,
            "control_sensitivity": self.control_sensitivity,
            "controller_high_frequency_gain": self.controller_high_frequency_gain,
            "controller_norm": self.controller_norm,
            "controller_pole_magnitude": self.controller_pole_magnitude,
            "gain_crossover_frequencies": list(self.gain_crossover_frequencies),
            "phase_margins_deg": list(self.phase_margins_deg),
            "gain_margins": list(self.gain_margins),
            "gain_margin": self.gain_margin,
            "phase_margin_deg": self.phase_margin_deg,
            "closed_loop_decay_rate": self.closed_loop_decay_rate,
            "closed_loop_damping": self.closed_loop_damping,
            "goals": [g.to_dict() for g in self.goals],
            "active_goals": list(self.active_goals),
        }


def loop_figures(plant: SystemLike, controller: SystemLike, goals: tuple = (), *,
                 delay_margin: float | None = None) -> LoopFigureSet:
    """Every figure of the loop and the check of every goal, exactly.

    Parameters
    ----------
    plant, controller : SystemLike
        The plant and a stable controller.
    goals : tuple of Goal
        The goals to check.
    delay_margin : float, optional
        The delay margin if already known (else computed).

    Returns
    -------
    LoopFigureSet
    """
    P = as_rational(plant, "plant")
    C = as_rational(controller, "controller")
    figs = LoopFigures(P, C)
    n = figs.norms()
    m = figs.margins(0.0)
    gms = [max(g, 1.0 / g) for g in m.gain_margins if g > 0]
    dm = float(m.delay_margin) if delay_margin is None else float(delay_margin)
    checks = tuple(g.check(figs) for g in goals if isinstance(g, Goal))
    roots = figs.closed_loop_roots()
    return LoopFigureSet(
        delay_margin=dm, sensitivity=float(n.sensitivity), complementary_sensitivity=float(n.complementary_sensitivity),
        control_sensitivity=float(n.control_sensitivity),
        controller_high_frequency_gain=float(n.controller_high_frequency_gain),
        controller_norm=float(n.controller), controller_pole_magnitude=float(n.controller_pole_magnitude),
        gain_crossover_frequencies=m.gain_crossover_frequencies, phase_margins_deg=m.phase_margins_deg,
        gain_margins=m.gain_margins, gain_margin=min(gms) if gms else math.inf,
        phase_margin_deg=min((abs(p) for p in m.phase_margins_deg), default=180.0),
        closed_loop_decay_rate=decay_rate(roots), closed_loop_damping=damping(roots), goals=checks)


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
    figures : LoopFigureSet or None
        Every figure of the loop and the exact check of every goal (``None``
        when the loop is unstable at zero delay or the controller unstable).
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
    figures: LoopFigureSet | None = None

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
            "figures": self.figures.to_dict() if self.figures is not None else None,
        }


def verify_controller(plant: SystemLike, controller: SystemLike, max_sensitivity: float | None = None,
                      sensitivity_rtol: float = 1e-9, goals: tuple = ()) -> Verification:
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
    goals : tuple of Goal
        Tuning goals to check exactly (each one unmet fails the verification).

    Returns
    -------
    Verification
    """
    P = as_rational(plant, "plant")
    C = as_rational(controller, "controller")
    poles = tuple(complex(p) for p in C.poles())
    c_stable = is_stable(C, "controller")  # exact: a pole within round-off of the axis on its true side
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
    figures = None
    if dm.stable_at_zero and c_stable:
        figures = loop_figures(P, C, tuple(goals), delay_margin=margin)
        for chk in figures.goals:
            if not chk.met:
                reasons.append(f"goal {chk.goal} not met ({chk.value:.6g})")
    elif goals:
        reasons.append("goals not checked (unstable loop or controller)")
    return Verification(controller_poles=poles, controller_stable=c_stable, stable_at_zero=bool(dm.stable_at_zero),
                        delay_margin=margin, intervals=intervals, horizon=horizon, peak_sensitivity=peak,
                        max_sensitivity=max_sensitivity, verified=not reasons, reason="; ".join(reasons),
                        figures=figures)
