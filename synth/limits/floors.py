r"""Floors of the closed-loop norms: no stabilizing controller does better.

* ``||S||_inf``: Nevanlinna-Pick with ``S(p_i) = 0``, ``S(z_j) = 1``
  (:func:`synth.sensitivity_bound.min_sensitivity`, a Pick-matrix SDP with an
  eigenvalue cross-check); at least 1 for a strictly proper plant.
* ``||T||_inf``: Nevanlinna-Pick with ``T(p_i) = 1``, ``T(z_j) = 0``:
  ``inf ||T|| = sqrt(lambda_max(B, A))`` with ``A`` the Cauchy matrix of the
  points and ``B = (v v^H) o A``.  For one pole ``p`` and one zero ``z`` it is
  ``|z + p| / |z - p|``.
* ``||K S||_inf`` (Glover 1986): ``1 / sigma_min``, the smallest Hankel
  singular value of the mirror image ``G(s) = P_u(-s)`` of the antistable part
  ``P_u(s) = sum_i r_i / (s - p_i)`` of ``P``.  For ``P = b / (s - p)``:
  ``G = -b / (s + p)``, whose Hankel singular value is ``|b| / (2 p)``, so the
  floor is ``2 p / |b|``.

Imaginary-axis points are dropped; the floors stay floors.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ..core.display import Display
from ..core.status import SolveStatus
from ..lti import SystemLike
from ..sensitivity_bound import min_sensitivity
from .pick import bounded_real_floor
from .points import InterpolationData, interpolation_data

__all__ = ["FloorResult", "complementary_floor", "control_sensitivity_floor", "sensitivity_floor"]


@dataclass(frozen=True, kw_only=True)
class FloorResult(Display):
    """The infimum of a closed-loop norm over all stabilizing controllers.

    Attributes
    ----------
    norm : str
        ``"S"``, ``"T"`` or ``"KS"``.
    floor : float
        No stabilizing controller gets this norm below ``floor``.
    method : str
        How it was computed.
    status : SolveStatus
        ``OK``.
    """

    _headline = ("norm", "floor", "method", "status")

    norm: str
    floor: float
    method: str
    status: SolveStatus = SolveStatus.OK

    def to_dict(self) -> dict:
        return {"norm": self.norm, "floor": self.floor, "method": self.method, "status": self.status.value}


def _data(plant: SystemLike | InterpolationData) -> InterpolationData:
    return plant if isinstance(plant, InterpolationData) else interpolation_data(plant)


def sensitivity_floor(plant: SystemLike | InterpolationData) -> FloorResult:
    """Smallest ``||S||_inf`` of any stabilizing controller (Nevanlinna-Pick).

    Parameters
    ----------
    plant : SystemLike or InterpolationData
        The plant (or its interpolation data).

    Returns
    -------
    FloorResult
    """
    d = _data(plant)
    if d.axis_poles or d.axis_zeros:
        pts = np.array(d.poles + d.zeros, complex) / d.scale
        vals = np.concatenate([np.zeros(len(d.poles)), np.ones(len(d.zeros))])
        fl = bounded_real_floor(pts, vals)
        if d.plant.relative_degree > 0:
            fl = max(fl, 1.0)
        return FloorResult(norm="S", floor=fl, method="Nevanlinna-Pick (open right-half-plane points)")
    sb = min_sensitivity(d.plant, build_controller=False)
    return FloorResult(norm="S", floor=float(sb.bound_eig), method="Nevanlinna-Pick (synth.sensitivity_bound)")


def complementary_floor(plant: SystemLike | InterpolationData) -> FloorResult:
    """Smallest ``||T||_inf`` of any stabilizing controller (Nevanlinna-Pick, ``T(p) = 1``, ``T(z) = 0``).

    Parameters
    ----------
    plant : SystemLike or InterpolationData
        The plant (or its interpolation data).

    Returns
    -------
    FloorResult
    """
    d = _data(plant)
    pts = np.array(d.poles + d.zeros, complex) / d.scale
    vals = np.concatenate([np.ones(len(d.poles)), np.zeros(len(d.zeros))])
    return FloorResult(norm="T", floor=bounded_real_floor(pts, vals), method="Nevanlinna-Pick")


def _antistable_mirror(d: InterpolationData) -> control.TransferFunction:
    """``G(s) = P_u(-s)``, ``P_u = sum_i r_i / (s - p_i)`` over the open right-half-plane poles."""
    P = d.plant
    roots = P.poles()
    poles = np.array(d.poles, complex)
    num = np.zeros(len(poles), complex)
    for i, p in enumerate(poles):
        k = int(np.argmin(np.abs(roots - p)))
        r = np.polyval(P.num, p) / np.prod(p - np.delete(roots, k))
        rest = np.poly(np.delete(poles, i)) if len(poles) > 1 else np.ones(1)
        num = num + r * np.concatenate([np.zeros(len(poles) - len(rest)), rest])
    den = np.poly(poles)
    # s -> -s: coefficient of s^k times (-1)^k
    def mirror(c):
        n = len(c) - 1
        return np.real(c) * np.array([(-1.0) ** (n - i) for i in range(n + 1)])

    return control.tf(mirror(num), mirror(den))


def control_sensitivity_floor(plant: SystemLike | InterpolationData) -> FloorResult:
    """Smallest ``||K S||_inf`` of any stabilizing controller (Glover's Hankel formula).

    Parameters
    ----------
    plant : SystemLike or InterpolationData
        The plant (or its interpolation data).

    Returns
    -------
    FloorResult
        ``floor = 1 / sigma_min`` (0 without unstable poles: ``K = 0``).
    """
    d = _data(plant)
    if not d.poles:
        return FloorResult(norm="KS", floor=0.0, method="no unstable poles (K = 0)")
    G = _antistable_mirror(d)
    hsv = np.asarray(control.hsvd(control.ss(G)), float)
    return FloorResult(norm="KS", floor=float(1.0 / np.min(hsv)),
                       method="Glover: 1 / smallest Hankel singular value of P_u(-s) (control.hsvd)")
