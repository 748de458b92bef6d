"""Seeds for goal-bounded designs: controllers with their fastest poles moved down.

The controllers that maximize the delay margin without a bound on the control
effort hold ``|L(jw)|`` near 1 far above the loop's bandwidth, so their
high-frequency gain ``|C(inf)|`` (and ``||KS||_inf``, ``||C||_inf``) is huge;
the seeds of the multistart inherit that, and a local search started there
from a bound a million times smaller ends in poor local optima.  A controller
that meets such a bound and keeps the loop where it matters is obtained by
*moving its fastest poles down*: each of the ``k`` fastest poles ``p_i`` is
replaced by ``-q`` and the gain multiplied by ``q / |p_i|``::

    C_q(s) = C(s) prod_i (s - p_i) q / ((s + q) |p_i|)

which leaves ``C`` unchanged for ``|s| << q`` and divides ``|C(inf)|`` by
``prod |p_i| / q``.  The cut ``q`` runs over a geometric grid between the
slowest moved pole and the next pole (in the engine's normalized frequency,
so the seeds do not depend on the time unit); every candidate is judged on
its exact figures (:meth:`synth.design.local.LocalProblem.evaluate`: margin,
``||S||_inf``, every goal), the best cut refined by bisection, and the best of
each source and ``k`` kept.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..lti import Rational
from .goals import Goal, MaxControllerBandwidth
from .scaling import structural_rational

__all__ = ["moved_pole_controllers", "goal_seeds", "has_effort_goals", "CUTS_PER_DECADE", "REFINE_STEPS",
           "SOURCE_SEEDS", "seed_sources", "CONTINUATION_SEED", "continuation_first"]

#: Cut frequencies ``q`` per decade tried for each number of moved poles.
CUTS_PER_DECADE = 3
#: Bisection steps in ``ln q`` refining the best cut.
REFINE_STEPS = 4
#: Structured seeds (best exact merit first) turned into moved-pole seeds, besides every extra seed.
SOURCE_SEEDS = 3
#: Name of the seed of the continuation (the optimum without the effort goals).
CONTINUATION_SEED = "loose optimum"


def has_effort_goals(goals: Sequence[Goal]) -> bool:
    """Whether ``goals`` bound the loop from above anywhere but ``||S||`` (effort, roll-off, ``||T||``...).

    Parameters
    ----------
    goals : sequence of Goal
        The goals other than the bounds on ``||S||_inf``.

    Returns
    -------
    bool
    """
    return any(g.upper for g in goals)


def _groups(poles: np.ndarray) -> list[list[complex]]:
    """The poles as conjugate groups (a real pole, or a complex pair), fastest first."""
    rest = sorted(poles.tolist(), key=lambda p: -abs(p))
    out: list[list[complex]] = []
    while rest:
        p = rest.pop(0)
        if abs(p.imag) > 1e-9 * abs(p) and rest:
            j = min(range(len(rest)), key=lambda i: abs(rest[i] - np.conj(p)))
            out.append([p, rest.pop(j)])
        else:
            out.append([complex(p.real, 0.0)])
    return out


def seed_sources(base: Sequence[tuple], extra_names: Sequence[str], bound: float | None, penalty: float,
                 limit: int = SOURCE_SEEDS) -> list[tuple[str, np.ndarray]]:
    """The seeds whose moved-pole variants are tried: every extra seed and the best ``limit`` others.

    Parameters
    ----------
    base : sequence of (str, numpy.ndarray, Evaluation)
        The stabilizing seeds with their exact figures.
    extra_names : sequence of str
        Names of the caller's extra seeds (a warm start, the loose optimum).
    bound : float or None
        The bound on ``||S||_inf``.
    penalty : float
        The exact-penalty weight of the merit.
    limit : int
        Structured seeds kept.

    Returns
    -------
    list of (str, numpy.ndarray)
    """
    extra = set(extra_names)
    ranked = sorted(base, key=lambda e: e[2].merit(bound, penalty), reverse=True)
    mine = [(n, x) for n, x, _ in ranked if n in extra]
    rest = [(n, x) for n, x, _ in ranked if n not in extra][:limit]
    return mine + rest


def continuation_first(base: Sequence[tuple], source: str) -> list[tuple]:
    """``base`` (best first) with the best moved-pole variant of ``source`` moved to the front.

    The optimum without the effort goals is the continuation's designated start:
    its variants keep what the margin needs and may sit a little over the
    bound (a low-frequency part of ``|KS|`` that moving poles does not touch),
    so the exact penalty ranks them below feasible seeds of much smaller
    margin, yet the local search from them ends higher (z = 1.281,
    ``||KS|| <= 1000``: 0.157 s against 0.139 s).

    Parameters
    ----------
    base : sequence of (str, numpy.ndarray, Evaluation)
        The seeds, best exact merit first.
    source : str
        The name of the designated source seed.

    Returns
    -------
    list of (str, numpy.ndarray, Evaluation)
    """
    lead = [e for e in base if e[0].startswith(source + " + ")][:1]
    return lead + [e for e in base if not any(e is f for f in lead)]


def moved_pole_controllers(C: Rational, *, cuts_per_decade: int = CUTS_PER_DECADE,
                           span: float = 1e4) -> list[tuple[int, float, Rational]]:
    """Every ``C_q`` of ``C`` (see the module docstring): ``(poles moved, cut q, controller)``.

    For ``k`` conjugate groups of fastest poles (``k`` from 1 to all groups
    but the slowest), the cut ``q`` runs geometrically from the magnitude of
    the slowest moved pole down to ``max(|next pole|, that / span)``
    (``cuts_per_decade`` per decade, ends excluded).  A complex pair is moved
    as a pair (to a double real pole ``-q``).

    Parameters
    ----------
    C : Rational
        A stable controller.
    cuts_per_decade : int
        Grid density of ``q``.
    span : float
        At most this ratio between the moved pole and the cut.

    Returns
    -------
    list of (int, float, Rational)
    """
    den = np.asarray(C.den, float)
    if len(den) < 2:
        return []
    groups = _groups(np.roots(den))
    out = []
    for k in range(1, len(groups)):
        moved = [p for g in groups[:k] for p in g]
        kept = [p for g in groups[k:] for p in g]
        hi = min(abs(p) for p in moved)
        lo = max(max(abs(p) for p in kept), hi / span)
        if not (hi > lo > 0):
            continue
        n = max(2, int(math.ceil(cuts_per_decade * math.log10(hi / lo))) + 1)
        for q in np.geomspace(hi, lo, n)[1:-1]:
            out.append((k, float(q), _moved(C, groups, k, float(q))))
    return out


def goal_seeds(problem, par, sources: Sequence[tuple[str, np.ndarray]], bound: float | None,
               penalty: float) -> list[tuple[str, np.ndarray, object]]:
    """The best moved-pole variant of every source and number of moved poles, judged exactly.

    The cuts of :func:`moved_pole_controllers` (``CUTS_PER_DECADE`` per
    decade) are judged on their exact merit; the best one is then refined by
    bisection in ``ln q`` towards its neighbour at the larger cut (where the
    margin is larger and the effort goals are violated), ``REFINE_STEPS``
    times.

    Parameters
    ----------
    problem : LocalProblem
        The design's local problem (its ``evaluate`` gives the exact merit with every goal).
    par : Parameterization
        The parameterization (normalized frequency).
    sources : sequence of (str, numpy.ndarray)
        Named parameter vectors of stable controllers (the seeds).
    bound : float or None
        The bound on ``||S||_inf``.
    penalty : float
        The exact-penalty weight of the merit.

    Returns
    -------
    list of (str, numpy.ndarray, Evaluation)
        Named parameter vectors with their exact figures, each stabilizing;
        variants no better than their source are left out.
    """
    bw = [g.limit for g in problem.goals if isinstance(g, MaxControllerBandwidth)]
    q_max = min(bw) if bw else math.inf  # a cut above the bandwidth goal would fail it

    def judge(Cq):
        xq = par.from_controller(Cq)
        if xq is None:
            return None
        ev = problem.evaluate(xq)
        return (ev.merit(bound, penalty), xq, ev) if ev.stable else None

    out = []
    for name, x in sources:
        C = par.controller_rational(x)
        groups = _groups(np.roots(np.asarray(C.den, float)))  # once per source, not per cut
        base = problem.evaluate(x).merit(bound, penalty)
        by_k: dict[int, list] = {}
        for k, q, Cq in moved_pole_controllers(C):
            if q <= q_max:
                by_k.setdefault(k, []).append((q, Cq))
        for k, cands in sorted(by_k.items()):
            judged = [(q, judge(Cq)) for q, Cq in cands]  # q decreasing
            ok = [(i, q, j) for i, (q, j) in enumerate(judged) if j is not None]
            if not ok:
                continue
            i, q, best = max(ok, key=lambda t: t[2][0])
            if i > 0:
                hi = judged[i - 1][0]  # the larger cut next to the best one
                lo = q
                for _ in range(REFINE_STEPS):
                    mid = math.sqrt(hi * lo)
                    Cm = _moved(C, groups, k, mid)
                    jm = judge(Cm) if Cm is not None else None
                    if jm is not None and jm[0] > best[0]:
                        best, q, lo = jm, mid, mid
                    else:
                        hi = mid
            if best[0] > base:
                out.append((f"{name} + {k} pole{'s' if k > 1 else ''} moved to {q:.3g} w0", best[1], best[2]))
    return out


def _moved(C: Rational, groups: list, k: int, q: float) -> Rational | None:
    """``C`` with its ``k`` fastest conjugate ``groups`` of poles moved to ``-q`` (see :func:`moved_pole_controllers`)."""
    den = np.asarray(C.den, float)
    if k >= len(groups):
        return None
    moved = [p for g in groups[:k] for p in g]
    kept = [p for g in groups[k:] for p in g]
    gain = float(np.prod([q / abs(p) for p in moved]))
    return structural_rational(np.asarray(C.num, float) * gain, np.real(np.poly(kept + [-q] * len(moved))) * den[0])
