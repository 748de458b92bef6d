"""``h_max`` and ``gamma_h`` with a choice of method, and the options each method accepts."""

from __future__ import annotations

import math
from typing import Any, Sequence

from ..checks import nonnegative, positive
from ..core.status import SolveStatus
from ..errors import SynthError
from ..lti import SystemLike
from .convex import convex_gamma, convex_h_max
from .exact import exact_gamma, exact_h_max, level_status
from .pade import pade_gamma, pade_h_max
from .problem import OneBlockProblem, one_block_problem
from .results import GammaResult, HmaxResult

__all__ = ["METHODS", "H_MAX_OPTIONS", "GAMMA_OPTIONS", "h_max", "gamma_h"]

METHODS = ("exact", "pade", "convex")

_BOUND_OPTIONS = ("basis", "pole", "grid", "w_max", "check_grid")

H_MAX_OPTIONS: dict[str, tuple[str, ...]] = {
    "exact": ("h_cap", "xtol", "max_steps"),
    "pade": ("order", "xtol", "h_guess"),
    "convex": ("xtol", "h_hi") + _BOUND_OPTIONS,
}
"""The keyword options :func:`h_max` accepts, per method."""

GAMMA_OPTIONS: dict[str, tuple[str, ...]] = {
    "exact": (),
    "pade": ("order",),
    "convex": _BOUND_OPTIONS,
}
"""The keyword options :func:`gamma_h` accepts, per method."""


def _check_method(method: str) -> None:
    if method not in METHODS:
        raise SynthError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")


def _check_options(func: str, method: str, options: dict, accepted: tuple[str, ...]) -> None:
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        names = ", ".join(repr(k) for k in unknown)
        ok = ", ".join(accepted) if accepted else "none"
        raise SynthError(f"{func}(method={method!r}) got unknown option(s) {names}; accepted: {ok}")


def h_max(
    R: SystemLike | OneBlockProblem,
    level: float = 1.0,
    *,
    N: SystemLike | None = None,
    zeros: Sequence[complex] | None = None,
    method: str = "exact",
    **options: Any,
) -> HmaxResult:
    """Maximal delay ``h_max(level) = sup {h : gamma_h < level}``.

    Parameters
    ----------
    R : SystemLike or OneBlockProblem
        Stable rational ``R`` (or a prepared :class:`OneBlockProblem`, then
        ``N`` and ``zeros`` are ignored).
    level : float
        Threshold ``L > 0`` (1 for the small-gain condition; the paper's
        printed numbers match 0.95).
    N : SystemLike, optional
        The factor whose right-half-plane zeros matter (or give ``zeros``).
    zeros : sequence of complex, optional
        The right-half-plane zeros directly.
    method : {"exact", "pade", "convex"}
        ``"exact"``: first root in ``h`` of ``det M(level, h)`` (sign scan +
        brentq; options ``h_cap``, ``xtol``, ``max_steps``).  ``"pade"``:
        brentq on ``h`` of the Padé-Nehari ``gamma_h`` (options ``order``,
        default 8, ``xtol``, ``h_guess``).  ``"convex"``: bisection on ``h`` of
        the convex upper bound, a lower bound on ``h_max`` (options ``xtol``,
        ``h_hi``, ``basis``, ``pole``, ``grid``, ``w_max``, ``check_grid``; slow).
    **options
        Method options as listed (:data:`H_MAX_OPTIONS`).

    Returns
    -------
    HmaxResult
        ``h_max = 0`` with status ``INFEASIBLE`` when ``level <= max(|R(inf)|,
        gamma_0)`` (e.g. a weight with ``|R(z)| >= level``), never ``inf``
        there; ``inf`` with status ``UNBOUNDED`` only when ``||R||_inf < level``;
        ``CAPPED`` when the scan stopped at ``h_cap`` or at its step budget.

    Raises
    ------
    SynthError
        For ``level <= 0``, an unknown method or an option the method does
        not accept; InvalidSystemError for bad systems.
    """
    level = positive(level, "level")
    _check_method(method)
    _check_options("h_max", method, options, H_MAX_OPTIONS[method])
    P = one_block_problem(R, N, zeros=zeros)
    st = level_status(P, level)
    if method == "exact":
        return exact_h_max(P, level, status=st, **options)
    if st.status is not None:
        hm = 0.0 if st.status == SolveStatus.INFEASIBLE else math.inf
        return HmaxResult(h_max=hm, level=level, status=st.status, reason=st.reason, method=method,
                          gamma0=P.gamma0, feedthrough=abs(P.D))
    if method == "pade":
        return pade_h_max(P, level, **options)
    return convex_h_max(P, level, **options)


def gamma_h(
    R: SystemLike | OneBlockProblem,
    h: float,
    *,
    N: SystemLike | None = None,
    zeros: Sequence[complex] | None = None,
    method: str = "exact",
    **options: Any,
) -> GammaResult:
    """``gamma_h = inf_Q ||R - e^{-hs} N Q||_inf`` for one delay.

    Parameters
    ----------
    R : SystemLike or OneBlockProblem
        As in :func:`h_max`.
    h : float
        Delay ``>= 0`` (s).
    N : SystemLike, optional
        As in :func:`h_max`.
    zeros : sequence of complex, optional
        As in :func:`h_max`.
    method : {"exact", "pade", "convex"}
        ``"exact"``: the largest ``sigma`` with ``det M(sigma, h) = 0``, found
        as the root of the increasing function ``sigma -> h_max(sigma) - h``
        (no options).  ``"pade"``: Padé-Nehari (option ``order``, default 8).
        ``"convex"``: upper bound (options ``basis``, ``pole``, ``grid``,
        ``w_max``, ``check_grid``).
    **options
        Method options as listed (:data:`GAMMA_OPTIONS`).

    Returns
    -------
    GammaResult

    Raises
    ------
    SynthError
        For ``h < 0``, an unknown method or an option the method does not accept.
    """
    h = nonnegative(h, "delay h")
    _check_method(method)
    _check_options("gamma_h", method, options, GAMMA_OPTIONS[method])
    P = one_block_problem(R, N, zeros=zeros)
    if method == "pade":
        return pade_gamma(P, h, **options)
    if method == "convex":
        return convex_gamma(P, h, **options)
    return exact_gamma(P, h)
