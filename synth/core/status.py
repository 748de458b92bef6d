"""The status vocabulary of synth's results: one ``Enum`` per kind of result.

Every result object carries a ``status`` from exactly one of these enums.  The
members are ``str`` subclasses, so ``result.status == "verified"`` keeps working
and JSON output carries the plain value.

========================  =====================================================
enum                      used by
========================  =====================================================
:class:`DesignStatus`     design results, Pareto points, designed controllers
:class:`SolveStatus`      h_max / gamma_h / floors / weights / reductions
:class:`RunStatus`        one batch run (a row of the store)
:class:`SweepStatus`      a whole batch or sweep
========================  =====================================================
"""

from __future__ import annotations

from enum import Enum

__all__ = ["DesignStatus", "SolveStatus", "RunStatus", "SweepStatus"]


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
    INFEASIBLE
        No solution exists (for example ``|R(z)| >= level``: ``h_max = 0``).
    UPPER_BOUND
        A bound, not the exact value (the convex method).
    AT_GAIN_FLOOR
        An optimum on the boundary of the admissible set (a supremum).
    DISCARDED
        The optimizer's answer failed its independent check and was replaced by the fallback.
    ERROR
        The computation failed (``reason`` says why).
    """

    OK = "ok"
    CAPPED = "capped"
    INFEASIBLE = "infeasible"
    UPPER_BOUND = "upper_bound"
    AT_GAIN_FLOOR = "at_gain_floor"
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
