"""Pareto studies: peak sensitivity against delay margin, by an epsilon-constraint sweep.

For each bound ``M`` on ``||S||_inf`` (ascending), the design engine maximizes
the delay margin of a stable controller of the given order and structure with
``||S||_inf <= M``.  The sweep is warm-started: every verified controller found
so far satisfies each later (looser) bound, so it joins the seeds of the next
design, and the margin along the sweep cannot fall.  Each point is verified
exactly (:func:`synth.design.verify_controller`); only verified points enter
the front, which is then dominance-filtered (a point is dropped when another
has no larger ``||S||_inf`` and no smaller margin, one of them strictly).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import control
import numpy as np

from .core.status import DesignStatus
from .errors import InfeasibleError, InvalidSystemError, NotStronglyStabilizableError, SynthError
from .design import DesignSettings, design
from .design.scaling import coefficient_lists
from .lti import SystemLike, as_rational
from .plants import parity_interlacing

__all__ = ["ParetoPoint", "ParetoResult", "pareto_sweep", "dominance_filter", "parse_bounds", "pareto_plot", "MAX_BOUNDS"]


@dataclass(frozen=True, kw_only=True)
class ParetoPoint:
    """One design of the sweep.

    Attributes
    ----------
    bound : float
        The bound ``M`` imposed on ``||S||_inf``.
    controller : control.TransferFunction or None
    delay_margin, peak_sensitivity : float
        Exact figures of the controller.
    status : DesignStatus
        ``VERIFIED``, ``UNVERIFIED``, ``FAILED`` or ``INFEASIBLE``.
    reason : str
    wall_time : float
    """

    bound: float
    controller: control.TransferFunction | None
    delay_margin: float
    peak_sensitivity: float
    status: DesignStatus
    reason: str
    wall_time: float

    @property
    def verified(self) -> bool:
        return self.status == "verified"

    def to_dict(self) -> dict:
        return {
            "bound": self.bound,
            "controller": coefficient_lists(self.controller) if self.controller is not None else None,
            "delay_margin": self.delay_margin,
            "peak_sensitivity": self.peak_sensitivity,
            "status": self.status,
            "reason": self.reason,
            "wall_time": self.wall_time,
        }


@dataclass(frozen=True, kw_only=True)
class ParetoResult:
    """Outcome of :func:`pareto_sweep`.

    Attributes
    ----------
    points : tuple of ParetoPoint
        Every design, in sweep order.
    front : tuple of ParetoPoint
        The verified, non-dominated points, by increasing ``||S||_inf``.
    order, structure : int, str
    ko : float
        Plant gain the controllers are quoted with.
    sensitivity_floor : float
        Nevanlinna-Pick lower bound of ``||S||_inf`` for the plant.
    wall_time : float
    """

    points: tuple[ParetoPoint, ...]
    front: tuple[ParetoPoint, ...]
    order: int
    structure: str
    ko: float
    sensitivity_floor: float
    wall_time: float

    def to_dict(self) -> dict:
        return {
            "order": self.order,
            "structure": self.structure,
            "ko": self.ko,
            "sensitivity_floor": self.sensitivity_floor,
            "wall_time": self.wall_time,
            "points": [p.to_dict() for p in self.points],
            "front": [p.to_dict() for p in self.front],
        }


MAX_BOUNDS = 200  # a sweep of more designs than this is refused (each point is a full design)


def parse_bounds(spec: str) -> list[float]:
    """``"START:STOP:COUNT"`` -> COUNT bounds spaced geometrically from START to STOP.

    A comma-separated list of numbers is taken as is.  At most
    :data:`MAX_BOUNDS` bounds.

    Parameters
    ----------
    spec : str
        The specification.

    Returns
    -------
    list of float
        Ascending bounds.

    Raises
    ------
    SynthError
        For a malformed specification, bounds not above 1, NaN/inf, or too many bounds.
    """
    text = spec.strip()
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise SynthError(f"bounds must look like START:STOP:COUNT, got {spec!r}")
        try:
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise SynthError(f"bounds must look like START:STOP:COUNT with numbers, got {spec!r}") from None
        if not (math.isfinite(a) and math.isfinite(b)) or a <= 1 or b < a or n < 1:
            raise SynthError(f"bounds need 1 < START <= STOP and COUNT >= 1, got {spec!r}")
        if n > MAX_BOUNDS:
            raise SynthError(f"bounds: COUNT = {n} is too many designs; at most {MAX_BOUNDS} bounds per sweep")
        return [float(v) for v in np.geomspace(a, b, n)] if n > 1 else [a]
    try:
        vals = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise SynthError(f"bounds must be START:STOP:COUNT or a list of numbers, got {spec!r}") from None
    if not vals or any(not math.isfinite(v) or v <= 1 for v in vals):
        raise SynthError(f"every sensitivity bound must be a finite number > 1, got {spec!r}")
    if len(vals) > MAX_BOUNDS:
        raise SynthError(f"bounds: {len(vals)} bounds are too many designs; at most {MAX_BOUNDS} per sweep")
    return sorted(vals)


def dominance_filter(points: Sequence[ParetoPoint]) -> tuple[ParetoPoint, ...]:
    """The verified points that no other verified point dominates, by increasing ``||S||_inf``.

    ``a`` dominates ``b`` when ``a`` has ``||S|| <= `` and margin ``>=`` those
    of ``b``, with at least one strict.

    Parameters
    ----------
    points : sequence of ParetoPoint
        The points of a sweep.
    """
    pts = sorted((p for p in points if p.verified), key=lambda p: (p.peak_sensitivity, -p.delay_margin))
    front: list[ParetoPoint] = []
    best_dm = -math.inf
    for p in pts:
        if p.delay_margin > best_dm:
            front.append(p)
            best_dm = p.delay_margin
    return tuple(front)


def pareto_sweep(
    plant: SystemLike,
    bounds: Sequence[float],
    settings: DesignSettings | None = None,
    *,
    extra_seeds=(),
    progress: Callable[[str], None] | None = None,
    **overrides,
) -> ParetoResult:
    """Epsilon-constraint sweep of the delay margin over sensitivity bounds.

    Parameters
    ----------
    plant : SystemLike
        The plant (validated once, here).
    bounds : sequence of float
        Bounds ``M`` on ``||S||_inf``; swept in ascending order.
    settings : DesignSettings, optional
        Settings of every point's design (default: the
        :class:`~synth.design.DesignSettings` defaults, the same as a single
        design: 6 starts, 60 s); ``max_sensitivity`` is set per point and the
        seed of point ``i`` is ``seed + i``.
    extra_seeds : sequence of (name, controller)
        Seeds added to every design (warm starts are added automatically).
    progress : callable, optional
        ``progress(message)``, one line per bound.
    **overrides
        Settings overriding ``settings`` by name (``order=3``, ``starts=2``...).

    Returns
    -------
    ParetoResult
        Bounds below the Nevanlinna-Pick optimum give ``"infeasible"`` points
        (with that reason) rather than an exception.

    Raises
    ------
    NotStronglyStabilizableError
        When no stable controller stabilizes the plant (parity interlacing), before any design.
    InvalidSystemError
        For a bad plant, no bounds, or a bad setting.
    """
    if settings is None:
        settings = DesignSettings()
    elif not isinstance(settings, DesignSettings):
        raise SynthError(f"settings must be a DesignSettings, got {type(settings).__name__}")
    if overrides:
        settings = settings.replace(**overrides)
    P = as_rational(plant, "plant")
    pip = parity_interlacing(P)
    if not pip.holds:
        raise NotStronglyStabilizableError(pip.reason)
    bl = sorted(float(b) for b in bounds)
    if not bl:
        raise InvalidSystemError("no sensitivity bounds given")
    if any(not math.isfinite(b) or b <= 0 for b in bl):
        raise InvalidSystemError(f"sensitivity bounds must be finite positive numbers, got {bl}")
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    points: list[ParetoPoint] = []
    warm: list[tuple[str, control.TransferFunction]] = []
    floor = math.nan
    ko = float(P.num[0])
    order = settings.order
    for i, M in enumerate(bl, 1):
        t1 = time.perf_counter()
        try:
            res = design(P, settings.replace(max_sensitivity=M, seed=settings.seed + i),
                         extra_seeds=list(extra_seeds) + warm[-3:])
        except InfeasibleError as exc:
            points.append(ParetoPoint(bound=M, controller=None, delay_margin=0.0, peak_sensitivity=math.inf,
                                      status=DesignStatus.INFEASIBLE, reason=str(exc),
                                      wall_time=time.perf_counter() - t1))
            say(f"[{i}/{len(bl)}] M = {M:.4g}: infeasible ({exc})")
            continue
        floor = res.sensitivity_floor
        ko = res.ko
        order = res.order
        pt = ParetoPoint(bound=M, controller=res.controller, delay_margin=res.delay_margin,
                         peak_sensitivity=res.peak_sensitivity, status=res.status, reason=res.reason,
                         wall_time=time.perf_counter() - t1)
        points.append(pt)
        if pt.verified:
            warm.append((f"sweep M={M:.4g}", res.controller))
        elapsed = time.perf_counter() - t0
        eta = elapsed / i * (len(bl) - i)
        say(f"[{i}/{len(bl)}] M = {M:.4g}: margin {pt.delay_margin:.5f} s, ||S|| {pt.peak_sensitivity:.4g}, "
            f"{pt.status} ({pt.wall_time:.1f} s, ETA {eta:.0f} s)")
    return ParetoResult(points=tuple(points), front=dominance_filter(points), order=order,
                        structure=settings.structure, ko=ko, sensitivity_floor=floor,
                        wall_time=time.perf_counter() - t0)


def pareto_plot(result: ParetoResult, plant: SystemLike | None = None, reference=None, title: str | None = None):
    """``||S||_inf`` against delay margin: the front, and reference curves/points.

    Parameters
    ----------
    result : ParetoResult
        The sweep.
    plant : SystemLike, optional
        Not used for drawing; kept for symmetry with other plots.
    reference : dict, optional
        ``{"curves": [(label, dm_list, s_list)], "points": [(label, dm, s)]}``,
        e.g. the kappa C3 curve and the C3 / Co1 points.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.5), layout="constrained")
    ax = fig.add_subplot()
    ref = reference or {}
    for j, (label, dms, ss) in enumerate(ref.get("curves", [])):
        ax.plot(dms, ss, "-", color=f"C{j + 1}", lw=1.2, label=label)
    markers = "s^vD"
    for j, (label, dm, s) in enumerate(ref.get("points", [])):
        ax.plot([dm], [s], markers[j % 4], color="k", ms=7, mfc="none", label=label)
    front = result.front
    if front:
        ax.plot([p.delay_margin for p in front], [p.peak_sensitivity for p in front], "o-", color="C0",
                lw=1.8, label=f"synth Pareto front, order {result.order} ({result.structure})")
    others = [p for p in result.points if p.verified and p not in front]
    if others:
        ax.plot([p.delay_margin for p in others], [p.peak_sensitivity for p in others], ".", color="C0",
                alpha=0.4, label="dominated designs")
    if math.isfinite(result.sensitivity_floor):
        ax.axhline(result.sensitivity_floor, color="0.5", ls="--", lw=1,
                   label=f"Nevanlinna-Pick optimum {result.sensitivity_floor:.4g}")
    ax.set_yscale("log")
    ax.set_xlabel("delay margin (s)")
    ax.set_ylabel(r"$\|S\|_\infty$")
    ax.set_title(title or "Peak sensitivity against delay margin (every point verified exactly)")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    return fig
