"""Exact analysis of a reduced controller on the paper's plant, and a scalar gain tuning."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
import scipy.optimize as sopt

from ..core.display import Display
from ..core.serialize import controller_dict, norm
from ..analysis import delay_margin, peak_sensitivity, stability_intervals
from ..core.status import SolveStatus
from ..errors import SynthError
from ..loop import is_stable
from ..lti import coeffs_to_lists, series
from ..optimal import OptimalQ
from ..plants import paper_plant
from ..strong import DEFAULT_EPS
from .target import DEFAULT_BAND, band_grid, target_response

__all__ = ["ReducedController", "analyse_controller", "tune_gain"]


@dataclass(frozen=True, kw_only=True)
class ReducedController(Display):
    """A finite-order controller and its exact analysis on the paper's plant.

    Attributes
    ----------
    order : int
        Controller order (denominator degree).
    method : str
        ``"fit"``, ``"balred"`` or ``"pade"`` (``"+gain"`` appended when gain-tuned).
    controller : control.TransferFunction or None
        For the plant with the gain ``ko`` of the problem; ``None`` when unavailable.
    ko : float
        Plant gain the controller is for.
    stable : bool
        Controller poles all in the open left half plane.
    stable_at_zero : bool
        Closed loop stable without delay.
    delay_margin : float
        Exact (s); 0 when unstable at zero delay.
    intervals : tuple of (float, float)
        Every delay interval of closed-loop stability in ``[0, horizon]``.
    horizon : float
        Largest delay analysed (s).
    peak_sensitivity : float
        ``||S||_inf`` at zero delay (inf when the closed loop is unstable).
    fit_error : float
        Max relative error ``|C - C_target| / |C_target|`` over the band.
    stable_at_design_delay : bool
        Closed loop stable at the design delay ``h``.
    status : SolveStatus
        ``OK``; ``UNAVAILABLE`` when the method cannot give this order;
        ``ERROR`` when the exact analysis rejected the loop (``reason`` says why).
    reason : str
        Why the status is not ``OK`` (empty otherwise).
    details : dict
        Method details (iterations, Padé degree, requested order, ...).
    gain : float
        Scalar gain applied to the reduction (1 unless tuned).
    tuned : ReducedController or None
        The gain-tuned variant (:func:`tune_gain`), when computed.
    """

    _headline = ("order", "method", ("delay_margin", "s"), "peak_sensitivity", "stable", "status")

    order: int
    method: str
    controller: control.TransferFunction | None
    ko: float
    stable: bool
    stable_at_zero: bool
    delay_margin: float
    intervals: tuple[tuple[float, float], ...]
    horizon: float
    peak_sensitivity: float
    fit_error: float
    stable_at_design_delay: bool
    status: SolveStatus = SolveStatus.OK
    reason: str = ""
    details: dict = field(default_factory=dict)
    gain: float = 1.0
    tuned: "ReducedController | None" = None

    @classmethod
    def unavailable(cls, *, order: int, method: str, ko: float, reason: str, details: dict | None = None
                    ) -> "ReducedController":
        """The entry for an order the method cannot produce.

        Parameters
        ----------
        order : int
            Requested order.
        method : str
            Reduction method.
        ko : float
            Plant gain.
        reason : str
            Why no controller exists.
        details : dict, optional
            Method details.
        """
        return cls(order=order, method=method, controller=None, ko=ko, stable=False, stable_at_zero=False,
                   delay_margin=0.0, intervals=(), horizon=0.0, peak_sensitivity=math.inf, fit_error=math.inf,
                   stable_at_design_delay=False, status=SolveStatus.UNAVAILABLE, reason=reason,
                   details=dict(details or {}))

    def to_dict(self) -> dict:
        """Every field as plain values, in the JSON schema's names (docs/json.md).

        The controller is ``{"num", "den", "ko"}`` (``None`` without one);
        ``controller_stable`` says whether the controller itself is stable and
        ``stable`` whether the closed loop is stable without delay (the loop
        ``peak_sensitivity`` is the norm of; it is ``null`` when infinite).
        """
        out = {"order": self.order, "method": self.method, "status": self.status.value, "reason": self.reason,
               "ko": self.ko, "gain": self.gain,
               "controller": (controller_dict(coeffs_to_lists(self.controller), self.ko)
                              if self.controller is not None else None)}
        out.update({
            "controller_stable": self.stable, "stable": self.stable_at_zero, "stable_at_zero": self.stable_at_zero,
            "delay_margin": self.delay_margin,
            "intervals": [list(iv) for iv in self.intervals], "horizon": self.horizon,
            "peak_sensitivity": norm(self.peak_sensitivity), "fit_error": self.fit_error,
            "stable_at_design_delay": self.stable_at_design_delay, "details": dict(self.details),
        })
        if self.tuned is not None:
            out["tuned"] = self.tuned.to_dict()
        return out


def analyse_controller(Cr: control.TransferFunction, opt: OptimalQ, *, order: int, method: str,
                       band: tuple[float, float] = DEFAULT_BAND, tau: float | None = DEFAULT_EPS,
                       horizon: float | None = None, details: dict | None = None) -> ReducedController:
    """Exact analysis of a controller on the problem's plant (see :class:`ReducedController`).

    Parameters
    ----------
    Cr : control.TransferFunction
        The controller.
    opt : OptimalQ
        The exact optimal Q (its problem gives the plant and the design delay).
    order : int
        Order recorded in the result.
    method : str
        Method recorded in the result.
    band : (float, float)
        Band of the fit error (rad/s).
    tau : float or None
        Roll-off of the target.
    horizon : float, optional
        Largest delay for the stability intervals (default ``1.5 h_max``).
    details : dict, optional
        Method details recorded in the result.

    Returns
    -------
    ReducedController
        Status ``ERROR`` (with the reason) when the exact analysis rejects the
        loop, e.g. ``|L(inf)| >= 1``.
    """
    P = opt.problem
    plant = paper_plant(P.z, P.p1, P.p2, P.ko)
    Cr = control.tf(Cr) if not isinstance(Cr, control.TransferFunction) else Cr
    horizon = float(horizon if horizon is not None else 1.5 * opt.h_max)
    stable = is_stable(Cr, "reduced controller")
    w = band_grid(band, 400)
    target = target_response(opt, w, tau)
    fit_err = float(np.max(np.abs(Cr(1j * w) - target) / np.abs(target)))
    L = series(plant, Cr)
    status, reason = SolveStatus.OK, ""
    try:
        dm = delay_margin(L)
        ivs = stability_intervals(L, horizon)
        ps = peak_sensitivity(L).peak if dm.stable_at_zero else math.inf
        intervals = tuple((iv.lower, iv.upper) for iv in ivs.intervals)
        at_h = ivs.is_stable(opt.h) if opt.h <= horizon else False
        margin, s0 = dm.margin, dm.stable_at_zero
    except (ValueError, np.linalg.LinAlgError) as exc:  # SynthError (|L(inf)| >= 1, improper) or a degenerate root solve
        margin, s0, ps, intervals, at_h = 0.0, False, math.inf, (), False
        status, reason = SolveStatus.ERROR, f"analysis failed: {exc}"
    return ReducedController(order=order, method=method, controller=Cr, ko=P.ko, stable=stable, stable_at_zero=s0,
                             delay_margin=float(margin), intervals=intervals, horizon=horizon,
                             peak_sensitivity=float(ps), fit_error=fit_err, stable_at_design_delay=bool(at_h),
                             status=status, reason=reason, details=dict(details or {}))


def tune_gain(Cr: control.TransferFunction, opt: OptimalQ, gains: tuple[float, float] = (0.7, 1.8),
              points: int = 45, s_max: float = 100.0) -> tuple[float, float]:
    """The scalar ``k`` in ``gains`` maximizing the exact delay margin of ``k Cr`` with ``||S||_inf <= s_max``.

    A grid over ``gains`` and a bounded scalar refinement around the best
    point.  Without the sensitivity bound the maximum sits where the loop at
    zero delay is marginally stable (``||S||`` in the millions).

    Parameters
    ----------
    Cr : control.TransferFunction
        The controller.
    opt : OptimalQ
        The exact optimal Q (its problem gives the plant).
    gains : (float, float)
        Range of the gain.
    points : int
        Grid points over ``gains``.
    s_max : float
        Bound on ``||S||_inf`` at zero delay.

    Returns
    -------
    (float, float)
        ``(k, delay margin)``; ``(1.0, margin of Cr)`` if no admissible gain does better.
    """
    P = opt.problem
    plant = paper_plant(P.z, P.p1, P.p2, P.ko)

    def score(k, above=0.0):
        # a margin at most ``above`` cannot be the grid's best: its peak is not computed (the
        # value returned is then at most ``above``, the grid's first maximum is unchanged)
        try:
            L = series(plant, k * Cr)
            m = delay_margin(L).margin
            if m <= 0:
                return 0.0
            if m <= above:
                return m
            return m if peak_sensitivity(L).peak <= s_max else 0.0
        except SynthError:  # a gain that makes the loop inadmissible (|L(inf)| >= 1) scores nothing
            return 0.0

    ks = np.linspace(gains[0], gains[1], points)
    vals = np.zeros(len(ks))
    for j, k in enumerate(ks):
        vals[j] = score(k, above=float(vals[:j].max(initial=0.0)))
    i = int(np.argmax(vals))
    best_k, best = float(ks[i]), float(vals[i])
    if best > 0:
        lo, hi = ks[max(i - 1, 0)], ks[min(i + 1, len(ks) - 1)]
        r = sopt.minimize_scalar(lambda k: -score(k), bounds=(lo, hi), method="bounded", options={"xatol": 1e-5})
        if -r.fun > best:
            best_k, best = float(r.x), float(-r.fun)
    base = score(1.0)
    return (best_k, best) if best > base else (1.0, base)
