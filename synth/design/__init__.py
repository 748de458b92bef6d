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
``w_k`` with the smooth constraints

    ln |L(j w_k)| = 0,      psi_k(w_k) - w_k tau >= 0,

where ``psi_k`` is ``pi + atan2`` on a branch centred at its current value
(the branch cut, ``L(jw_k) = -1``, is excluded by nominal stability).  This is
exact, not gridded, for the crossovers that exist.  New crossovers can only
appear through a local extremum of ``|L|`` passing through 1, so each local
maximum below 1 (minimum above 1) on a dense grid gets a guard row keeping it
on its side (``|L| <= 0.98``, resp. ``>= 1.02``, or half its current
distance).  The sensitivity bound is gridded, ``|1 + L(jw)|^2 >= 1/M^2``, on the
frequencies where ``|S| > M/3`` plus every exact peak found so far (adaptive
refinement: the exact ``||S||_inf`` of each candidate adds its peak frequency).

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
exact figures improve (lexicographically: first the bound violation
``max(0, ln(||S||/M))``, then the margin); the radius then grows, otherwise it
halves.  So the gridded pieces can lie without harm: where they lied the
exact check rejects the step, the points are added (sensitivity peaks), new
crossovers enter the tracked set, and the solve is repeated.

Multistart seeds: the paper's ``C3``, ``1.09 C3`` and ``Co1`` when the plant
is of the acrobot family, the Nevanlinna-Pick controller
(:func:`synth.sensitivity_bound.min_sensitivity`), user seeds, reductions
(hook: ``synth.reduce.seed_controllers(plant, order)``), then random
perturbations of those (``seed``), or random points made stabilizing by a
phase-one solve of the pole equalities when no structured seed fits.

Verification and infeasibility
------------------------------
The returned controller is re-checked by :func:`synth.design.verify.verify_controller`
(controller poles, closed-loop stability, stability intervals, exact delay
margin, exact ``||S||_inf``); ``status`` is ``"verified"`` only then.  A bound
``M`` at or below the Nevanlinna-Pick optimum raises
:class:`~synth.errors.InfeasibleError` (the CLI exits with status 2); a bound
above it that no start met returns ``status = "unverified"`` with the reason.
"""

from .engine import DesignResult, StartRecord, design, paper_seeds  # noqa: F401
from .parameterize import STRUCTURES, Parameterization, make_parameterization  # noqa: F401
from .verify import Verification, verify_controller  # noqa: F401

__all__ = [
    "design",
    "DesignResult",
    "StartRecord",
    "paper_seeds",
    "make_parameterization",
    "Parameterization",
    "STRUCTURES",
    "verify_controller",
    "Verification",
]
