"""One rational controller of a given order from the exact target, by one of three methods.

``"fit"``
    Vector fitting of ``C_target(jw)`` on the band (:mod:`synth.reduce.fit`),
    by default of the core ``Co`` of eq. (2) so that the structure of the
    paper's controller is kept (``order(C) = order(Co) + 2``).
``"balred"``
    Balanced truncation (:mod:`synth.reduce.balred`) of the Padé controller
    (:mod:`synth.reduce.pade`).
``"pade"``
    The Padé controller of the largest odd degree whose minimal realization
    has at most the requested number of states.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

from ..core.display import Display
from ..core.status import SolveStatus
from ..errors import SynthError
from ..optimal import OptimalQ
from ..strong import DEFAULT_EPS
from ..strong import controller as strong_controller
from .balred import balanced_truncation
from .fit import vector_fit
from .pade import DEFAULT_PADE, pade_controller
from .target import DEFAULT_BAND, band_grid, target_response

__all__ = ["METHODS", "DEFAULT_METHOD", "STRUCTURES", "Reduction", "reduce_controller"]

METHODS = ("fit", "balred", "pade")
DEFAULT_METHOD = "fit"
STRUCTURES = ("eq2", "full")


@dataclass(frozen=True, kw_only=True)
class Reduction(Display):
    """One reduced controller (before its analysis).

    Attributes
    ----------
    controller : control.TransferFunction or None
        Monic-denominator transfer function; ``None`` when the method cannot
        give a controller of the requested order.
    method : str
        ``"fit"``, ``"balred"`` or ``"pade"``.
    requested_order : int
        The order asked for.
    status : SolveStatus
        ``OK`` or ``UNAVAILABLE``.
    reason : str
        Why no controller exists (empty when ``OK``).
    details : dict
        Method details (fit iterations and band, Padé degree and full order, ...).
    """

    _headline = ("method", "requested_order", "controller", "status")

    controller: control.TransferFunction | None
    method: str
    requested_order: int
    status: SolveStatus = SolveStatus.OK
    reason: str = ""
    details: dict = field(default_factory=dict)

    @property
    def order(self) -> int | None:
        """Actual order (denominator degree) of the controller; ``None`` when unavailable."""
        if self.controller is None:
            return None
        return len(np.asarray(self.controller.den[0][0])) - 1

    def to_dict(self) -> dict:
        """Every field as plain values (the controller as ``num``/``den`` lists)."""
        out = {"method": self.method, "requested_order": self.requested_order, "order": self.order,
               "status": self.status.value, "reason": self.reason, "details": dict(self.details)}
        if self.controller is not None:
            out["num"] = np.asarray(self.controller.num[0][0], float).tolist()
            out["den"] = np.asarray(self.controller.den[0][0], float).tolist()
        return out


def _monic_tf(sys) -> control.TransferFunction:
    tf = control.tf(sys)
    num = np.asarray(tf.num[0][0], float)
    den = np.asarray(tf.den[0][0], float)
    return control.tf(num / den[0], den / den[0])


def reduce_controller(opt: OptimalQ, order: int, method: str = DEFAULT_METHOD, *,
                      band: tuple[float, float] = DEFAULT_BAND, tau: float | None = DEFAULT_EPS,
                      pade: int = DEFAULT_PADE, points: int = 400, structure: str = "eq2",
                      pade_cache: dict | None = None) -> Reduction:
    """A rational controller of ``order`` approximating ``C_target = C_opt / (tau s + 1)^2``.

    Parameters
    ----------
    opt : OptimalQ
        The exact optimal Q / controller.
    order : int
        Controller order, ``>= 1``.
    method : {"fit", "balred", "pade"}
        See the module docstring.
    band : (float, float)
        Fit band (rad/s).
    tau : float or None
        Roll-off of the target.
    pade : int
        Padé degree of the model ``"balred"`` truncates.
    points : int
        Frequencies of the fit.
    structure : {"eq2", "full"}
        ``"eq2"``: fit the core ``Co`` and rebuild the controller of eq. (2)
        (orders ``>= 2``); ``"full"``: fit ``C_target`` itself.
    pade_cache : dict, optional
        Padé controllers by degree, shared between calls for one ``opt`` and ``tau``.

    Returns
    -------
    Reduction

    Raises
    ------
    SynthError
        For an unknown method or structure or an order below 1.
    """
    if method not in METHODS:
        raise SynthError(f"unknown reduction method {method!r}; choose one of {', '.join(METHODS)}")
    if structure not in STRUCTURES:
        raise SynthError(f"unknown structure {structure!r}; choose one of {', '.join(STRUCTURES)}")
    order = int(order)
    if order < 1:
        raise SynthError(f"controller orders must be >= 1, got {order}")
    cache = pade_cache if pade_cache is not None else {}

    def pade_model(k: int) -> control.StateSpace:
        if k not in cache:
            cache[k] = pade_controller(opt, k, tau)
        return cache[k]

    if method == "fit":
        w = band_grid(band, points)
        Pb = opt.problem
        if structure == "eq2" and order >= 2:
            # fit Co = C ko (s+z)(eps s+1) / ((s+p1)(s+p2)) and rebuild C from eq. (2): order(C) = order(Co) + 2
            s = 1j * w
            co = target_response(opt, w, tau) * Pb.ko * (s + Pb.z) * (Pb.eps * s + 1) / ((s + Pb.p1) * (s + Pb.p2))
            fit = vector_fit(s, co, order - 2, band=band)
            Cr = strong_controller(fit.tf(), Pb.z, Pb.p1, Pb.p2, Pb.ko, Pb.eps)
            return Reduction(controller=_monic_tf(Cr), method=method, requested_order=order,
                             details={"iterations": fit.iterations, "band": list(band), "structure": "eq2"})
        fit = vector_fit(1j * w, target_response(opt, w, tau), order, band=band)
        return Reduction(controller=_monic_tf(fit.tf()), method=method, requested_order=order,
                         details={"iterations": fit.iterations, "band": list(band), "structure": "full"})
    if method == "balred":
        full = pade_model(pade)
        red = full if order >= full.nstates else balanced_truncation(full, order)
        return Reduction(controller=_monic_tf(red), method=method, requested_order=order,
                         details={"pade": pade, "full_order": full.nstates})
    # pade alone: the largest odd k whose minimal realization has <= order states
    best = None
    for k in range(1, 14, 2):
        if pade_model(k).nstates <= order:
            best = (k, pade_model(k))
        else:
            break
    if best is None:
        reason = f"the Padé-1 controller already has {pade_model(1).nstates} states"
        return Reduction(controller=None, method=method, requested_order=order, status=SolveStatus.UNAVAILABLE,
                         reason=reason, details={"reason": reason})
    return Reduction(controller=_monic_tf(best[1]), method=method, requested_order=order,
                     details={"pade": best[0], "full_order": best[1].nstates})
