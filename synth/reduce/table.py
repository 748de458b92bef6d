"""Reduced controllers of several orders for one problem, each analysed exactly."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Iterable

from ..core.display import Display, data_frame
from ..core.status import SolveStatus
from ..errors import SynthError
from ..optimal import DEFAULT_DH, OptimalQ, optimal_q
from ..plants import DEFAULT_P1, DEFAULT_P2
from ..strong import DEFAULT_EPS, strong_problem
from .analyse import ReducedController, analyse_controller, tune_gain
from .methods import DEFAULT_METHOD, reduce_controller
from .pade import DEFAULT_PADE
from .target import DEFAULT_BAND

__all__ = ["ReductionResult", "parse_orders", "reduce_optimal"]


@dataclass(frozen=True, kw_only=True)
class ReductionResult(Display):
    """Reduced controllers of several orders for one problem.

    Attributes
    ----------
    optimal : OptimalQ
        The exact optimal Q / controller.
    method : str
        Reduction method.
    tau : float
        Roll-off time constant of the target.
    band : (float, float)
        Fit band (rad/s).
    rolled_off_level : float
        ``||R - e^{-hs} N Q_opt/(tau s + 1)^2||_inf`` of the rolled-off target.
    entries : tuple of ReducedController
        One per requested order.
    status : SolveStatus
        ``OK`` (every entry carries its own status).
    """

    _headline = ("method", ("tau", "s"), "entries", "status")

    optimal: OptimalQ
    method: str
    tau: float
    band: tuple[float, float]
    rolled_off_level: float
    entries: tuple[ReducedController, ...]
    status: SolveStatus = SolveStatus.OK

    def best(self, max_order: int | None = None) -> ReducedController | None:
        """The stable controller with the largest delay margin (up to ``max_order``).

        Parameters
        ----------
        max_order : int, optional
            Largest order considered.
        """
        pool = list(self.entries) + [e.tuned for e in self.entries if e.tuned is not None]
        c = [e for e in pool if e.stable and e.status == SolveStatus.OK and (max_order is None or e.order <= max_order)]
        return max(c, key=lambda e: e.delay_margin) if c else None

    def to_pandas(self):
        """The reduction table as a :class:`pandas.DataFrame` (pandas optional).

        One row per entry, followed by its gain-tuned variant when there is one
        (``tuned`` column ``True``).

        Returns
        -------
        pandas.DataFrame
            Columns ``order``, ``requested_order``, ``method``, ``tuned``, ``gain``, ``stable``,
            ``stable_at_zero``, ``delay_margin`` (s), ``peak_sensitivity``, ``fit_error``,
            ``stable_at_design_delay``, ``status``, ``reason``.

        Raises
        ------
        SynthError
            When pandas is not installed.
        """
        rows = []
        for e in self.entries:
            rows.append((e, False, e.details.get("requested_order", e.order)))
            if e.tuned is not None:
                rows.append((e.tuned, True, e.details.get("requested_order", e.order)))
        return data_frame({
            "order": [e.order for e, _, _ in rows],
            "requested_order": [r for _, _, r in rows],
            "method": [e.method for e, _, _ in rows],
            "tuned": [t for _, t, _ in rows],
            "gain": [e.gain for e, _, _ in rows],
            "stable": [e.stable for e, _, _ in rows],
            "stable_at_zero": [e.stable_at_zero for e, _, _ in rows],
            "delay_margin": [e.delay_margin for e, _, _ in rows],
            "peak_sensitivity": [e.peak_sensitivity for e, _, _ in rows],
            "fit_error": [e.fit_error for e, _, _ in rows],
            "stable_at_design_delay": [e.stable_at_design_delay for e, _, _ in rows],
            "status": [e.status.value for e, _, _ in rows],
            "reason": [e.reason for e, _, _ in rows],
        })

    def to_dict(self) -> dict:
        """Every field as plain values."""
        return {
            "status": self.status.value, "method": self.method, "tau": self.tau, "band": list(self.band),
            "optimal": self.optimal.to_dict(), "rolled_off_level": self.rolled_off_level,
            "entries": [e.to_dict() for e in self.entries],
        }


def parse_orders(orders: Iterable[int] | str) -> list[int]:
    """Controller orders from ``"1:13"`` (inclusive), ``"3,5,13"`` or an iterable of ints.

    Parameters
    ----------
    orders : iterable of int or str
        The orders.

    Returns
    -------
    list of int

    Raises
    ------
    SynthError
        For malformed text or an order below 1.
    """
    if isinstance(orders, str):
        text = orders.strip()
        try:
            if ":" in text:
                a, b = text.split(":")
                out = list(range(int(a), int(b) + 1))
            else:
                out = [int(t) for t in text.replace(",", " ").split()]
        except ValueError:
            raise SynthError(f"orders must look like 1:13 or 3,5,13, got {orders!r}") from None
    else:
        out = [int(o) for o in orders]
    if not out or min(out) < 1:
        raise SynthError(f"orders must be positive integers, got {orders!r}")
    return out


def reduce_optimal(z: float = 1.281, orders: Iterable[int] | str = range(1, 14), method: str = DEFAULT_METHOD, *,
                   p1: float = DEFAULT_P1, p2: float = DEFAULT_P2, ko: float = 1.0, eps: float = DEFAULT_EPS,
                   h: float | None = None, dh: float = DEFAULT_DH, level: float = 1.0,
                   tau: float = DEFAULT_EPS, band: tuple[float, float] = DEFAULT_BAND, pade: int = DEFAULT_PADE,
                   horizon: float | None = None, structure: str = "eq2", tune: bool = True,
                   s_max: float = 100.0, progress: Callable[[str], None] | None = None,
                   opt: OptimalQ | None = None) -> ReductionResult:
    """Reduced controllers of every requested order, each analysed exactly.

    Parameters
    ----------
    z : float
        The plant's right-half-plane zero.
    orders : iterable of int or str
        Controller orders (``"1:13"`` inclusive).
    method : {"fit", "balred", "pade"}
        See :mod:`synth.reduce.methods`; ``"fit"`` is the default (most
        accurate, see ``benchmarks/bench_reduce.py``).
    p1, p2 : float
        The plant's unstable poles.
    ko : float
        Plant gain (the controllers are for it).
    eps : float
        Roll-off of eq. (2).
    h : float, optional
        Design delay (default ``h_max(level) - dh``).
    dh : float
        Distance of the default design delay below ``h_max``.
    level : float
        Level of ``h_max``.
    tau : float
        Roll-off of the target ``C_opt / (tau s + 1)^2``.
    band : (float, float)
        Band of the fit and of the reported fit error (rad/s).
    pade : int
        Padé degree of the model that ``"balred"`` truncates.
    horizon : float, optional
        Largest delay for the stability intervals (default ``1.5 h_max``).
    structure : {"eq2", "full"}
        Fit structure (see :func:`synth.reduce.reduce_controller`).
    tune : bool
        Also analyse the gain-tuned controller of each order (:func:`tune_gain`).
    s_max : float
        ``||S||_inf`` bound of the gain tuning.
    progress : callable, optional
        ``progress(message)`` per order.
    opt : OptimalQ, optional
        A computed optimal Q to reduce (then the plant arguments are not used).

    Returns
    -------
    ReductionResult
    """
    ords = parse_orders(orders)
    if opt is None:
        opt = optimal_q(strong_problem(z, p1, p2, ko=ko, eps=eps), h, level=level, dh=dh)
    cache: dict = {}
    entries = []
    for n in ords:
        if progress:
            progress(f"order {n} ({method})")
        red = reduce_controller(opt, n, method, band=band, tau=tau, pade=pade, structure=structure, pade_cache=cache)
        if red.controller is None:
            entries.append(ReducedController.unavailable(order=n, method=method, ko=opt.problem.ko,
                                                         reason=red.reason, details=red.details))
            continue
        Cr, actual = red.controller, red.order
        det = dict(red.details, requested_order=n)
        raw = analyse_controller(Cr, opt, order=actual, method=method, band=band, tau=tau, horizon=horizon,
                                 details=det)
        if tune:
            k, _ = tune_gain(Cr, opt, s_max=s_max)
            tuned = analyse_controller(k * Cr, opt, order=actual, method=method + "+gain", band=band, tau=tau,
                                       horizon=horizon, details=dict(det, gain=k))
            raw = replace(raw, tuned=replace(tuned, gain=k))
        entries.append(raw)
    return ReductionResult(optimal=opt, method=method, tau=float(tau), band=tuple(band),
                           rolled_off_level=opt.rolled_off_level(tau), entries=tuple(entries))
