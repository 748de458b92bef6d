"""``design()``: the public entry point, over one plant or a plant set.

One plant goes to :class:`~synth.design.solver.MultiStartSolver`; a plant set to
:func:`~synth.design.robust.robust_design` (which itself runs the solver), so this
module sits above both and neither imports the other's caller.
"""

from __future__ import annotations

from typing import Callable, Sequence

from .loose_first import loose_first_design, uses_loose_first
from .objective import minimize_norm
from .robust import DEFAULT_VALIDATION_SAMPLE, DEFAULT_VALIDATION_SEED, robust_design
from ..errors import InvalidSystemError, SynthError
from .settings import DesignSettings
from .solver import MultiStartSolver, plants_of

__all__ = ["design"]


def design(plant, settings: DesignSettings | None = None, *, extra_seeds: Sequence = (),
           progress: Callable[[str], None] | None = None, validation_size: int | None = None,
           validation_seed: int | None = None, **overrides):
    """Maximize the delay margin of a stable controller, optionally under ``||S||_inf <= M``.

    Given a plant set instead of a plant (a list of systems, a
    :class:`synth.plantset.PlantSet`, or a problem with a ``plant_set``), the
    design is robust: it maximizes the worst-case exact margin over the set
    with the bound on every plant (:func:`synth.design.robust.robust_design`)
    and returns a :class:`~synth.design.robust.RobustDesignResult`.

    Parameters
    ----------
    plant : SystemLike or plant set
        The plant ``P`` (unity negative feedback, loop ``P C e^{-hs}``), or a
        plant set (nominal plant first).  A ``(num, den)`` pair is one plant;
        a list counts as a set when its entries are systems.
    settings : DesignSettings, optional
        Every knob of the design (default: :class:`DesignSettings` defaults).
    extra_seeds : sequence of (name, controller)
        More seed controllers (stable; mapped into the parameterization).
    progress : callable, optional
        ``progress(message)`` for one line per start.
    validation_size, validation_seed : int, optional
        Plant sets only: the validation sample's size (default 200) and seed
        (see :func:`synth.design.robust.robust_design`).
    **overrides
        Settings overriding ``settings`` by name (``order=4``,
        ``max_sensitivity=13``, ``time_limit=20``...): any field of
        :class:`DesignSettings`; an unknown name raises.

    Returns
    -------
    DesignResult or RobustDesignResult

    Raises
    ------
    NotStronglyStabilizableError
        When no stable controller can stabilize the plant (parity interlacing),
        or a member of the set.
    InfeasibleError
        When ``max_sensitivity`` is below the Nevanlinna-Pick bound (no
        stabilizing controller at all meets it).
    InvalidSystemError
        For a bad plant, an empty plant set or a bad setting (the message names it).
    """
    if settings is None:
        settings = DesignSettings()
    elif not isinstance(settings, DesignSettings):
        raise SynthError(f"settings must be a DesignSettings, got {type(settings).__name__} "
                         "(pass order, structure, ... by keyword)")
    if overrides:
        settings = settings.replace(**overrides)
    if plants_of(plant)[0]:
        return robust_design(plant, settings, extra_seeds=extra_seeds, progress=progress,
                             validation_size=DEFAULT_VALIDATION_SAMPLE if validation_size is None else validation_size,
                             validation_seed=DEFAULT_VALIDATION_SEED if validation_seed is None else validation_seed)
    if validation_size is not None or validation_seed is not None:
        raise InvalidSystemError("validation_size and validation_seed apply to plant sets only")
    if settings.objective != "delay_margin":
        return minimize_norm(plant, settings, extra_seeds=extra_seeds, progress=progress)
    if getattr(plant, "plant", None) is not None and hasattr(plant, "family"):
        plant = plant.plant  # a problem without a plant set
    if uses_loose_first(settings):
        return loose_first_design(plant, settings, extra_seeds=extra_seeds, progress=progress)
    return MultiStartSolver(plant, settings, extra_seeds=extra_seeds, progress=progress).solve()
