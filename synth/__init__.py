"""synth: stable controllers for unstable plants through a delayed loop.

Modules
-------
plants    the linearized acrobot, the paper's plant family, parity interlacing
analysis  exact delay margin, stability intervals over delay, peak sensitivity, plots
problems  problem files (TOML) and their validation
"""

__version__ = "0.1.0"

from .errors import (  # noqa: F401
    InfeasibleError,
    InvalidSystemError,
    NotStronglyStabilizableError,
    ProblemFileError,
    SolverError,
    SynthError,
)
