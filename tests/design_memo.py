"""Short designs that several test files start from, computed once per test run (:mod:`shared_memo`).

A design is deterministic in its plant and settings (an IPOPT-iteration budget, no CPU cap that
binds), so tests that need the same short design share one: under pytest-xdist the other worker
loads the pickled :class:`synth.design.DesignResult`.
"""

from __future__ import annotations

from shared_memo import shared


def paper_order3(bound: float | None):
    """``design(paper_plant(1.281), order=3, max_sensitivity=bound, starts=1)`` on 500 IPOPT iterations.

    One start and ``iteration_limit = start_iteration_limit = 500`` (exactly reproducible), well
    short of a full design: 0.2105 s without a bound, 0.1934 s at ``||S|| <= 13``.

    Parameters
    ----------
    bound : float or None
        The bound on ``||S||_inf``.
    """
    from synth.design import design
    from synth.plants import paper_plant

    bound = None if bound is None else float(bound)
    return shared(repr(("design_memo.paper_order3", bound)),
                  lambda: design(paper_plant(1.281), order=3, max_sensitivity=bound, starts=1, iteration_limit=500,
                                 start_iteration_limit=500))


def share_reduction_seeds() -> None:
    """Route the design engine's per-process memo of the reduced optimal seeds through :mod:`shared_memo`.

    Every order-3 (and order-2) design of a plant of the paper's family starts from reduced optimal
    controllers (:func:`synth.design.seeds.reduction_seeds`, 1.4 s of CPU per plant and orders), memoized
    per process by the engine, so each xdist worker computed them again for the common plants.  A
    reduction that fails raises, and nothing is stored for it.
    """
    import synth.design.seeds as engine

    inner = engine._paper_scale_reductions
    if getattr(inner, "_shared", False):
        return

    def cached(z: float, p1: float, p2: float, ko: float, orders: tuple) -> tuple:
        key = repr(("synth.design.seeds._paper_scale_reductions", float(z), float(p1), float(p2), float(ko),
                    tuple(orders)))
        return shared(key, lambda: inner(z, p1, p2, ko, orders))

    cached._shared = True
    engine._paper_scale_reductions = cached
