"""Finite-order controllers from the exact delay-maximizing controller (paper, Section 4).

The target is the exact, infinite-dimensional controller of :mod:`synth.optimal`
with a roll-off that makes it proper (the optimal ``Qm`` does not decay, so eq.
(2) with ``Q_opt`` grows like ``s^2``) ::

    C_target(s) = C_opt(s) / (tau s + 1)^2,       tau = eps = 1e-3 by default,

which is the controller of eq. (2) for the rolled-off, suboptimal
``Q = Q_opt / (tau s + 1)^2`` (its level ``||R - e^{-hs} N Q||_inf`` is
reported).  Three ways to a rational controller of a given order ``n``:

``"fit"``
    Direct rational fit of the exact frequency response ``C_target(jw)`` on the
    band that matters, ``w in [w_lo, w_hi]`` (log grid), by vector fitting
    (Gustavsen and Semlyen's pole relocation, a Sanathanan-Koerner iteration
    in a partial-fraction basis), relative weighting ``1/|C_target|``, unstable
    poles reflected into the left half plane at every iteration (the
    controller is stable by construction).
``"balred"``
    Balanced truncation (python-control ``balred`` / Slycot ``ab09ad``; our
    own square-root method where that fails) of the high-order rational
    controller obtained by the Padé approximation inside the exact formula.
``"pade"``
    The Padé approximation inside the formula itself: ``e^{-h(sI - H)}``
    replaced by the diagonal matrix Padé approximant of degree ``k``, which
    keeps the removable singularities removable (``(sI-H)^{-1}(I - P_k)`` is
    rational with no poles at the eigenvalues of ``H``).  Its order is
    ``6k + 8`` before cancellations; for a requested order ``n`` the largest
    ``k`` whose minimal realization fits is used (none for small ``n``).

Modules
-------
``target``    the exact target response and the band grid
``fit``       vector fitting
``pade``      the Padé controller
``balred``    balanced truncation (Slycot or :mod:`synth.core.balance`)
``methods``   :func:`reduce_controller`: one controller of one order by one method
``analyse``   :func:`analyse_controller`, :func:`tune_gain`
``table``     :func:`reduce_optimal`, :class:`ReductionResult`, :func:`parse_orders`
``seeds``     :func:`seeds_for_design`

Every controller is analysed exactly (:mod:`synth.analysis`): controller
stability, delay margin, every stability interval over the delay up to a
horizon, ``||S||_inf`` at zero delay, and the fit error (max relative error
over the band).  :func:`seeds_for_design` returns the stable reduced
controllers as :class:`control.TransferFunction` for the design engine.
"""

from __future__ import annotations

from .analyse import ReducedController, analyse_controller, tune_gain
from .balred import balanced_truncation
from .fit import VectorFit, vector_fit
from .methods import DEFAULT_METHOD, METHODS, Reduction, reduce_controller
from .pade import DEFAULT_PADE, pade_controller
from .seeds import seeds_for_design
from .table import ReductionResult, parse_orders, reduce_optimal
from .target import DEFAULT_BAND, band_grid, target_response

__all__ = [
    "METHODS",
    "DEFAULT_METHOD",
    "DEFAULT_BAND",
    "DEFAULT_PADE",
    "Reduction",
    "ReducedController",
    "ReductionResult",
    "VectorFit",
    "target_response",
    "band_grid",
    "vector_fit",
    "pade_controller",
    "balanced_truncation",
    "reduce_controller",
    "analyse_controller",
    "tune_gain",
    "parse_orders",
    "reduce_optimal",
    "seeds_for_design",
]
