"""Fronts in several objectives: the delay margin over a grid of goal levels.

``synth pareto PROBLEM --vary max_sensitivity=6:40:8 --vary max_control_sensitivity=600:1e5:6``
designs one controller per point of the grid of goal levels (the product of
the varied quantities), each maximizing the delay margin under the goals of
the problem file with the varied ones set to that point's levels.  The sweep
runs the grid in lexicographic order with every quantity ascending, so every
verified controller found so far meets the goals of every later point whose
levels are all at least as loose: those join the seeds of that design (warm
start).  Every point is verified exactly (every goal, every figure); the
front is the set of verified points that no other verified point dominates in
every varied quantity (smaller is better: each is an upper bound) and the margin
(larger is better), where each point's quantities are the exact values its
controller reaches, not the levels asked for.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from .core.status import DesignStatus
from .design.settings import DesignSettings
from .errors import InfeasibleError, SynthError

__all__ = ["VARIABLE_GOALS", "VaryPoint", "VaryResult", "parse_vary", "vary_sweep", "dominates", "vary_plot"]

#: Quantities ``--vary`` accepts: key -> attribute of :class:`synth.design.verify.LoopFigureSet`.
VARIABLE_GOALS = {
    "max_sensitivity": "sensitivity",
    "max_control_sensitivity": "control_sensitivity",
    "max_complementary_sensitivity": "complementary_sensitivity",
    "max_controller_gain": "controller_norm",
    "max_controller_bandwidth": "controller_pole_magnitude",
}
MAX_POINTS = 400


def parse_vary(spec: str) -> tuple[str, list[float]]:
    """``"KEY=START:STOP:COUNT"`` (geometric) or ``"KEY=V1,V2,..."`` -> ``(key, ascending levels)``.

    Parameters
    ----------
    spec : str
        The specification; ``KEY`` one of :data:`VARIABLE_GOALS`.

    Returns
    -------
    tuple of (str, list of float)

    Raises
    ------
    SynthError
        For an unknown key, malformed levels, non-positive or non-finite levels.
    """
    if "=" not in spec:
        raise SynthError(f"--vary must look like KEY=START:STOP:COUNT, got {spec!r}")
    key, _, text = spec.partition("=")
    key = key.strip()
    if key not in VARIABLE_GOALS:
        raise SynthError(f"--vary: unknown quantity {key!r}; choose one of {', '.join(VARIABLE_GOALS)}")
    text = text.strip()
    geometric = ":" in text
    try:
        if geometric:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError(text)
            a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
        else:
            vals = sorted(float(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise SynthError(f"--vary {key}: levels must be START:STOP:COUNT or a list of numbers, got {text!r}") from None
    if geometric:
        if not (math.isfinite(a) and math.isfinite(b)) or a <= 0 or b < a or n < 1:
            raise SynthError(f"--vary {key}: need 0 < START <= STOP and COUNT >= 1, got {text!r}")
        if n > MAX_POINTS:
            raise SynthError(f"--vary {key}: COUNT = {n} is too many; at most {MAX_POINTS}")
        vals = [float(v) for v in np.geomspace(a, b, n)] if n > 1 else [a]
    if not vals or any(not math.isfinite(v) or v <= 0 for v in vals):
        raise SynthError(f"--vary {key}: every level must be a finite number > 0, got {text!r}")
    return key, vals


@dataclass(frozen=True, kw_only=True)
class VaryPoint:
    """One design of the grid.

    Attributes
    ----------
    levels : dict
        The varied goal levels of this point (key -> level).
    values : dict
        The exact value the controller reaches for each varied quantity (key -> value).
    delay_margin : float
        Exact delay margin (s).
    controller : dict or None
        ``{"num": [...], "den": [...]}``.
    status : DesignStatus
        ``VERIFIED``, ``UNVERIFIED``, ``FAILED`` or ``INFEASIBLE``.
    reason : str
        Why not verified.
    figures : dict or None
        Every figure of the result (``DesignResult.figures.to_dict()``).
    wall_time : float
        Seconds.
    """

    levels: dict
    values: dict
    delay_margin: float
    controller: dict | None
    status: DesignStatus
    reason: str
    figures: dict | None
    wall_time: float

    @property
    def verified(self) -> bool:
        return self.status == DesignStatus.VERIFIED

    def to_dict(self) -> dict:
        return {"levels": dict(self.levels), "values": dict(self.values), "delay_margin": self.delay_margin,
                "controller": self.controller, "status": self.status, "reason": self.reason,
                "figures": self.figures, "wall_time": self.wall_time}


@dataclass(frozen=True, kw_only=True)
class VaryResult:
    """Outcome of :func:`vary_sweep`.

    Attributes
    ----------
    keys : tuple of str
        The varied quantities, in the order given.
    points : tuple of VaryPoint
        Every design, in sweep order.
    front : tuple of VaryPoint
        The verified non-dominated points (over every varied quantity and the margin).
    ko : float
        The plant's high-frequency gain factor.
    wall_time : float
        Seconds.
    """

    keys: tuple
    points: tuple
    front: tuple
    ko: float
    wall_time: float

    def to_dict(self) -> dict:
        return {"keys": list(self.keys), "ko": self.ko, "wall_time": self.wall_time,
                "points": [p.to_dict() for p in self.points], "front": [p.to_dict() for p in self.front]}


def dominates(a: VaryPoint, b: VaryPoint, keys: Sequence[str]) -> bool:
    """``a`` is no worse than ``b`` in every varied quantity and the margin, and better in one.

    Parameters
    ----------
    a, b : VaryPoint
        Two verified points.
    keys : sequence of str
        The varied quantities (smaller is better).

    Returns
    -------
    bool
    """
    no_worse = all(a.values[k] <= b.values[k] for k in keys) and a.delay_margin >= b.delay_margin
    better = any(a.values[k] < b.values[k] for k in keys) or a.delay_margin > b.delay_margin
    return no_worse and better


def _goal_table(settings: DesignSettings, levels: dict) -> DesignSettings:
    from .design.goals import goals_from_table, goals_to_table

    table = goals_to_table(settings.goals)
    changes: dict = {}
    for k, v in levels.items():
        if k == "max_sensitivity":
            changes["max_sensitivity"] = v
            table.pop("max_sensitivity", None)
        else:
            table[k] = v
    changes["goals"] = goals_from_table(table)
    return settings.replace(**changes)


def vary_sweep(plant, vary: Sequence[tuple[str, Sequence[float]]], settings: DesignSettings, *,
               extra_seeds=(), progress: Callable[[str], None] | None = None) -> VaryResult:
    """Maximize the delay margin at every point of a grid of goal levels (warm-started).

    Parameters
    ----------
    plant : SystemLike
        The plant.
    vary : sequence of (str, sequence of float)
        The varied quantities (keys of :data:`VARIABLE_GOALS`, distinct) and their levels.
    settings : DesignSettings
        Settings of every design (its goals are kept; the varied ones are set per point;
        the seed of point ``i`` is ``seed + i``).
    extra_seeds : sequence of (name, controller)
        Seeds added to every design.
    progress : callable, optional
        ``progress(message)``, one line per point.

    Returns
    -------
    VaryResult

    Raises
    ------
    SynthError
        For a repeated or unknown quantity, or too many points.
    """
    from .design import design
    from .design.scaling import coefficient_lists
    from .lti import as_rational

    say = progress or (lambda m: None)
    keys = tuple(k for k, _ in vary)
    if len(set(keys)) != len(keys) or not keys:
        raise SynthError(f"--vary: give each quantity once, got {', '.join(keys) or 'none'}")
    for k in keys:
        if k not in VARIABLE_GOALS:
            raise SynthError(f"--vary: unknown quantity {k!r}; choose one of {', '.join(VARIABLE_GOALS)}")
    grids = [sorted(float(v) for v in vals) for _, vals in vary]
    n_points = int(np.prod([len(g) for g in grids]))
    if n_points > MAX_POINTS:
        raise SynthError(f"--vary: {n_points} points are too many designs; at most {MAX_POINTS}")
    P = as_rational(plant, "plant")
    t0 = time.perf_counter()
    points: list[VaryPoint] = []
    found: list[tuple[dict, object]] = []   # (values, controller) of verified points
    for i, combo in enumerate(itertools.product(*grids)):
        levels = dict(zip(keys, combo))
        st = _goal_table(settings, levels).replace(seed=settings.seed + i)
        # warm start: verified controllers whose exact values meet every level of this point
        warm = [(f"warm {j}", C) for j, (vals, C) in enumerate(found)
                if all(vals[k] <= levels[k] for k in keys)]
        t1 = time.perf_counter()
        try:
            res = design(P, st, extra_seeds=tuple(extra_seeds) + tuple(warm[-3:]))
        except InfeasibleError as exc:
            points.append(VaryPoint(levels=levels, values={}, delay_margin=0.0, controller=None,
                                    status=DesignStatus.INFEASIBLE, reason=str(exc), figures=None,
                                    wall_time=time.perf_counter() - t1))
            say(f"point {i + 1}/{n_points} {levels}: infeasible")
            continue
        fig = res.figures
        values = {k: float(getattr(fig, VARIABLE_GOALS[k])) for k in keys} if fig is not None else {}
        ctrl = coefficient_lists(res.controller) if res.controller is not None else None
        pt = VaryPoint(levels=levels, values=values, delay_margin=res.delay_margin, controller=ctrl,
                       status=res.status, reason=res.reason, figures=fig.to_dict() if fig is not None else None,
                       wall_time=time.perf_counter() - t1)
        points.append(pt)
        if pt.verified:
            found.append((values, res.controller))
        say(f"point {i + 1}/{n_points} {levels}: margin {pt.delay_margin:.5g} s, {pt.status}")
    ver = [p for p in points if p.verified]
    front = tuple(p for p in ver if not any(dominates(q, p, keys) for q in ver if q is not p))
    return VaryResult(keys=keys, points=tuple(points), front=front, ko=float(P.num[0]),
                      wall_time=time.perf_counter() - t0)


def vary_plot(result: VaryResult):
    """The fronts: margin against the first varied quantity, one curve per level of the second.

    Parameters
    ----------
    result : VaryResult
        A sweep.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    k0 = result.keys[0]
    k1 = result.keys[1] if len(result.keys) > 1 else None
    groups: dict = {}
    for p in result.points:
        if p.verified:
            groups.setdefault(p.levels.get(k1) if k1 else None, []).append(p)
    for lvl, pts in sorted(groups.items(), key=lambda kv: (kv[0] is None, kv[0])):
        # the front of this level: non-dominated in (first quantity, margin)
        pts = sorted(pts, key=lambda p: (p.values[k0], -p.delay_margin))
        xs, ys, best = [], [], -math.inf
        for p in pts:
            if p.delay_margin > best:
                xs.append(p.values[k0]); ys.append(p.delay_margin); best = p.delay_margin
        ax.plot(xs, ys, "o-", label=f"{k1} <= {lvl:g}" if k1 else None)
    ax.set_xscale("log")
    from matplotlib.ticker import NullFormatter

    ax.xaxis.set_minor_formatter(NullFormatter())  # a narrow range would print every minor tick
    ax.set_xlabel(f"{VARIABLE_GOALS[k0]} (exact)")
    ax.set_ylabel("delay margin (s)")
    ax.grid(True, which="both", alpha=0.3)
    if k1:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
