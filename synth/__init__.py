"""synth: stable controllers for unstable plants through a delayed loop.

Modules
-------
core      shared numerics (realizations, balancing, H-infinity norm, scaling), statuses, JSON
plants    the linearized acrobot, the paper's plant family, parity interlacing
analysis  exact delay margin, stability intervals over delay, peak sensitivity
plots     Nyquist and Bode figures
hinf      the one-block H-infinity problem with delay: exact gamma_h and h_max
reduce    finite-order controllers from the exact delay-maximizing controller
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
