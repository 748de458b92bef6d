"""Problem files: one case per TOML file, validated on load.

A problem names a plant and, optionally, a controller to analyse and the
settings of a design run::

    name = "C3"
    description = "The paper's third-order controller (eq. 14)"

    [plant]
    family = "paper"          # "paper" | "acrobot" | "rational"
    z = 1.281                 # paper: z, p1, p2, ko
    p1 = 2.24
    p2 = 6.101
    ko = 1.0
    # acrobot: lr = 0.53 and optionally [plant.params] m1 = ..., g = ...
    #   and optionally [plant.uncertain] ranges (a plant set: see synth.plantset)
    # or, instead of [plant], several [[plants]] tables (a plant set, the first nominal)
    # rational: num = [...], den = [...]  (highest power first)

    [controller]              # optional
    gain = 0.6258             # either num/den, or gain with factor lists
    num_factors = [[1, 14.6], [1, 2.24], [1, 6.101]]
    den_factors = [[1, 1.281], [0.001, 1], [0.001, 1]]
    scale = 1.0               # kappa: the controller used is scale * C

    [analysis]                # optional
    horizon = 1.0             # delays analysed for stability intervals (s)

    [design]                  # optional: any field of synth.design.DesignSettings
    order = 3

    [reference]               # optional published numbers, for reports
    delay_margin = 0.1602

Every error names the file, the key and what was expected, as a
:class:`~synth.errors.ProblemFileError`.  The ``[design]`` table is checked
to be a table here and validated key by key (names, types, ranges) by
:meth:`synth.design.DesignSettings.from_mapping` wherever it is used (``synth
design``, ``synth pareto``), before any work: this module sits below the design
engine and does not import it.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InvalidSystemError, ProblemFileError
from .lti import as_rational
from .plants import DEFAULT_P1, DEFAULT_P2, AcrobotParams, acrobot_coeffs, acrobot_poles, acrobot_zero, paper_plant_coeffs

if TYPE_CHECKING:  # pragma: no cover
    import control

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Problem", "load", "loads", "load_dir"]

_TOP_KEYS = {"name", "description", "plant", "plants", "controller", "analysis", "design", "reference"}
_PLANT_KEYS = {
    "paper": {"family", "z", "p1", "p2", "ko"},
    "acrobot": {"family", "lr", "params", "uncertain"},
    "rational": {"family", "num", "den", "ko"},
}
_CONTROLLER_KEYS = {"num", "den", "gain", "num_factors", "den_factors", "scale", "name"}
_ANALYSIS_KEYS = {"horizon"}

#: Most coefficients in one polynomial of a problem file (degree 499).
MAX_COEFFICIENTS = 500


@dataclass(frozen=True, eq=False)
class Problem:
    """A validated problem.

    Attributes
    ----------
    name, description : str
    source : str
        The file it came from (or ``"<string>"``).
    plant_coeffs : (numpy.ndarray, numpy.ndarray)
        The plant's ``(num, den)``, highest power first, ``den`` monic (what :attr:`plant`
        is built from; the command line analyses these without importing python-control).
    ko : float
        The plant gain that controllers in JSON are quoted with.
    family : str
        ``"paper"``, ``"acrobot"`` or ``"rational"``.
    z, p1, p2 : float or None
        The zero and poles of the paper's family (also filled for the acrobot).
    controller_coeffs : (numpy.ndarray, numpy.ndarray) or None
        The controller's ``(num, den)``, scale already applied.
    analysis, design, reference : dict
        The optional tables, as read.
    lr : float or None
        The acrobot's sensor position along link 2 (m), for ``family = "acrobot"``.
    params : AcrobotParams or None
        The acrobot's physical parameters, for ``family = "acrobot"``.
    plant_set : synth.plantset.PlantSet or None
        The plant set of ``[[plants]]`` or ``[plant.uncertain]`` (the first member is the nominal plant).
    """

    name: str
    description: str
    source: str
    plant_coeffs: tuple
    ko: float
    family: str
    z: float | None = None
    p1: float | None = None
    p2: float | None = None
    controller_coeffs: tuple | None = None
    analysis: dict = field(default_factory=dict)
    design: dict = field(default_factory=dict)
    reference: dict = field(default_factory=dict)
    lr: float | None = None
    params: AcrobotParams | None = None
    plant_set: Any = None  # a synth.plantset.PlantSet for [[plants]] or [plant.uncertain]

    @cached_property
    def plant(self) -> control.TransferFunction:
        """The plant as a :class:`control.TransferFunction` (built on first use)."""
        import control

        return control.tf(*self.plant_coeffs)

    @cached_property
    def controller(self) -> control.TransferFunction | None:
        """The controller to analyse (scale applied) as a :class:`control.TransferFunction`, or ``None``."""
        if self.controller_coeffs is None:
            return None
        import control

        return control.tf(*self.controller_coeffs)

    @property
    def plants(self) -> tuple:
        """The plant set's plants (nominal first), or just ``(plant,)``."""
        return self.plant_set.plants if self.plant_set is not None else (self.plant,)

    @property
    def horizon(self) -> float:
        """Delay horizon for stability intervals (``analysis.horizon``, default 1 s)."""
        return float(self.analysis.get("horizon", 1.0))

    def to_dict(self) -> dict:
        from .lti import coeffs_to_lists

        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "family": self.family,
            "plant": coeffs_to_lists(self.plant_coeffs),
            "ko": self.ko,
            "z": self.z,
            "p1": self.p1,
            "p2": self.p2,
            "controller": coeffs_to_lists(self.controller_coeffs) if self.controller_coeffs is not None else None,
        }


class _Reader:
    """Typed access to a TOML table with error messages naming file and key."""

    def __init__(self, source: str):
        self.source = source

    def error(self, key: str, expected: str, got: Any = None) -> ProblemFileError:
        got_txt = "" if got is None else f", got {got!r}"
        return ProblemFileError(f"{self.source}: key '{key}': expected {expected}{got_txt}")

    def table(self, data: dict, key: str, required: bool = False) -> dict:
        val = data.get(key.split(".")[-1])
        if val is None:
            if required:
                raise ProblemFileError(f"{self.source}: missing table [{key}]")
            return {}
        if not isinstance(val, dict):
            raise self.error(key, "a table", val)
        return val

    def number(self, data: dict, key: str, default: float | None = None, positive: bool = False,
               nonzero: bool = False) -> float:
        name = key.split(".")[-1]
        if name not in data:
            if default is None:
                raise ProblemFileError(f"{self.source}: missing key '{key}' (a number)")
            return default
        val = data[name]
        if isinstance(val, bool) or not isinstance(val, (int, float)):
            raise self.error(key, "a number", val)
        val = float(val)
        if not math.isfinite(val):
            raise self.error(key, "a finite number", val)
        if positive and val <= 0:
            raise self.error(key, "a positive number", val)
        if nonzero and val == 0:
            raise self.error(key, "a nonzero number", val)
        return val

    def vector(self, data: dict, key: str) -> np.ndarray:
        return self.coefficients(data.get(key.split(".")[-1]), key)

    def coefficients(self, val: Any, key: str) -> np.ndarray:
        if not isinstance(val, list) or not val:
            raise self.error(key, "a non-empty list of numbers (highest power first)", val)
        if len(val) > MAX_COEFFICIENTS:
            raise self.error(key, f"at most {MAX_COEFFICIENTS} coefficients", f"{len(val)} coefficients")
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in val):
            raise self.error(key, "a list of numbers", val)
        arr = np.asarray(val, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise self.error(key, "finite numbers", val)
        return arr

    def factors(self, data: dict, key: str) -> np.ndarray:
        val = data.get(key.split(".")[-1], [])
        if not isinstance(val, list):
            raise self.error(key, "a list of polynomials such as [[1, 2.24], [0.001, 1]]", val)
        if len(val) > MAX_COEFFICIENTS:
            raise self.error(key, f"at most {MAX_COEFFICIENTS} factors", f"{len(val)} factors")
        poly = np.array([1.0])
        for i, f in enumerate(val):
            poly = np.polymul(poly, self.coefficients(f, f"{key}[{i}]"))
        return poly

    def string(self, data: dict, key: str, default: str, nonempty: bool = False) -> str:
        val = data.get(key.split(".")[-1], default)
        if not isinstance(val, str) or (nonempty and not val.strip()):
            raise self.error(key, "a non-empty string" if nonempty else "a string", val)
        return val

    def unknown(self, data: dict, allowed: set, where: str) -> None:
        extra = sorted(set(data) - allowed)
        if extra:
            raise ProblemFileError(
                f"{self.source}: unknown key '{where}{extra[0]}' (allowed: {', '.join(sorted(allowed))})"
            )


def loads(text: str, source: str = "<string>") -> Problem:
    """Parse and validate a problem from TOML text (see :func:`load`).

    Parameters
    ----------
    text : str
        The TOML text.
    source : str
        Name of its origin, used in error messages.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProblemFileError(f"{source}: not valid TOML: {exc}") from None
    return _from_data(data, source)


def _from_data(data: dict, source: str) -> Problem:
    rd = _Reader(source)
    rd.unknown(data, _TOP_KEYS, "")
    name = rd.string(data, "name", Path(source).stem, nonempty=True)
    description = rd.string(data, "description", "")

    plant_set = members = lr = params = None
    if "plants" in data:  # [[plants]]: each table read like [plant]; the first is the nominal plant
        plants_v = data["plants"]
        if "plant" in data or not isinstance(plants_v, list) or not plants_v \
                or not all(isinstance(t, dict) and "uncertain" not in t for t in plants_v):
            raise ProblemFileError(f"{source}: key 'plants': expected a non-empty array of tables [[plants]] "
                                   "(without [plant] beside it or uncertain ranges inside)")
        members = [_from_data({"plant": t}, f"{source} [[plants]] #{i + 1}") for i, t in enumerate(plants_v)]
        data = {**data, "plant": plants_v[0]}
    plant_t = rd.table(data, "plant", required=True)
    family = plant_t.get("family")
    if not isinstance(family, str) or family not in _PLANT_KEYS:
        raise rd.error("plant.family", 'one of "paper", "acrobot", "rational"', family)
    rd.unknown(plant_t, _PLANT_KEYS[family], "plant.")
    z = p1 = p2 = None
    try:
        if family == "paper":
            z = rd.number(plant_t, "plant.z", positive=True)
            p1 = rd.number(plant_t, "plant.p1", DEFAULT_P1, positive=True)
            p2 = rd.number(plant_t, "plant.p2", DEFAULT_P2, positive=True)
            ko = rd.number(plant_t, "plant.ko", 1.0, nonzero=True)
            plant = _coeffs(paper_plant_coeffs(z, p1, p2, ko), "plant")
        elif family == "acrobot":
            params_t = rd.table(plant_t, "plant.params")
            allowed = set(AcrobotParams.__dataclass_fields__)
            rd.unknown(params_t, allowed, "plant.params.")
            kw = {k: rd.number(params_t, f"plant.params.{k}", positive=True) for k in params_t}
            params = AcrobotParams(**kw)
            lr = rd.number(plant_t, "plant.lr")
            plant = _coeffs(acrobot_coeffs(lr, params), "plant")
            if "uncertain" in plant_t:
                from .plantset import uncertain_from_table

                plant_set = uncertain_from_table(plant_t["uncertain"], lr=lr, params=params, source=source)
            ko = float(plant[0][0])
            z = acrobot_zero(lr, params)
            p1, p2 = acrobot_poles(params)
        else:
            num = rd.vector(plant_t, "plant.num")
            den = rd.vector(plant_t, "plant.den")
            plant = _coeffs((num, den), "plant")
            ko = rd.number(plant_t, "plant.ko", 1.0, nonzero=True)
    except InvalidSystemError as exc:
        raise ProblemFileError(f"{source}: [plant]: {exc}") from None

    controller = None
    ctrl_t = rd.table(data, "controller")
    if ctrl_t:
        rd.unknown(ctrl_t, _CONTROLLER_KEYS, "controller.")
        rd.string(ctrl_t, "controller.name", "controller", nonempty=True)
        if "num" in ctrl_t or "den" in ctrl_t:
            if "num_factors" in ctrl_t or "den_factors" in ctrl_t:
                raise ProblemFileError(
                    f"{source}: [controller]: give either num/den or gain with num_factors/den_factors, not both"
                )
            num = rd.vector(ctrl_t, "controller.num")
            den = rd.vector(ctrl_t, "controller.den")
            gain = rd.number(ctrl_t, "controller.gain", 1.0, nonzero=True)
        else:
            gain = rd.number(ctrl_t, "controller.gain", 1.0, nonzero=True)
            num = rd.factors(ctrl_t, "controller.num_factors")
            den = rd.factors(ctrl_t, "controller.den_factors")
        scale = rd.number(ctrl_t, "controller.scale", 1.0, nonzero=True)
        try:
            controller = _coeffs((gain * scale * num, den), "controller")
        except InvalidSystemError as exc:
            raise ProblemFileError(f"{source}: [controller]: {exc}") from None

    analysis = rd.table(data, "analysis")
    rd.unknown(analysis, _ANALYSIS_KEYS, "analysis.")
    if "horizon" in analysis:
        rd.number(analysis, "analysis.horizon", positive=True)
    design = rd.table(data, "design")
    reference = rd.table(data, "reference")
    for k, v in reference.items():
        if isinstance(v, bool) or not isinstance(v, (int, float, str)):
            raise rd.error(f"reference.{k}", "a number or a string", v)
        if isinstance(v, float) and not math.isfinite(v):
            raise rd.error(f"reference.{k}", "a finite number or a string", v)
    if members is not None:
        from .plantset import plant_set as make_plant_set

        plant_set = make_plant_set([m.plant_coeffs for m in members], acrobots=[(m.params, m.lr) for m in members])
    return Problem(name, description, source, plant, ko, family, z, p1, p2, controller,
                   dict(analysis), dict(design), dict(reference), lr, params if family == "acrobot" else None,
                   plant_set)


def _coeffs(sys, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Validated, normalized ``(num, den)`` of a coefficient system (monic ``den``)."""
    r = as_rational(sys, name)
    return r.num, r.den


def load(path: str | Path) -> Problem:
    """Load and validate a problem file.

    Parameters
    ----------
    path : str or Path
        A ``.toml`` problem file.

    Returns
    -------
    Problem

    Raises
    ------
    ProblemFileError
        When the file is missing, not TOML, or fails validation; the message
        names the file, the key and what was expected.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise ProblemFileError(f"{p}: no such problem file") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise ProblemFileError(f"{p}: cannot read problem file: {exc}") from None
    return loads(text, str(p))


def load_dir(folder: str | Path) -> list[Problem]:
    """Load every ``*.toml`` problem in a folder, sorted by file name.

    Parameters
    ----------
    folder : str or Path
        The folder.
    """
    return [load(p) for p in sorted(Path(folder).glob("*.toml"))]
