"""Values computed once per test run, also across the pytest-xdist workers.

Under ``pytest -n 2 --dist worksteal`` the tests of one module go to either worker, so a value
memoized per process (a module fixture, :mod:`limits_memo`) is often computed in both.  With a
directory set (``tests/conftest.py`` sets one under the run's shared base temporary directory when
it runs in an xdist worker; ``SYNTH_TEST_SHARED_MEMO=<dir>`` sets one by hand) :func:`shared`
computes each key once: the first worker holds the key's lock (``fcntl.flock``) while it computes
and stores the pickled value; the other waits on the lock and loads it.  The value is the one
the computation returns (pickle round-trips floats and arrays bit for bit); without a directory
(one process, or no ``fcntl``) it is a per-process memo.  A key's computation must not ask
:func:`shared` for another key (a worker holds one lock at a time, so they never wait on each
other), and a computation that raises stores nothing.
"""

from __future__ import annotations

import hashlib
import os
import pickle
from pathlib import Path
from typing import Any, Callable

try:
    import fcntl
except ImportError:  # not POSIX: a per-process memo
    fcntl = None

_LOCAL: dict[str, Any] = {}
_DIR: Path | None = None


def set_directory(path: str | os.PathLike | None) -> None:
    """Share values through ``path`` (created if missing); ``None``: per process only.

    Parameters
    ----------
    path : path-like or None
        A directory every worker of the run sees.
    """
    global _DIR
    if path is None or fcntl is None:
        _DIR = None
        return
    _DIR = Path(path)
    _DIR.mkdir(parents=True, exist_ok=True)


if os.environ.get("SYNTH_TEST_SHARED_MEMO"):
    set_directory(os.environ["SYNTH_TEST_SHARED_MEMO"])


def shared(key: str, compute: Callable[[], Any]) -> Any:
    """``compute()``, computed once per key in this process and, with a directory, in the run.

    Parameters
    ----------
    key : str
        Names the value exactly (e.g. the ``repr`` of the plant's coefficients and the bounds).
    compute : callable
        Computes the value (deterministic in ``key``).

    Returns
    -------
    object
        The value (the same object on every call in one process).
    """
    if key in _LOCAL:
        return _LOCAL[key]
    if _DIR is None:
        value = compute()
    else:
        name = hashlib.sha256(key.encode()).hexdigest()[:40]
        data = _DIR / f"{name}.pickle"
        with open(_DIR / f"{name}.lock", "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                if data.exists():
                    value = pickle.loads(data.read_bytes())
                else:
                    value = compute()
                    tmp = _DIR / f"{name}.{os.getpid()}.tmp"
                    tmp.write_bytes(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))
                    os.replace(tmp, data)
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)
    _LOCAL[key] = value
    return value
