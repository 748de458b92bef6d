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
from dataclasses import dataclass, field
from typing import Callable, Sequence

import control
import numpy as np

from .errors import InfeasibleError, InvalidSystemError, SynthError
from .lti import SystemLike, as_rational, coeffs_to_lists

__all__ = ["ParetoPoint", "ParetoResult", "pareto_sweep", "dominance_filter", "parse_bounds", "pareto_plot"]


@dataclass(frozen=True)
class ParetoPoint:
    """One design of the sweep.

    Attributes
    ----------
    bound : float
        The bound ``M`` imposed on ``||S||_inf``.
    controller : control.TransferFunction or None
    delay_margin, peak_sensitivity : float
        Exact figures of the controller.
    status : str
        ``"verified"``, ``"unverified"``, ``"failed"`` or ``"infeasible"``.
    reason : str
    wall_time : float
    """

    bound: float
    controller: control.TransferFunction | None
    delay_margin: float
    peak_sensitivity: float
    status: str
    reason: str
    wall_time: float

    @property
    def verified(self) -> bool:
        return self.status == "verified"

    def to_dict(self) -> dict:
        return {
            "bound": self.bound,
            "controller": coeffs_to_lists(self.controller) if self.controller is not None else None,
            "delay_margin": self.delay_margin,
            "peak_sensitivity": self.peak_sensitivity,
            "status": self.status,
            "reason": self.reason,
            "wall_time": self.wall_time,
        }


@dataclass(frozen=True)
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


def parse_bounds(spec: str) -> list[float]:
    """``"START:STOP:COUNT"`` -> COUNT bounds spaced geometrically from START to STOP.

    A comma-separated list of numbers is taken as is.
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
        return [float(v) for v in np.geomspace(a, b, n)] if n > 1 else [a]
    try:
        vals = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise SynthError(f"bounds must be START:STOP:COUNT or a list of numbers, got {spec!r}") from None
    if not vals or any(not math.isfinite(v) or v <= 1 for v in vals):
        raise SynthError(f"every sensitivity bound must be a finite number > 1, got {spec!r}")
    return sorted(vals)


def dominance_filter(points: Sequence[ParetoPoint]) -> tuple[ParetoPoint, ...]:
    """The verified points that no other verified point dominates, by increasing ``||S||_inf``.

    ``a`` dominates ``b`` when ``a`` has ``||S|| <= `` and margin ``>=`` those
    of ``b``, with at least one strict.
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
    order: int = 3,
    structure: str = "general",
    starts: int = 3,
    seed: int = 0,
    time_limit: float = 60.0,
    extra_seeds=(),
    progress: Callable[[str], None] | None = None,
) -> ParetoResult:
    """Epsilon-constraint sweep of the delay margin over sensitivity bounds.

    Parameters
    ----------
    plant : SystemLike
    bounds : sequence of float
        Bounds ``M`` on ``||S||_inf``; swept in ascending order.
    order, structure, starts, seed, time_limit
        Passed to :func:`synth.design.design` for each bound.
    extra_seeds : sequence of (name, controller)
        Seeds added to every design (warm starts are added automatically).
    progress : callable, optional
        ``progress(message)``, one line per bound.

    Returns
    -------
    ParetoResult
        Bounds below the Nevanlinna-Pick optimum give ``"infeasible"`` points
        (with that reason) rather than an exception.
    """
    from .design import design

    P = as_rational(plant, "plant")
    bl = sorted(float(b) for b in bounds)
    if not bl:
        raise InvalidSystemError("no sensitivity bounds given")
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    points: list[ParetoPoint] = []
    warm: list[tuple[str, control.TransferFunction]] = []
    floor = math.nan
    ko = float(P.num[0])
    for i, M in enumerate(bl, 1):
        t1 = time.perf_counter()
        try:
            res = design(P, order=order, structure=structure, max_sensitivity=M, starts=starts,
                         seed=seed + i, extra_seeds=list(extra_seeds) + warm[-3:], time_limit=time_limit)
        except InfeasibleError as exc:
            points.append(ParetoPoint(M, None, 0.0, math.inf, "infeasible", str(exc), time.perf_counter() - t1))
            say(f"[{i}/{len(bl)}] M = {M:.4g}: infeasible ({exc})")
            continue
        floor = res.sensitivity_floor
        ko = res.ko
        pt = ParetoPoint(M, res.controller, res.delay_margin, res.peak_sensitivity, res.status, res.reason,
                         time.perf_counter() - t1)
        points.append(pt)
        if pt.verified:
            warm.append((f"sweep M={M:.4g}", res.controller))
        elapsed = time.perf_counter() - t0
        eta = elapsed / i * (len(bl) - i)
        say(f"[{i}/{len(bl)}] M = {M:.4g}: margin {pt.delay_margin:.5f} s, ||S|| {pt.peak_sensitivity:.4g}, "
            f"{pt.status} ({pt.wall_time:.1f} s, ETA {eta:.0f} s)")
    return ParetoResult(tuple(points), dominance_filter(points), order, structure, ko, floor,
                        time.perf_counter() - t0)


def pareto_plot(result: ParetoResult, plant: SystemLike | None = None, reference=None, title: str | None = None):
    """``||S||_inf`` against delay margin: the front, and reference curves/points.

    Parameters
    ----------
    result : ParetoResult
    plant : SystemLike, optional
        Not used for drawing; kept for symmetry with other plots.
    reference : dict, optional
        ``{"curves": [(label, dm_list, s_list)], "points": [(label, dm, s)]}``,
        e.g. the kappa C3 curve and the C3 / Co1 points.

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
