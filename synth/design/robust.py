"""Robust design: one stable controller for a set of plants, validated on plants it never saw.

:func:`robust_design` maximizes the *worst-case* exact delay margin over a plant
set (a sequence of plants, a :class:`synth.plantset.PlantSet`, or a problem
with a ``plant_set``) with every goal (today the bound ``||S||_inf <= M``)
imposed on every plant.  The engine is the single-plant one
(:class:`~synth.design.solver.MultiStartSolver`) with one block of the NLP per
plant (:mod:`synth.design.nlp`): the controller parameters and the certified
delay are shared, each plant keeps its own closed-loop pole variables, tracked
crossovers, sensitivity peaks, extrema and guards, so the certified delay is
at most every plant's margin; the exact merit of a point is its worst-case
margin (and worst ``||S||_inf``).

Steps:

1. parity interlacing is checked on every plant first (a member that no stable
   controller stabilizes is named in the error), and the bound against every
   member's Nevanlinna-Pick floor;
2. the *nominal design*: a design for the first plant alone (unless given);
3. the set design, seeded by the nominal design's seeds and the nominal
   controller itself (seeds that do not stabilize every plant are first made
   stabilizing by a phase-one solve started at them);
4. verification on every plant of the set (:func:`~synth.design.verify.verify_controller`
   per plant: controller poles, closed-loop stability, stability intervals,
   exact margin, exact ``||S||_inf``);
5. validation on a fresh seeded sample that the optimizer never saw (default
   200 plants drawn uniformly from the box of an uncertain acrobot, see
   :func:`synth.plantset.uncertain_acrobot`).  A plain list of plants has no
   distribution to draw from: then there is no validation sample and the
   result says so.  The validation worst case may be lower than the set's:
   the set is finite, and the margin is not monotone in the parameters.

Both the robust and the nominal controller are evaluated on the set and on
the validation sample, so the result shows what robustness costs on the
nominal plant and what it buys in the worst case.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import control
import numpy as np

from ..core.display import Display
from ..core.status import DesignStatus
from ..errors import InvalidSystemError, NotStronglyStabilizableError, SynthError
from ..lti import as_rational
from ..plants import parity_interlacing
from ..plantset import PlantSet, SetMargins, plant_set, set_delay_margins, uncertain_acrobot
from .seeds import paper_seeds
from .set_seeds import SetSeed, set_stability_score, set_stabilizing_seed
from .settings import DesignSettings
from .solver import DesignResult, MultiStartSolver, plants_of

__all__ = ["RobustDesignResult", "Validation", "robust_design", "validation_sample", "DEFAULT_VALIDATION_SAMPLE",
           "DEFAULT_VALIDATION_SEED", "NOMINAL_SHARE"]

DEFAULT_VALIDATION_SAMPLE = 200
DEFAULT_VALIDATION_SEED = 2026
#: Share of the time budget given to the nominal design when it is not passed in.
NOMINAL_SHARE = 0.4


@dataclass(frozen=True, kw_only=True)
class Validation(Display):
    """Exact margins of the robust and the nominal controller on a validation sample.

    Attributes
    ----------
    available : bool
        A sample was drawn (``False`` for a plain list of plants).
    note : str
        Where the sample comes from, or why there is none.
    size : int
        Number of validation plants.
    seed : int or None
        Seed of the draw.
    robust : SetMargins or None
        Margins of the robust controller, plant by plant.
    nominal : SetMargins or None
        Margins of the nominal design's controller, plant by plant.
    """

    _headline = ("available", "size", ("worst", "s"), "worst_plant")

    available: bool
    note: str
    size: int = 0
    seed: int | None = None
    robust: SetMargins | None = None
    nominal: SetMargins | None = None

    @property
    def worst(self) -> float:
        """Worst exact margin of the robust controller on the sample (s; nan without one)."""
        return self.robust.worst if self.robust is not None else math.nan

    @property
    def worst_plant(self) -> str:
        """The sample plant where it occurs ("" without a sample)."""
        return self.robust.worst_label if self.robust is not None else ""

    @property
    def unstable(self) -> int:
        """Sample plants the robust controller does not stabilize at zero delay."""
        return 0 if self.robust is None else sum(1 for s in self.robust.stable_at_zero if not s)

    def to_dict(self) -> dict:
        return {"available": self.available, "note": self.note, "size": self.size, "seed": self.seed,
                "worst": self.worst if self.available else None, "worst_plant": self.worst_plant,
                "unstable": self.unstable,
                "robust": self.robust.to_dict() if self.robust is not None else None,
                "nominal": self.nominal.to_dict() if self.nominal is not None else None}


@dataclass(frozen=True, kw_only=True)
class RobustDesignResult(Display):
    """Outcome of :func:`robust_design`.

    Attributes
    ----------
    design : DesignResult
        The set design (controller, status over every plant, starts, seeds,
        statistics; ``design.plant_verifications`` holds each plant's exact
        checks).
    nominal_design : DesignResult
        The design for the nominal plant alone (its seeds and controller
        seeded the set design).
    plants : PlantSet
        The design set, nominal first.
    margins : SetMargins
        Exact margins of the robust controller on every plant of the set.
    nominal_margins : SetMargins or None
        Exact margins of the nominal design's controller on the set.
    validation : Validation
        The validation sample (or why there is none).
    wall_time : float
        Seconds, nominal design included.
    set_seed : SetSeed or None
        The seed found to stabilize every plant of the set when no given seed
        did (:func:`synth.design.set_seeds.set_stabilizing_seed`); ``None`` otherwise.
    """

    _headline = ("status", ("worst_margin", "s"), "worst_plant", ("nominal_margin", "s"),
                 ("validation_worst", "s"))

    design: DesignResult
    nominal_design: DesignResult | None
    plants: PlantSet
    margins: SetMargins | None
    nominal_margins: SetMargins | None
    validation: Validation
    wall_time: float
    set_seed: SetSeed | None = None

    @property
    def controller(self) -> control.TransferFunction | None:
        """The robust controller."""
        return self.design.controller

    @property
    def status(self) -> DesignStatus:
        """``VERIFIED`` when every exact check passed on every plant of the set."""
        return self.design.status

    @property
    def reason(self) -> str:
        """Why not verified (the failing plants named)."""
        return self.design.reason

    @property
    def worst_margin(self) -> float:
        """Worst exact delay margin over the design set (s)."""
        return self.margins.worst if self.margins is not None else 0.0

    @property
    def delay_margin(self) -> float:
        """Same as :attr:`worst_margin`: the margin the design guarantees on its set."""
        return self.worst_margin

    @property
    def worst_plant(self) -> str:
        """Label of the plant of the set with the smallest margin."""
        return self.margins.worst_label if self.margins is not None else ""

    @property
    def nominal_margin(self) -> float:
        """Exact margin of the robust controller on the nominal plant (s)."""
        return self.margins.nominal if self.margins is not None else 0.0

    @property
    def peak_sensitivity(self) -> float:
        """Worst exact ``||S||_inf`` over the design set."""
        vers = self.design.plant_verifications or ((self.design.verification,) if self.design.verification else ())
        return max((v.peak_sensitivity for v in vers), default=math.inf)

    @property
    def validation_worst(self) -> float:
        """Worst exact margin on the validation sample (s; nan without one)."""
        return self.validation.worst

    def to_dict(self) -> dict:
        return {
            "kind": "robust design",
            "status": self.status,
            "reason": self.reason,
            "worst_margin": self.worst_margin,
            "worst_plant": self.worst_plant,
            "nominal_margin": self.nominal_margin,
            "peak_sensitivity": self.peak_sensitivity,
            "set_size": len(self.plants),
            "margins": self.margins.to_dict() if self.margins is not None else None,
            "nominal_design_margins": self.nominal_margins.to_dict() if self.nominal_margins is not None else None,
            "validation": self.validation.to_dict(),
            "design": self.design.to_dict(),
            "nominal_design": self.nominal_design.to_dict() if self.nominal_design is not None else None,
            "plants": self.plants.to_dict(),
            "wall_time": self.wall_time,
            "set_seed": self.set_seed.to_dict() if self.set_seed is not None else None,
        }


def validation_sample(plants: PlantSet, size: int = DEFAULT_VALIDATION_SAMPLE,
                      seed: int = DEFAULT_VALIDATION_SEED) -> tuple[PlantSet | None, str]:
    """A fresh seeded sample of the set's uncertainty box, or ``None`` and why there is none.

    Parameters
    ----------
    plants : PlantSet
        The design set; an uncertain acrobot (with ``ranges`` and a nominal
        member carrying its parameters) can be sampled, a list of plants cannot.
    size : int
        Plants to draw (``0``: no validation).
    seed : int
        Seed of the draw; must differ from the seed of the set's own sample.

    Returns
    -------
    (PlantSet or None, str)
        The sample (members of kind ``"sample"`` only) and a note.

    Raises
    ------
    InvalidSystemError
        For a bad size or seed, or a seed equal to the set's (the validation
        plants would be design plants).
    """
    if isinstance(size, bool) or not isinstance(size, int) or size < 0:
        raise InvalidSystemError(f"validation sample must be a whole number >= 0, got {size!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidSystemError(f"validation seed must be a whole number >= 0, got {seed!r}")
    nominal = plants.nominal
    if not plants.ranges or nominal.params is None or nominal.lr is None:
        return None, "a list of plants has no distribution to draw from: no validation sample"
    if size == 0:
        return None, "validation sample of size 0 requested"
    if plants.sample and plants.seed == seed:
        raise InvalidSystemError(f"validation seed {seed} is the seed of the set's own sample: "
                                 "the validation plants would be design plants")
    drawn = uncertain_acrobot({k: list(v) for k, v in plants.ranges.items()}, lr=nominal.lr,
                              params=nominal.params, sample=size, seed=seed, vertices=False)
    sample = PlantSet(members=drawn.of_kind("sample"), ranges=drawn.ranges, sample=size, seed=seed)
    ranged = ", ".join(f"{k} in [{lo:.4g}, {hi:.4g}]" for k, (lo, hi) in plants.ranges.items())
    return sample, f"{size} plants drawn uniformly from {ranged} (seed {seed})"


def _as_plant_set(plants) -> PlantSet:
    if getattr(plants, "plant_set", None) is not None:
        return plants.plant_set
    if isinstance(plants, PlantSet):
        return plants
    several, raw, _ = plants_of(plants)
    if not several:
        raise InvalidSystemError("robust_design needs a plant set: a sequence of plants, a PlantSet "
                                 "or a problem with a plant set")
    if not raw:
        raise InvalidSystemError("the plant set is empty: a robust design needs at least one plant")
    return plant_set(raw)


def _set_seed(pset: PlantSet, extra: Sequence) -> SetSeed | None:
    """A seed stabilizing every plant of the set when no given seed does (None if one does, or if
    the search fails): candidates are the given seeds and the paper's controllers built for each
    member of the set."""
    plants = [as_rational(p, "plant") for p in pset.plants]
    given = [(n, as_rational(C, f"seed controller {n!r}")) for n, C in extra]
    if any(bool(np.all(set_stability_score(plants, C) > 0)) for _, C in given):
        return None
    candidates = given + [(f"{n} for {m.label}", C) for m in pset.members for n, C in paper_seeds(m.plant)]
    return set_stabilizing_seed(plants, candidates)


def robust_design(plants, settings: DesignSettings | None = None, *, nominal: DesignResult | None = None,
                  validation_size: int = DEFAULT_VALIDATION_SAMPLE, validation_seed: int = DEFAULT_VALIDATION_SEED,
                  extra_seeds: Sequence = (), progress: Callable[[str], None] | None = None,
                  **overrides) -> RobustDesignResult:
    """Maximize the worst-case exact delay margin of one stable controller over a plant set.

    Parameters
    ----------
    plants : sequence of systems, PlantSet or Problem
        The design set, nominal plant first (a problem file's ``[[plants]]``
        or ``[plant.uncertain]`` set through its ``plant_set``).
    settings : DesignSettings, optional
        The design's settings; the bound ``max_sensitivity`` is imposed on
        every plant, ``time_limit`` covers the nominal design too (it gets
        :data:`NOMINAL_SHARE` of it when not given).
    nominal : DesignResult, optional
        A design for the nominal plant already made (with the same settings);
        run here when not given.
    validation_size : int
        Plants of the validation sample (default 200; 0 for none).
    validation_seed : int
        Its seed (must differ from the set's own sample seed).
    extra_seeds : sequence of (name, controller)
        More seed controllers.
    progress : callable, optional
        ``progress(message)`` for one line per start.
    **overrides
        Settings overriding ``settings`` by name.

    Returns
    -------
    RobustDesignResult

    Raises
    ------
    InvalidSystemError
        For an empty set, a bad plant, a bad setting or a bad validation size or seed.
    NotStronglyStabilizableError
        When a member of the set violates parity interlacing (named).
    InfeasibleError
        When the bound is below a member's Nevanlinna-Pick floor (named).
    """
    t0 = time.perf_counter()
    if settings is None:
        settings = DesignSettings()
    elif not isinstance(settings, DesignSettings):
        raise SynthError(f"settings must be a DesignSettings, got {type(settings).__name__}")
    if overrides:
        settings = settings.replace(**overrides)
    pset = _as_plant_set(plants)
    labels = [m.label for m in pset.members]
    # every member first: a plant no stable controller stabilizes is named before any work
    for m in pset.members:
        pip = parity_interlacing(as_rational(m.plant, f"plant {m.label!r}"))
        if not pip.holds:
            raise NotStronglyStabilizableError(f"plant {m.label!r} of the set: {pip.reason}")
    sample, note = validation_sample(pset, validation_size, validation_seed)
    say = progress or (lambda msg: None)
    extra = list(extra_seeds)
    used = 0.0  # CPU seconds of this call's nominal design (independent of the load)
    if len(pset) > 1 and nominal is None:
        say("nominal design (first plant of the set)")
        nominal = MultiStartSolver(pset.plants[0], settings.replace(time_limit=NOMINAL_SHARE * settings.time_limit),
                                   extra_seeds=extra, progress=progress).solve()
        used = float(nominal.stats.get("cpu_time", 0.0))
    if nominal is not None and nominal.controller is not None:
        extra.append(("nominal design", nominal.controller))
    t_seed = time.process_time()
    set_seed = _set_seed(pset, extra) if len(pset) > 1 else None
    used += time.process_time() - t_seed  # the seed search runs in this process
    if set_seed is not None:
        say(f"seed stabilizing the whole set: from {set_seed.name} ({set_seed.evaluations} root evaluations)")
        extra.append((f"set-stabilizing seed (from {set_seed.name})", set_seed.controller))
    left = max(settings.time_limit - used, 1e-3)
    solver = MultiStartSolver(list(pset.plants), settings.replace(time_limit=left), extra_seeds=extra,
                              progress=progress, labels=labels)
    say(f"set design over {len(pset)} plants")
    res = solver.solve()
    margins = set_delay_margins(pset, res.controller) if res.controller is not None else None
    nom_margins = (set_delay_margins(pset, nominal.controller)
                   if nominal is not None and nominal.controller is not None else None)
    if sample is None:
        val = Validation(available=False, note=note)
    else:
        val = Validation(available=True, note=note, size=len(sample), seed=validation_seed,
                         robust=set_delay_margins(sample, res.controller) if res.controller is not None else None,
                         nominal=(set_delay_margins(sample, nominal.controller)
                                  if nominal is not None and nominal.controller is not None else None))
    return RobustDesignResult(design=res, nominal_design=nominal, plants=pset, margins=margins,
                              nominal_margins=nom_margins, validation=val, wall_time=time.perf_counter() - t0,
                              set_seed=set_seed)
