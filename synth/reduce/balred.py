"""Balanced truncation of stable SISO controllers (Slycot ``ab09ad`` or the core's square-root method)."""

from __future__ import annotations

import warnings

import control
import numpy as np

from ..core.balance import balanced_truncation as _square_root_truncation

__all__ = ["balanced_truncation", "minimal_realization"]


def balanced_truncation(sys: control.StateSpace, order: int | None, *, rtol: float = 1e-12,
                        prefer_slycot: bool = True) -> control.StateSpace:
    """Balanced truncation of a stable SISO model to ``order`` states (``None``: minimal).

    Parameters
    ----------
    sys : control.StateSpace
        Stable SISO model.
    order : int or None
        States to keep; ``None`` keeps every state with a Hankel singular
        value above ``rtol`` times the largest.
    rtol : float
        Relative Hankel-singular-value threshold for ``order=None``.
    prefer_slycot : bool
        Try python-control's ``balred`` (Slycot ``ab09ad``) first; it is kept
        when it returns a finite stable model of the requested order, else the
        square-root method of :func:`synth.core.balance.balanced_truncation`
        (robust to semidefinite Gramians) is used.

    Returns
    -------
    control.StateSpace
    """
    A, B, C, D = (np.asarray(x, float) for x in (sys.A, sys.B, sys.C, sys.D))
    if A.shape[0] == 0:
        return sys
    if prefer_slycot and order is not None and order < A.shape[0]:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                red = control.balred(sys, order, method="truncate")
        except (control.ControlSlycot, RuntimeError, ValueError, np.linalg.LinAlgError):
            red = None  # Slycot missing (ControlSlycot) or failing (SlycotError is a RuntimeError): fall back
        if red is not None:
            ev = np.linalg.eigvals(np.asarray(red.A))
            if red.nstates == order and np.all(np.isfinite(np.asarray(red.A))) and np.max(ev.real) < 0:
                return red
    Ar, Br, Cr, _ = _square_root_truncation(A, B, C, order=order, rtol=rtol)
    return control.ss(Ar, Br, Cr, D)


def minimal_realization(sys: control.StateSpace, tol: float = 1e-10) -> control.StateSpace:
    """Minimal realization: balanced truncation of the states with Hankel singular value ~ 0.

    Parameters
    ----------
    sys : control.StateSpace
        SISO model; for an unstable one python-control's ``minreal`` is used.
    tol : float
        Relative threshold on the Hankel singular values (or ``minreal``'s tolerance).

    Returns
    -------
    control.StateSpace
    """
    poles = np.linalg.eigvals(np.asarray(sys.A))
    if np.max(poles.real) < 0:
        return balanced_truncation(sys, None, rtol=tol)
    return control.minreal(sys, tol=tol, verbose=False)
