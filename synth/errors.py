"""Exception types raised by synth.

Every error synth raises on bad input is a :class:`SynthError`; the CLI turns
one into a single line on stderr and exit status 2.  The subclasses also
derive from :class:`ValueError` so that generic callers can catch them.
"""

from __future__ import annotations

__all__ = [
    "SynthError",
    "InvalidSystemError",
    "NotStronglyStabilizableError",
    "ProblemFileError",
    "InfeasibleError",
    "SolverError",
]


class SynthError(ValueError):
    """Base class of every error synth raises on purpose."""


class InvalidSystemError(SynthError):
    """A plant, controller or loop that synth cannot accept.

    Examples: an improper transfer function, NaN or infinite coefficients, a
    loop with ``|L(inf)| >= 1``, a zero on a pole, a sensor off the link.
    """


class NotStronglyStabilizableError(SynthError):
    """The plant violates the parity interlacing property: no stable controller stabilizes it."""


class ProblemFileError(SynthError):
    """A problem or suite file that is missing, malformed or fails validation."""


class InfeasibleError(SynthError):
    """A requested bound or level that no controller can meet (the reason says why)."""


class SolverError(SynthError):
    """A numerical solver failed in a way synth could not recover from."""
