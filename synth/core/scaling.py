"""Frequency scales of systems, used by solvers to normalize time and frequency.

Solvers that work on a grid or need a starting point scale by a frequency of
the system itself, so that their answers do not change when time is rescaled.
"""

from __future__ import annotations

import numpy as np

__all__ = ["characteristic_frequency", "root_magnitude_frequency"]


def root_magnitude_frequency(roots, *, floor: float = 1e-9) -> float:
    """Geometric mean of the magnitudes of the nonzero ``roots`` (rad/s); ``1.0`` when there are none.

    Parameters
    ----------
    roots : array_like of complex
        Poles and zeros of a system.
    floor : float
        Magnitudes at or below it count as zero (roots at the origin carry no scale).

    Returns
    -------
    float
    """
    mags = np.abs(np.asarray(roots, dtype=complex).ravel())
    mags = mags[mags > floor]
    if mags.size == 0:
        return 1.0
    return float(np.exp(np.mean(np.log(mags))))


def characteristic_frequency(system) -> float:
    """Geometric mean of the magnitudes of a system's nonzero poles and zeros (rad/s).

    Parameters
    ----------
    system : object with ``poles()`` and ``zeros()``
        A validated system: :class:`synth.lti.Rational` or a python-control
        LTI model (validate other inputs first, e.g. with :func:`synth.lti.as_rational`).

    Returns
    -------
    float
        ``1.0`` for a system without nonzero poles or zeros.
    """
    return root_magnitude_frequency(np.concatenate([np.ravel(system.poles()), np.ravel(system.zeros())]))
