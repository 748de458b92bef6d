"""Plant sets: several plants that one controller must serve.

A plant set is a sequence of plants, the first of which is the nominal one.  It
comes from a list of plants (:func:`plant_set`, or ``[[plants]]`` tables in a
problem file) or from an acrobot with uncertain parameters
(:func:`uncertain_acrobot`, or a ``[plant.uncertain]`` table)::

    [plant]
    family = "acrobot"
    lr = 0.53

    [plant.uncertain]
    m1 = "+-10%"          # relative to the nominal value
    m2 = [0.9, 1.1]       # absolute [lo, hi]
    lr = [0.50, 0.56]
    sample = 20           # random plants drawn uniformly in the box (default 0)
    seed = 1              # their seed (default 0)
    vertices = true       # include the 2^k corners of the box (default true)

The uncertain set is the nominal plant, then the ``2^k`` vertices of the box of
the ``k`` ranged quantities (any of ``m1, m2, l1, l2, lc1, lc2, I1, I2`` and
``lr``), then ``sample`` plants drawn uniformly from the box with
:func:`numpy.random.default_rng` seeded by ``seed`` (the same seed gives the
same plants).  Vertices are where extremes of single parameters sit; they are
not guaranteed to be the worst case (the delay margin is not monotone in the
parameters), which is why the sample is there.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, fields, replace
from typing import Any, Sequence

import control
import numpy as np

from .analysis import delay_margin
from .core.display import Display
from .errors import InvalidSystemError, ProblemFileError
from .lti import SystemLike, as_tf, coeffs_to_lists, series
from .plants import AcrobotParams, acrobot, acrobot_poles

__all__ = [
    "UNCERTAIN_PARAMETERS",
    "PlantMember",
    "PlantSet",
    "plant_set",
    "parse_range",
    "uncertain_acrobot",
    "uncertain_from_table",
    "SetMargins",
    "set_delay_margins",
]

UNCERTAIN_PARAMETERS = ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "lr")
_RELATIVE = re.compile(r"^\s*(?:\+-|\+/-|±)\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*%\s*$")


@dataclass(frozen=True, kw_only=True)
class PlantMember(Display):
    """One plant of a set.

    Attributes
    ----------
    label : str
        ``"nominal"``, ``"vertex 3"``, ``"sample 7"``, or the given name.
    kind : str
        ``"nominal"``, ``"vertex"``, ``"sample"`` or ``"given"``.
    plant : control.TransferFunction
        The (linearized) plant.
    params : AcrobotParams or None
        Physical parameters for an acrobot member.
    lr : float or None
        Sensor position for an acrobot member (m).
    """

    _headline = ("label", "kind", "plant")

    label: str
    kind: str
    plant: control.TransferFunction
    params: AcrobotParams | None = None
    lr: float | None = None

    def to_dict(self) -> dict:
        out = {"label": self.label, "kind": self.kind, "plant": coeffs_to_lists(self.plant)}
        if self.params is not None:
            out["params"] = {f.name: getattr(self.params, f.name) for f in fields(self.params)}
            out["lr"] = self.lr
        return out


@dataclass(frozen=True, kw_only=True)
class PlantSet(Display):
    """A sequence of plants, the nominal one first.

    Attributes
    ----------
    members : tuple of PlantMember
        The plants with their labels.
    ranges : dict
        For an uncertain acrobot, each ranged quantity's ``(lo, hi)``; empty otherwise.
    sample : int
        Number of random members.
    seed : int or None
        Seed of the random members (``None`` when there are none).
    """

    _headline = ("members", "ranges", "sample")

    members: tuple[PlantMember, ...]
    ranges: dict
    sample: int = 0
    seed: int | None = None

    def __len__(self) -> int:
        return len(self.members)

    def __iter__(self):
        return iter(self.members)

    @property
    def plants(self) -> tuple[control.TransferFunction, ...]:
        """The plants, nominal first."""
        return tuple(m.plant for m in self.members)

    @property
    def nominal(self) -> PlantMember:
        """The first member."""
        return self.members[0]

    def of_kind(self, kind: str) -> tuple[PlantMember, ...]:
        """The members of one kind (``"vertex"``, ``"sample"``, ...).

        Parameters
        ----------
        kind : str
            The member kind to select: ``"nominal"``, ``"vertex"``, ``"sample"`` or ``"given"``.
        """
        return tuple(m for m in self.members if m.kind == kind)

    def to_dict(self) -> dict:
        return {"ranges": {k: list(v) for k, v in self.ranges.items()}, "sample": self.sample,
                "seed": self.seed, "members": [m.to_dict() for m in self.members]}


def plant_set(plants: Sequence[SystemLike], labels: Sequence[str] | None = None,
              acrobots: Sequence[tuple[AcrobotParams | None, float | None]] | None = None) -> PlantSet:
    """A plant set from a sequence of plants (the first is the nominal one).

    Parameters
    ----------
    plants : sequence of SystemLike
        At least one plant.
    labels : sequence of str, optional
        Their names (default ``"plant 1"``, ``"plant 2"``, ...).
    acrobots : sequence of (AcrobotParams or None, float or None), optional
        For acrobot plants, their parameters and sensor position (kept on the
        members, for the nonlinear simulation); ``(None, None)`` for others.

    Returns
    -------
    PlantSet

    Raises
    ------
    InvalidSystemError
        For an empty sequence, a bad plant, or a label count that does not match.
    """
    plants = list(plants)
    if not plants:
        raise InvalidSystemError("a plant set needs at least one plant")
    if labels is None:
        labels = [f"plant {i + 1}" for i in range(len(plants))]
    labels = [str(x) for x in labels]
    if len(labels) != len(plants):
        raise InvalidSystemError(f"{len(labels)} labels for {len(plants)} plants")
    acrobots = list(acrobots) if acrobots is not None else [(None, None)] * len(plants)
    if len(acrobots) != len(plants):
        raise InvalidSystemError(f"{len(acrobots)} acrobot entries for {len(plants)} plants")
    members = tuple(PlantMember(label=lab, kind="given", plant=as_tf(p, f"plant {lab!r}"), params=a[0],
                                lr=None if a[1] is None else float(a[1]))
                    for lab, p, a in zip(labels, plants, acrobots))
    return PlantSet(members=members, ranges={})


def parse_range(value: Any, nominal: float, name: str) -> tuple[float, float]:
    """A range ``(lo, hi)`` from ``[lo, hi]`` or a relative ``"+-10%"``.

    Parameters
    ----------
    value : list of 2 numbers or str
        Absolute bounds, or ``"+-P%"`` (also ``"+/-P%"``, ``"±P%"``) around ``nominal``.
    nominal : float
        The nominal value.
    name : str
        The quantity's name, for messages.

    Returns
    -------
    (float, float)
        ``lo < hi``.

    Raises
    ------
    InvalidSystemError
        For anything else, ``lo >= hi``, or non-finite bounds.
    """
    if isinstance(value, str):
        m = _RELATIVE.match(value)
        if not m:
            raise InvalidSystemError(f"{name}: expected [lo, hi] or a relative range such as \"+-10%\", got {value!r}")
        frac = float(m.group(1)) / 100.0
        if not 0 < frac < 1:
            raise InvalidSystemError(f"{name}: a relative range must be between 0 and 100 %, got {value!r}")
        lo, hi = nominal * (1 - frac), nominal * (1 + frac)
        return (min(lo, hi), max(lo, hi))
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
        raise InvalidSystemError(f"{name}: expected [lo, hi] or a relative range such as \"+-10%\", got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InvalidSystemError(f"{name}: range bounds must be finite, got {value!r}")
    if lo >= hi:
        raise InvalidSystemError(f"{name}: range needs lo < hi, got {value!r}")
    return lo, hi


def _acrobot_member(label: str, kind: str, values: dict, base: AcrobotParams, lr: float) -> PlantMember:
    phys = {k: v for k, v in values.items() if k != "lr"}
    lr_v = float(values.get("lr", lr))
    desc = ", ".join(f"{k} = {v:.6g}" for k, v in values.items())
    try:
        params = replace(base, **phys)
        acrobot_poles(params)
        P = acrobot(lr_v, params)
    except InvalidSystemError as exc:
        raise InvalidSystemError(f"{label} ({desc or 'nominal'}): {exc}") from None
    return PlantMember(label=label, kind=kind, plant=P, params=params, lr=lr_v)


def uncertain_acrobot(
    ranges: dict,
    *,
    lr: float,
    params: AcrobotParams = AcrobotParams(),
    sample: int = 0,
    seed: int = 0,
    vertices: bool = True,
) -> PlantSet:
    """The acrobot with uncertain parameters: nominal, box vertices and a seeded sample.

    Parameters
    ----------
    ranges : dict
        Quantity name (``m1, m2, l1, l2, lc1, lc2, I1, I2, lr``) to ``[lo, hi]``
        or a relative ``"+-P%"`` (see :func:`parse_range`).
    lr : float
        Nominal sensor position (m).
    params : AcrobotParams
        Nominal parameters.
    sample : int
        Number of plants drawn uniformly from the box.
    seed : int
        Seed of the draw.
    vertices : bool
        Include the ``2^k`` vertices of the box.

    Returns
    -------
    PlantSet
        Members in the order nominal, vertices, sample.

    Raises
    ------
    InvalidSystemError
        For an unknown quantity, a bad range, a bad count or seed, or a member
        that is not a valid acrobot (a sensor off its link, a non-positive
        parameter, poles that are not two real unstable pairs).
    """
    unknown = sorted(set(ranges) - set(UNCERTAIN_PARAMETERS))
    if unknown:
        raise InvalidSystemError(f"unknown uncertain quantity {unknown[0]!r} "
                                 f"(allowed: {', '.join(UNCERTAIN_PARAMETERS)})")
    if isinstance(sample, bool) or not isinstance(sample, (int, np.integer)) or sample < 0:
        raise InvalidSystemError(f"sample must be a whole number >= 0, got {sample!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidSystemError(f"seed must be a whole number >= 0, got {seed!r}")
    names = [k for k in UNCERTAIN_PARAMETERS if k in ranges]
    box = {k: parse_range(ranges[k], float(lr) if k == "lr" else getattr(params, k), k) for k in names}
    members = [_acrobot_member("nominal", "nominal", {}, params, lr)]
    if vertices and names:
        for i, corner in enumerate(itertools.product(*[box[k] for k in names])):
            members.append(_acrobot_member(f"vertex {i + 1}", "vertex", dict(zip(names, corner)), params, lr))
    if sample and names:
        rng = np.random.default_rng(int(seed))
        lo = np.array([box[k][0] for k in names])
        hi = np.array([box[k][1] for k in names])
        draws = lo + (hi - lo) * rng.random((int(sample), len(names)))
        for i, row in enumerate(draws):
            members.append(_acrobot_member(f"sample {i + 1}", "sample", dict(zip(names, row.tolist())), params, lr))
    elif sample:
        raise InvalidSystemError("sample needs at least one uncertain range to draw from")
    return PlantSet(members=tuple(members), ranges=box, sample=int(sample), seed=int(seed) if sample else None)


def uncertain_from_table(table: dict, *, lr: float, params: AcrobotParams, source: str,
                         key: str = "plant.uncertain") -> PlantSet:
    """Read a ``[plant.uncertain]`` table of a problem file (see the module docstring).

    Parameters
    ----------
    table : dict
        The table as read from TOML.
    lr : float
        Nominal sensor position (m).
    params : AcrobotParams
        Nominal parameters.
    source : str
        The file, for messages.
    key : str
        The table's key, for messages.

    Returns
    -------
    PlantSet

    Raises
    ------
    ProblemFileError
        Naming the file and the key at fault.
    """
    if not isinstance(table, dict):
        raise ProblemFileError(f"{source}: key '{key}': expected a table")
    settings = {"sample": 0, "seed": 0, "vertices": True}
    ranges = {}
    for k, v in table.items():
        if k in settings:
            ok = isinstance(v, bool) if k == "vertices" else (isinstance(v, int) and not isinstance(v, bool) and v >= 0)
            if not ok:
                want = "true or false" if k == "vertices" else "a whole number >= 0"
                raise ProblemFileError(f"{source}: key '{key}.{k}': expected {want}, got {v!r}")
            settings[k] = v
        elif k in UNCERTAIN_PARAMETERS:
            ranges[k] = v
        else:
            allowed = ", ".join(UNCERTAIN_PARAMETERS + tuple(settings))
            raise ProblemFileError(f"{source}: unknown key '{key}.{k}' (allowed: {allowed})")
    if not ranges:
        raise ProblemFileError(f"{source}: [{key}] gives no range (any of {', '.join(UNCERTAIN_PARAMETERS)})")
    for k, v in ranges.items():
        try:
            parse_range(v, float(lr) if k == "lr" else getattr(params, k), k)
        except InvalidSystemError as exc:
            raise ProblemFileError(f"{source}: key '{key}.{k}': {exc}") from None
    try:
        return uncertain_acrobot(ranges, lr=lr, params=params, sample=settings["sample"], seed=settings["seed"],
                                 vertices=settings["vertices"])
    except InvalidSystemError as exc:
        raise ProblemFileError(f"{source}: [{key}]: {exc}") from None


@dataclass(frozen=True, kw_only=True)
class SetMargins(Display):
    """Exact delay margins of one controller on every plant of a set.

    Attributes
    ----------
    labels : tuple of str
        The members' labels, nominal first.
    margins : tuple of float
        Delay margin on each member (s); 0 where the loop is unstable at zero delay.
    stable_at_zero : tuple of bool
        Whether each loop is stable without delay.
    worst : float
        The smallest margin over the set (s).
    worst_label : str
        The member where it occurs (the first such).
    nominal : float
        The margin on the nominal (first) member (s).
    """

    _headline = (("worst", "s"), "worst_label", ("nominal", "s"), "margins")

    labels: tuple[str, ...]
    margins: tuple[float, ...]
    stable_at_zero: tuple[bool, ...]
    worst: float
    worst_label: str
    nominal: float

    def to_dict(self) -> dict:
        return {"worst": self.worst, "worst_plant": self.worst_label, "nominal": self.nominal,
                "plants": [{"label": lab, "delay_margin": m, "stable_at_zero": s}
                           for lab, m, s in zip(self.labels, self.margins, self.stable_at_zero)]}


def set_delay_margins(plants: PlantSet, controller: SystemLike) -> SetMargins:
    """The exact delay margin of ``controller`` on every plant of ``plants`` and the worst case.

    Parameters
    ----------
    plants : PlantSet
        The plant set.
    controller : SystemLike
        The controller (negative unity feedback).

    Returns
    -------
    SetMargins
    """
    results = [delay_margin(series(m.plant, controller)) for m in plants]
    margins = tuple(float(r.margin) for r in results)
    k = int(np.argmin(margins))
    return SetMargins(labels=tuple(m.label for m in plants), margins=margins,
                      stable_at_zero=tuple(bool(r.stable_at_zero) for r in results), worst=margins[k],
                      worst_label=plants.members[k].label, nominal=margins[0])
