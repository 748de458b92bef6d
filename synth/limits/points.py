"""Interpolation data of a plant: its open right-half-plane poles and zeros.

Every stabilizing controller fixes the closed-loop maps at these points
(``T(p) = 1``, ``T(z) = 0``), and every limit in :mod:`synth.limits` is a
Pick-matrix statement about them.  Points on the imaginary axis are *boundary*
interpolation conditions; they are dropped (a Pick test on fewer points is
still a necessary condition, so every ceiling stays valid and every floor stays
a floor, possibly not the tightest one).  Repeated open right-half-plane poles
or zeros would need derivative interpolation and are refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.display import Display
from ..errors import InvalidSystemError
from ..lti import Rational, SystemLike, as_rational

__all__ = ["InterpolationData", "interpolation_data"]

# relative distance below which two right-half-plane points count as repeated
_REPEAT_RTOL = 1e-7
# |Re s| <= this * |s| puts a root on the imaginary axis
_AXIS_RTOL = 1e-10


@dataclass(frozen=True, kw_only=True)
class InterpolationData(Display):
    """Open right-half-plane poles and zeros of a plant, with a frequency scale.

    Attributes
    ----------
    plant : Rational
        The validated plant.
    poles, zeros : tuple of complex
        Open right-half-plane poles and zeros (conjugate pairs both listed).
    axis_poles, axis_zeros : tuple of complex
        Poles and zeros on the imaginary axis (ignored by the Pick tests).
    scale : float
        A power of two near the largest ``|s|`` of the points (1 without
        points): computations run in ``s / scale`` so that rescaling time by a
        power of two changes no bit of any result.
    """

    _headline = ("poles", "zeros", "scale")

    plant: Rational
    poles: tuple[complex, ...]
    zeros: tuple[complex, ...]
    axis_poles: tuple[complex, ...]
    axis_zeros: tuple[complex, ...]
    scale: float

    def to_dict(self) -> dict:
        def pts(v):
            return [[float(c.real), float(c.imag)] for c in v]

        return {"rhp_poles": pts(self.poles), "rhp_zeros": pts(self.zeros),
                "axis_poles": pts(self.axis_poles), "axis_zeros": pts(self.axis_zeros)}


def _split(roots: np.ndarray, what: str) -> tuple[list[complex], list[complex]]:
    rhp, axis = [], []
    for r in np.asarray(roots, complex):
        if abs(r.real) <= _AXIS_RTOL * abs(r) or r == 0:
            axis.append(complex(0.0, r.imag))
        elif r.real > 0:
            rhp.append(complex(r))
    # make conjugate pairs exact conjugates (np.roots returns them to rounding)
    rhp.sort(key=lambda c: (round(c.real, 12), abs(c.imag), c.imag))
    out: list[complex] = []
    used = [False] * len(rhp)
    for i, c in enumerate(rhp):
        if used[i]:
            continue
        used[i] = True
        if abs(c.imag) <= _AXIS_RTOL * abs(c):
            out.append(complex(c.real, 0.0))
            continue
        j = min((k for k in range(len(rhp)) if not used[k]),
                key=lambda k: abs(rhp[k] - c.conjugate()), default=None)
        if j is None or abs(rhp[j] - c.conjugate()) > 1e-6 * abs(c):
            raise InvalidSystemError(f"the {what} {c:.6g} has no complex conjugate: the system is not real")
        used[j] = True
        m = 0.5 * (c + rhp[j].conjugate())
        out.extend([complex(m.real, abs(m.imag)), complex(m.real, -abs(m.imag))])
    for i in range(len(out)):
        for k in range(i):
            if abs(out[i] - out[k]) <= _REPEAT_RTOL * abs(out[i]):
                raise InvalidSystemError(
                    f"repeated right-half-plane {what} at {out[i]:.6g}: derivative interpolation is "
                    "not supported by synth.limits")
    return out, axis


def interpolation_data(plant: SystemLike) -> InterpolationData:
    """The open right-half-plane poles and zeros of a plant, validated.

    Parameters
    ----------
    plant : SystemLike
        A proper SISO plant.

    Returns
    -------
    InterpolationData

    Raises
    ------
    InvalidSystemError
        For an improper plant, a zero plant, repeated right-half-plane poles or
        zeros, or a right-half-plane pole that a zero cancels.
    """
    P = as_rational(plant, "plant")
    if not np.any(P.num):
        raise InvalidSystemError("the plant is zero: no controller acts on it")
    poles, axis_p = _split(P.poles(), "pole")
    zeros, axis_z = _split(P.zeros(), "zero")
    for p in poles:
        for z in zeros:
            if abs(p - z) <= 1e-9 * abs(p):
                raise InvalidSystemError(f"the plant has a pole and a zero at {p:.6g} (unstable cancellation)")
    pts = poles + zeros
    if pts:
        big = max(abs(c) for c in pts)
        scale = 2.0 ** round(math.log2(big))
    else:
        scale = 1.0
    return InterpolationData(plant=P, poles=tuple(poles), zeros=tuple(zeros), axis_poles=tuple(axis_p),
                             axis_zeros=tuple(axis_z), scale=scale)
