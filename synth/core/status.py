"""The status vocabulary of synth's results: one ``Enum`` per kind of result.

Every result object carries a ``status`` from exactly one of these enums.  The
members are ``str`` subclasses, so ``result.status == "verified"`` keeps working
and JSON output carries the plain value.

==========================  =====================================================
enum                        used by
==========================  =====================================================
:class:`DesignStatus`       design results, Pareto points, designed controllers
:class:`SolveStatus`        h_max / gamma_h / floors / weights / reductions
:class:`RunStatus`          one batch run (a row of the store)
:class:`SweepStatus`        a whole batch or sweep
:class:`SimulationStatus`   a nonlinear simulation (:mod:`synth.simulate`)
==========================  =====================================================
"""

from __future__ import annotations

from enum import Enum

__all__ = ["DesignStatus", "SolveStatus", "RunStatus", "SweepStatus", "SimulationStatus"]


class _StrEnum(str, Enum):
    """A string enum whose ``str()`` and ``format()`` are its value."""

    def __str__(self) -> str:  # pragma: no cover - trivial
        return str(self.value)

    __format__ = str.__format__


class DesignStatus(_StrEnum):
    """Outcome of a design (or of one Pareto point).

    VERIFIED
        Every exact check passed: stable controller, stable loop at zero delay,
        exact delay margin, every goal met.
    UNVERIFIED
        A stabilizing candidate exists but an exact check failed (``reason`` says which).
    FAILED
        No start produced a stabilizing controller.
    INFEASIBLE
        A Pareto point whose bound is at or below the Nevanlinna-Pick floor:
        no stabilizing controller meets it (no design was run).
    """

    VERIFIED = "verified"
    UNVERIFIED = "unverified"
    FAILED = "failed"
    INFEASIBLE = "infeasible"


class SolveStatus(_StrEnum):
    """Outcome of a numerical solve (h_max, gamma_h, a floor, a weight, a reduction).

    OK
        Solved to the stated tolerance.
    CAPPED
        The answer is at least the cap the solver was given (no root below it).
    UNBOUNDED
        The answer is infinite (for example ``||R||_inf < level``: every delay works).
    INFEASIBLE
        No solution exists (for example ``|R(z)| >= level``: ``h_max = 0``).
    UPPER_BOUND
        A bound, not the exact value (the convex method).
    AT_GAIN_FLOOR
        An optimum on the boundary of the admissible set (a supremum).
    UNAVAILABLE
        The method cannot produce this result (for example no Padé controller of so few states).
    DISCARDED
        The optimizer's answer failed its independent check and was replaced by the fallback.
    ERROR
        The computation failed (``reason`` says why).
    """

    OK = "ok"
    CAPPED = "capped"
    UNBOUNDED = "unbounded"
    INFEASIBLE = "infeasible"
    UPPER_BOUND = "upper_bound"
    AT_GAIN_FLOOR = "at_gain_floor"
    UNAVAILABLE = "unavailable"
    DISCARDED = "unverified optimum discarded"
    ERROR = "error"


class RunStatus(_StrEnum):
    """Outcome of one batch run, as stored.

    OK
        The task returned its figures.
    ERROR
        The task itself raised on its inputs (a result: resuming does not rerun it).
    """

    OK = "ok"
    ERROR = "error"


class SweepStatus(_StrEnum):
    """Outcome of a whole batch or sweep.

    COMPLETE
        Every run is stored.
    INCOMPLETE
        Some runs are missing (stopped, or lost to an infrastructure failure): resume them.
    """

    COMPLETE = "complete"
    INCOMPLETE = "incomplete"


class SimulationStatus(_StrEnum):
    """Verdict of a nonlinear simulation.

    BALANCED
        No angle left the allowed range and the angles settled within the
        tolerance over the final window.
    FELL
        An angle left the allowed range, or the angles had not settled by the end.
    """

    BALANCED = "balanced"
    FELL = "fell"
