"""Ceilings and limits shared by the limits tests, computed once per test run.

:func:`synth.limits.delay_margin_ceiling` is deterministic in the plant's coefficients and the
bounds, and one bounded call costs 0.7 to 4 s of CPU (the joint test); several tests of
``test_limits*.py`` ask for the same (plant, bound), so the results are memoized here, keyed by the
plant's coefficients (:func:`synth.lti.as_rational`) and the bounds, once per process and, under
pytest-xdist, once per run (:mod:`shared_memo`: the other worker loads the pickled result).  The
first call computes with the plant it is given; a test that checks a property of the call itself
(scaling, gain, bad bounds) still calls the function on the plants it builds.
"""

from __future__ import annotations

from shared_memo import shared

from synth.limits import CeilingResult, LimitsResult, delay_margin_ceiling, limits
from synth.lti import as_rational


def _key(plant) -> tuple:
    r = as_rational(plant)
    return tuple(float(c) for c in r.num), tuple(float(c) for c in r.den)


def _bound(value: float | None) -> float | None:
    return None if value is None else float(value)


def ceiling(plant, max_sensitivity: float | None = None,
            max_control_sensitivity: float | None = None) -> CeilingResult:
    """``delay_margin_ceiling(plant, max_sensitivity=..., max_control_sensitivity=...)``, memoized."""
    key = repr(("delay_margin_ceiling", _key(plant), _bound(max_sensitivity), _bound(max_control_sensitivity)))
    return shared(key, lambda: delay_margin_ceiling(plant, max_sensitivity=max_sensitivity,
                                                    max_control_sensitivity=max_control_sensitivity))


def limits_of(plant) -> LimitsResult:
    """``limits(plant)`` (no bounds), memoized."""
    return shared(repr(("limits", _key(plant))), lambda: limits(plant))


class _NoCeiling(Exception):
    """The plant is outside the ceiling's hypotheses (nothing is stored for it)."""


def share_design_ceilings() -> None:
    """Route the design engine's per-process ceiling memo (:mod:`synth.design.ceiling`) through :func:`ceiling`'s.

    Every design and sweep with a bound computes the certified ceiling of its (plant, bound); the engine
    memoizes it per process, so each xdist worker computed the common ones (the paper plant at
    ``||S|| <= 13``, 20, ...) again, and again beside the limits tests' equal ceiling.  The engine computes
    ``delay_margin_ceiling(Rational(num, den), max_sensitivity=bound)``, equal (``repr``) to the call
    on the plant itself, so the two share one key.  ``None`` (a plant outside the hypotheses) is not shared.
    """
    import synth.design.ceiling as engine

    inner = engine._cached
    if getattr(inner, "_shared", False):
        return

    def compute(num, den, bound):
        value = inner(num, den, bound)
        if value is None:
            raise _NoCeiling
        return value

    def cached(num: tuple, den: tuple, bound: float | None):
        key = repr(("delay_margin_ceiling", (num, den), _bound(bound), None))
        try:
            return shared(key, lambda: compute(num, den, bound))
        except _NoCeiling:
            return None

    cached._shared = True
    engine._cached = cached
