"""Order continuation: designs of increasing order, each seeded by the one below.

A design of order ``n`` started from the verified optimum of order ``n - 1``
times a cancelling pole/zero pair (:func:`synth.design.seeds.continuation_seeds`)
starts exactly at that optimum, and the engine accepts only steps that raise
the exact margin, so order ``n`` is never worse than order ``n - 1``.  The
pair's placement (factors of the critical crossover frequency, inside the
bandwidth and above it) is where the optimizer can open a new lead or lag; a
lower-order optimum padded with a bare fast pole (the parameterization's
default) offers no such direction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

from ..core.display import Display
from ..core.status import DesignStatus
from ..errors import InvalidSystemError
from .seeds import CONTINUATION_PLACEMENTS, continuation_seeds
from .settings import DesignSettings
from .solver import DesignResult, MultiStartSolver

__all__ = ["OrderContinuationResult", "design_orders"]


@dataclass(frozen=True, kw_only=True)
class OrderContinuationResult(Display):
    """The designs of an order continuation, lowest order first.

    Attributes
    ----------
    orders : tuple of int
        The orders designed, ascending.
    results : tuple of DesignResult
        One design per order.
    status : DesignStatus
        That of the highest-order design.
    placements : tuple of float
        The pair placements used (factors of the critical crossover frequency).
    """

    _headline = ("orders", "status")

    orders: tuple
    results: tuple
    status: DesignStatus
    placements: tuple

    @property
    def best(self) -> DesignResult:
        """The highest-order design (never worse than a lower order it was seeded from)."""
        return self.results[-1]

    @property
    def delay_margins(self) -> tuple:
        """Exact verified margin (s) per order (0 for a design that did not verify)."""
        return tuple(r.delay_margin if r.status == DesignStatus.VERIFIED else 0.0 for r in self.results)

    def to_dict(self) -> dict:
        return {"orders": list(self.orders), "status": self.status, "placements": list(self.placements),
                "delay_margins": list(self.delay_margins), "results": [r.to_dict() for r in self.results]}


def design_orders(plant, orders: Sequence[int], settings: DesignSettings | None = None, *,
                  extra_seeds: Sequence = (), placements: Sequence[float] = CONTINUATION_PLACEMENTS,
                  extra_seeds_for: Callable[[int], Sequence] | None = None,
                  progress: Callable[[str], None] | None = None,
                  on_result: Callable[[DesignResult], None] | None = None) -> OrderContinuationResult:
    """Design every order of ``orders`` (ascending), each seeded by the best verified lower order.

    Order ``orders[0]`` is an ordinary design.  Every later order ``n`` gets,
    beside the engine's own seeds and ``extra_seeds``, the continuation seeds
    (:func:`synth.design.seeds.continuation_seeds`) of the best verified
    controller of the orders below (largest exact margin), one per placement.
    The settings (bound, goals, budgets) are the same for every order except
    ``order``.

    Parameters
    ----------
    plant : SystemLike
        The plant (one plant; plant sets are not continued).
    orders : sequence of int
        Controller orders, strictly increasing.
    settings : DesignSettings, optional
        The design settings (``order`` is overridden per design; default
        :class:`DesignSettings` defaults).  Structure ``general`` only.
    extra_seeds : sequence of (name, controller)
        More seeds, offered to every order.
    placements : sequence of float
        Pair placements, factors of the critical crossover frequency.
    extra_seeds_for : callable, optional
        ``extra_seeds_for(n)`` gives further seeds for order ``n`` (e.g.
        :func:`synth.design.seeds.higher_order_reduction_seeds`).
    progress : callable, optional
        ``progress(message)`` for one line per start.
    on_result : callable, optional
        ``on_result(result)`` after each order's design (to store it before the next one).

    Returns
    -------
    OrderContinuationResult

    Raises
    ------
    InvalidSystemError
        For an empty or non-increasing ``orders`` or a structure other than ``general``.
    """
    settings = DesignSettings() if settings is None else settings
    orders = tuple(int(n) for n in orders)
    if not orders or any(b <= a for a, b in zip(orders, orders[1:])):
        raise InvalidSystemError(f"orders must be a non-empty increasing sequence, got {list(orders)!r}")
    if settings.structure != "general":
        raise InvalidSystemError(f"order continuation needs the general structure, got {settings.structure!r}")
    results: list[DesignResult] = []
    best: DesignResult | None = None
    for n in orders:
        seeds = list(extra_seeds)
        if extra_seeds_for is not None:
            seeds += list(extra_seeds_for(n))
        if best is not None:
            seeds += [(f"order {best.order} {name}", C)
                      for name, C in continuation_seeds(plant, best.controller, n, placements)]
        say = None if progress is None else (lambda m, n=n: progress(f"[order {n}] {m}"))
        r = MultiStartSolver(plant, settings.replace(order=n), extra_seeds=seeds, progress=say).solve()
        results.append(r)
        if on_result is not None:
            on_result(r)
        if r.status == DesignStatus.VERIFIED and (best is None or r.delay_margin > best.delay_margin):
            best = r
    return OrderContinuationResult(orders=orders, results=tuple(results), status=results[-1].status,
                                   placements=tuple(float(f) for f in placements))
