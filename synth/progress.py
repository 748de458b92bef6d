"""Progress lines on stderr, shared by the report and the command line.

A leaf module (standard library only) so that any layer can report progress
without importing the CLI or the report.  A progress callback is a callable
``progress(message: str) -> None``; synth's long computations take one and
call it once per step.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

__all__ = ["Progress", "stderr_progress", "silent"]

Progress = Callable[[str], None]


def silent(message: str) -> None:
    """A progress callback that prints nothing.

    Parameters
    ----------
    message : str
        Ignored.
    """


def stderr_progress(prefix: str) -> Progress:
    """A progress callback printing ``[prefix] message`` lines on stderr.

    Parameters
    ----------
    prefix : str
        Tag put in brackets before every line, e.g. ``"reproduce"``.

    Returns
    -------
    callable
        ``progress(message)``, writing one flushed line per call.
    """

    def progress(message: str) -> None:
        """Write ``[prefix] message`` as one flushed line on stderr.

        Parameters
        ----------
        message : str
            The progress line, without the prefix and the newline.
        """
        sys.stderr.write(f"[{prefix}] {message}\n")
        sys.stderr.flush()

    return progress
