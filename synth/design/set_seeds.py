"""Seeds for a plant set: a stable controller that stabilizes *every* plant of the set.

A margin-optimal design for the nominal plant usually sits at the edge of
stability (its delay margin is large because its loop gain is close to 1 over a
wide band), so it rarely stabilizes the other plants of a set, and the NLP over
the set needs a start where every plant is stable.  :func:`set_stabilizing_seed`
finds one cheaply, from candidate controllers (the paper's controllers built for
*each* member of the set, the nominal design...):

1. every candidate is scored on the set by its closed-loop roots at zero delay
   (how many plants it stabilizes and how far the unstable roots lie to the
   right, in the nominal plant's frequency unit);
2. from the best few, a Nelder-Mead search over the candidate's *factored*
   parameters (log gain; real zeros as values, complex zeros as log modulus and
   angle; poles as log magnitudes and log damping ratios, so every point is a
   stable controller) drives those roots into the left half-plane, then pushes
   the worst plant's stability degree to a small positive level;
3. the first point that stabilizes every plant is returned; the caller (the
   multistart solver over the set) maximizes the worst-case margin from it and
   verifies the result exactly.

Only roots of the characteristic polynomials are computed here (no margin, no
norm): the search is a seed generator, never a result.  Everything runs in the
frequency unit of the nominal plant, so a time-scaled set gives the time-scaled
seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ..lti import Rational, SystemLike, as_rational
from .parameterize import characteristic_frequency
from .scaling import structural_rational, time_scaled

__all__ = ["SetSeed", "set_stability_score", "set_stabilizing_seed"]

#: Stability degree (normalized frequency) the search aims at once every plant is stable.
TARGET_DEGREE = 1e-2


@dataclass(frozen=True, kw_only=True)
class SetSeed:
    """A controller that stabilizes every plant of a set (at zero delay).

    Attributes
    ----------
    name : str
        The candidate it came from.
    controller : Rational
        The controller, in the plants' own time unit.
    degree : float
        Its worst stability degree over the set (``-max Re`` of the closed-loop
        roots, in units of the nominal plant's characteristic frequency; > 0).
    evaluations : int
        Root evaluations spent by the search.
    """

    name: str
    controller: Rational
    degree: float
    evaluations: int

    def to_dict(self) -> dict:
        return {"name": self.name, "degree": self.degree, "evaluations": self.evaluations,
                "controller": {"num": self.controller.num.tolist(), "den": self.controller.den.tolist()}}


def _factored(C: Rational) -> tuple[float, list[tuple[str, float, float]], list[tuple[str, float, float]]]:
    """``(gain, zero factors, pole factors)`` of a controller with a nonzero leading denominator."""
    k = float(C.num[0] / C.den[0])

    def factors(roots):
        out = []
        for r in roots:
            if abs(r.imag) <= 1e-9 * max(abs(r), 1e-300):
                out.append(("real", float(r.real), 0.0))
            elif r.imag > 0:
                out.append(("pair", float(abs(r)), float(np.angle(r))))
        return out

    return k, factors(np.roots(C.num)), factors(np.roots(C.den))


class _Search:
    """The factored parameters of one candidate and the score of a point."""

    def __init__(self, plants: Sequence[Rational], C: Rational):
        self.plants = plants
        k, zeros, poles = _factored(C)
        self.sign = 1.0 if k > 0 else -1.0
        self.zeros, self.poles = zeros, poles
        x = [np.log(abs(k))]
        for kind, a, b in zeros:
            x += [a] if kind == "real" else [np.log(a), b]
        for kind, a, b in poles:
            if kind == "real":
                x += [np.log(max(-a, 1e-12))]
            else:
                x += [np.log(a), np.log(max(-np.cos(b), 1e-12))]
        self.x0 = np.array(x, float)
        self.evaluations = 0

    def controller(self, x: np.ndarray) -> Rational:
        i = 1
        num, den = np.array([1.0]), np.array([1.0])
        for kind, _, _ in self.zeros:
            if kind == "real":
                num = np.polymul(num, [1.0, -x[i]])
                i += 1
            else:
                m, th = np.exp(x[i]), x[i + 1]
                num = np.polymul(num, [1.0, -2 * m * np.cos(th), m * m])
                i += 2
        for kind, _, _ in self.poles:
            if kind == "real":
                den = np.polymul(den, [1.0, np.exp(x[i])])
                i += 1
            else:
                w, zeta = np.exp(x[i]), np.exp(x[i + 1])
                den = np.polymul(den, [1.0, 2 * zeta * w, w * w])
                i += 2
        return Rational(self.sign * np.exp(x[0]) * num, den)

    def degrees(self, x: np.ndarray) -> np.ndarray:
        """Stability degree of each plant's loop at zero delay (> 0: stable)."""
        self.evaluations += 1
        C = self.controller(x)
        return set_stability_score(self.plants, C)

    def merit(self, x: np.ndarray) -> float:
        d = self.degrees(x)
        bad = d[d <= 0]
        if bad.size:
            # each unstable plant costs 1, plus how far right its roots lie (bounded)
            a = -bad
            return float(bad.size + np.sum(a / (1.0 + a)))
        return -float(min(np.min(d), TARGET_DEGREE))


def set_stability_score(plants: Sequence[Rational], controller: Rational) -> np.ndarray:
    """``-max Re`` of the closed-loop roots at zero delay of ``controller`` on each plant.

    Parameters
    ----------
    plants : sequence of Rational
        The plants (in the frequency unit the degrees are wanted in).
    controller : Rational
        A controller (negative unity feedback).

    Returns
    -------
    numpy.ndarray
        One stability degree per plant (positive: that loop is stable).
    """
    out = np.empty(len(plants))
    for j, P in enumerate(plants):
        char = np.polyadd(np.polymul(P.den, controller.den), np.polymul(P.num, controller.num))
        out[j] = -float(np.max(np.roots(char).real))
    return out


def set_stabilizing_seed(plants: Sequence[SystemLike], candidates: Sequence[tuple[str, SystemLike]], *,
                         tries: int = 3, max_evaluations: int = 1500) -> SetSeed | None:
    """A stable controller stabilizing every plant of ``plants``, searched from ``candidates``.

    Parameters
    ----------
    plants : sequence of SystemLike
        The plant set (the first plant sets the frequency unit).
    candidates : sequence of (str, SystemLike)
        Stable starting controllers (named); unstable or improper ones are skipped.
    tries : int
        How many of the best-ranked candidates are searched from.
    max_evaluations : int
        Root evaluations per candidate's search (each costs one root-finding per plant).

    Returns
    -------
    SetSeed or None
        The first controller found that stabilizes every plant, or ``None``.
    """
    if not candidates:
        return None
    Ps = [as_rational(p, "plant") for p in plants]
    w0 = characteristic_frequency(Ps[0])
    Pn = [time_scaled(structural_rational(P.num, P.den), w0) for P in Ps]
    ranked = []
    for name, C in candidates:
        r = as_rational(C, f"seed controller {name!r}")
        if len(r.num) > len(r.den) or r.den[0] == 0 or np.any(np.roots(r.den).real >= 0):
            continue
        Cn = time_scaled(structural_rational(r.num, r.den), w0)
        search = _Search(Pn, Cn)
        ranked.append((search.merit(search.x0), name, search))
    ranked.sort(key=lambda t: t[0])
    for merit0, name, search in ranked[:max(int(tries), 1)]:
        if merit0 < 0:
            x = search.x0
        else:
            res = minimize(search.merit, search.x0, method="Nelder-Mead",
                           options={"maxfev": int(max_evaluations), "adaptive": True, "xatol": 1e-8, "fatol": 1e-10})
            x = res.x
        d = search.degrees(x)
        if np.all(d > 0):
            Cn = search.controller(x)
            return SetSeed(name=name, controller=time_scaled(Cn, 1.0 / w0), degree=float(np.min(d)),
                           evaluations=search.evaluations)
    return None
