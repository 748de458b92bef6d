"""Design engine: maximize the delay margin of a low-order stable controller.

Problem
-------
Given a plant ``P``, a parameterization ``x -> C(s; x)`` of stable controllers
(:mod:`synth.design.parameterize`) and optionally a bound ``M`` on the peak
sensitivity, find ``x`` maximizing the delay margin of ``1 + P C e^{-hs}``
with ``||1/(1 + P C)||_inf <= M``.

How robust stability on ``[0, tau]`` is imposed (smoothly)
----------------------------------------------------------
For a loop that is stable at ``h = 0`` and retarded (``|L(inf)| < 1``), roots
can cross the imaginary axis only at gain crossovers ``w_c`` (``|L(jw_c)| =
1``), first at ``h = psi(w_c) / w_c`` with ``psi = mod(angle L(jw_c) + pi, 2 pi)``;
the first crossing of a stable loop is destabilizing, so

    stable for every h in [0, tau]  <=>  stable at h = 0  and  psi(w_c) >= w_c tau at every crossover.

A frequency grid handles this badly: rows ``|1 + L(jw) e^{-jwh}| >= delta`` on a
``(w, h)`` grid are conservative by about ``delta / w_c`` and, worse, let the
optimizer slip ``-1`` between grid delays (we tried; IPOPT exploits every
gap).  So the NLP tracks the crossovers themselves: each crossover frequency
found by the exact analysis at the current point becomes a decision variable
``w_k`` with the smooth constraints::

    ln |L(j w_k)| = 0,      psi_k(w_k) - w_k tau >= 0,

where ``psi_k`` is ``pi + atan2`` on a branch centred at its current value
(the branch cut, ``L(jw_k) = -1``, is excluded by nominal stability).  This is
exact, not gridded, for the crossovers that exist.  New crossovers can only
appear through a local extremum of ``|L|`` passing through 1, so

* each local maximum of ``|L|`` below 1 (minimum above 1) becomes a *tracked
  extremum*: a frequency variable ``u_k`` with ``d ln|L|^2 / d ln w = 0`` at
  ``u_k`` and ``|L(j u_k)| <= max(0.98, (1 + |L|)/2)`` (resp. ``>=
  min(1.02, (1 + |L|)/2)``): exact to first order however sharp the extremum
  (an extremum that vanishes along the step makes that row infeasible; the
  solve is then repeated without the tracked extrema);
* an extremum that does not exist yet (it is born from an inflection, and
  that is how the optimizer slipped a new crossover pair between grid points)
  is caught by *side guards*: every grid frequency outside the crossover boxes
  where ``|L|`` is within a factor 1.5 of 1 and the phase would destabilize
  within ``2 tau`` (``psi(w) < 2 w tau``) keeps ``|L|`` on its side of 1 by
  half its distance (at most 2 %).

The sensitivity bound is a semi-infinite constraint handled the same way (local
reduction): every local maximum of ``|S|`` above ``M/2``, found exactly (the
level crossings ``|S| = M/2`` are the imaginary roots of an even polynomial,
so narrow resonances between grid points are not missed, then a bounded
scalar search), is a *tracked peak*: a frequency variable ``v_k`` with
``d ln|1+L|^2 / d ln w = 0`` and ``|1 + L(j v_k)|^2 >= 1/M^2``.  Grid rows
``|1 + L(jw)|^2 >= 1/M^2`` where ``|S| > M/3`` plus every exact peak found so
far back it up.  (With grid rows only, IPOPT moved sharp peaks between the
rows and every step that raised the margin broke the exact bound; with guards
on grid extrema only, new crossover pairs slipped between grid points.  Either
way the bounded designs stalled near 0.145-0.15 at ``M = 13``; with tracked
peaks and extrema one start from the Nevanlinna-Pick controller reaches
0.2059 there.)

Nominal stability is imposed smoothly and exactly: the closed-loop
characteristic polynomial ``phi(s; x)`` (in ``sigma = s / w0``, monic) must equal
a product of factors ``sigma^2 + e^{y_a} sigma + e^{y_b}`` and ``sigma + e^{y_c}``
with extra variables ``y`` (a Hurwitz polynomial by construction).  The
controller is stable by construction of the parameterization.

Adaptive refinement and globalization
-------------------------------------
Each NLP is local: the crossover set, the guards and the sensitivity rows are
those of the current point, and the step is limited by a trust region on
``x`` (log parameters +-r, gains +-r|x|), on ``y`` and on the crossover
frequencies.  After every solve the candidate is checked by the exact
analysis (:mod:`synth.analysis`): the delay margin from the exact crossovers
and ``||S||_inf`` by the Hamiltonian method.  The step is accepted only if the
exact figures improve: a point meeting the bound beats one that does not;
among points meeting it the margin decides; over the bound the exact penalty
``margin - 3 ln(||S|| / M)`` decides (its weight exceeds the measured
trade-off slope ``d margin / d ln M``, about 0.3 s, so buying feasibility with
margin is accepted; with weight 0.3 the continuation from an infeasible point
stalled).  From an infeasible point the NLP asks for
``max(M, 0.7 ||S||)`` first (continuation).  The radius grows by 1.5 on
acceptance and halves on rejection; a start ends when the NLP, solved from a
point meeting the bound, predicts no gain (a KKT point at the exact
figures), when the radius falls below 1e-4, or on its budget (IPOPT iterations,
then CPU seconds, checked between rounds).  So the
gridded pieces can lie without harm: where they lied the exact check rejects
the step, and the next round tracks the new peaks, extrema and crossovers.

Multistart: the seeds are the paper's ``C3``, ``1.09 C3`` and ``Co1`` when
the plant is of the acrobot family, the Nevanlinna-Pick controller
(:func:`synth.sensitivity_bound.min_sensitivity`), user seeds and the reduced
optimal controllers of :func:`synth.reduce.seeds_for_design` (orders ``k`` and
``k - 1``, acrobot family; imported lazily, absent is fine), ordered by the
exact merit.  Starts: with a bound, first a *homotopy in M* from the best
seed (maximize under ``1.6 M``, then tighten geometrically to ``M`` in 5
levels, each level starting from the previous solution: it reaches better
optima below ``M = 10`` than a direct run, e.g. 0.098 against 0.073 at
``M = 8``), then that seed itself; the other seeds; then basin hops (perturbations of the best point
so far, drawn with ``seed``), or random points made stabilizing by a
phase-one solve of the pole equalities when no structured seed fits.
The structured starts form the first wave and the hops follow in waves of
``hop_batch`` drawn from the best point of the waves before, so the starts of a
wave are independent (``workers > 1`` runs them in processes; the merge in plan
order gives the serial result).  The design stops when its starts agree (the
stopping rules of :class:`DesignSettings`: ``stop_reason = "converged: 2 starts
agree"`` or ``"converged: 2 starts without improvement"``), when the starts are
exhausted or on a budget: IPOPT iterations (``"iteration budget"``, exactly
reproducible), CPU seconds (``"CPU budget"``) or the wall-time cap (``"wall-time
cap"``, the only one that depends on the machine's load).  Every knob is a field of
:class:`DesignSettings`; :class:`MultiStartSolver` is the solver object and
:func:`design` its thin wrapper.  The engine works in normalized frequency
``s / w0`` and maps the controller back (see :mod:`synth.design.scaling`).

Tuning goals
------------
Besides ``M`` a design can carry any goal of :mod:`synth.design.goals`
(``DesignSettings.goals``, the ``[design.goals]`` table, the CLI's goal
flags): bounds on ``||KS||``, ``||T||``, ``||C||``, a roll-off of ``|L|``
above a frequency, a bound on the controller's poles, gain and phase margins
at a nominal delay, weighted bounds ``||W X|| <= 1``.  Each enters the NLP in
the smooth form its class documents (closed-loop bounds as grid rows plus
tracked maxima like the peaks of ``|S|``, the bandwidth on the pole
parameters, the phase margin at the tracked crossovers, the gain margin at
tracked phase crossovers) and the exact merit of every step as
``ln(value / bound)`` past its bound.  Goals below their floor for every
stabilizing controller are refused before any work
(:mod:`synth.design.feasibility`).  The homotopy start tightens their upper
bounds from ``homotopy_goal_ratio`` times theirs together with ``M``.  With
an upper goal other than ``||S||`` (effort, roll-off, ``||T||``...) the
design first maximizes the margin without it (``loose_share`` of the budget,
:mod:`synth.design.loose_first`) and every seed, that optimum included, is
turned into seeds meeting the goal by moving its fastest poles down
(:mod:`synth.design.goal_seeds`).

Verification and infeasibility
------------------------------
The returned controller is re-checked by :func:`synth.design.verify.verify_controller`
(controller poles, closed-loop stability, stability intervals, exact delay
margin, exact ``||S||_inf``, every goal exactly, every figure of
:class:`~synth.design.verify.LoopFigureSet`); ``status`` is ``"verified"`` only then.  A bound
``M`` at or below the Nevanlinna-Pick optimum raises
:class:`~synth.errors.InfeasibleError` (the CLI exits with status 3); a bound
above it that no start met returns ``status = "unverified"`` with the reason.

Ceiling
-------
Every :class:`DesignResult` carries the certified delay-margin ceiling of its
plant and bound (:func:`synth.limits.delay_margin_ceiling`, memoized per plant
and bound by :func:`design_ceiling`) and ``ceiling_ratio = delay_margin /
ceiling``: how much of what any LTI controller can reach the design reaches.
"""

from importlib import import_module
from typing import Any

# imported on first use (PEP 562), so that ``synth.design.settings`` (and the CLI's --help)
# do not load CasADi
_WHERE = {
    "design": "api",
    "DesignResult": "solver",
    "MultiStartSolver": "solver",
    "StartRecord": "solver",
    "START_STATUSES": "solver",
    "robust_design": "robust",
    "RobustDesignResult": "robust",
    "DesignSettings": "settings",
    "STRUCTURES": "settings",
    "paper_seeds": "seeds",
    "continuation_seeds": "seeds",
    "design_orders": "continuation",
    "OrderContinuationResult": "continuation",
    "make_parameterization": "parameterize",
    "Parameterization": "parameterize",
    "verify_controller": "verify",
    "Verification": "verify",
    "design_ceiling": "ceiling",
    "ceiling_ratio": "ceiling",
}

__all__ = list(_WHERE)


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        value = getattr(import_module(f"{__name__}.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
