"""The tests' per-run memo (tests/shared_memo.py): one computation per key, a failure stores nothing."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import shared_memo


@pytest.fixture
def memo_dir(tmp_path, monkeypatch):
    """A fresh directory and an empty per-process memo, the previous state restored afterwards."""
    monkeypatch.setattr(shared_memo, "_LOCAL", {})
    monkeypatch.setattr(shared_memo, "_DIR", None)
    if shared_memo.fcntl is None:
        pytest.skip("no fcntl: the memo is per process only")
    shared_memo.set_directory(tmp_path / "memo")
    return tmp_path / "memo"


def test_a_key_is_computed_once_and_another_process_loads_it(memo_dir):
    calls = []

    def compute():
        calls.append(1)
        return {"x": np.array([0.1, 1 / 3]), "y": 2.0 ** -1074}

    a = shared_memo.shared("k", compute)
    assert shared_memo.shared("k", compute) is a  # the same object in this process
    shared_memo._LOCAL.clear()  # as another worker: nothing in its memory, the pickle on disk
    b = shared_memo.shared("k", compute)
    assert len(calls) == 1
    assert b is not a and pickle.dumps(b) == pickle.dumps(a) and np.array_equal(b["x"], a["x"])
    assert len(list(memo_dir.glob("*.pickle"))) == 1


def test_a_failing_computation_stores_nothing(memo_dir):
    def fail():
        raise ValueError("no value")

    with pytest.raises(ValueError, match="no value"):
        shared_memo.shared("bad", fail)
    assert not list(memo_dir.glob("*.pickle")) and "bad" not in shared_memo._LOCAL
    assert shared_memo.shared("bad", lambda: 3) == 3  # computed when asked again


def test_without_a_directory_it_is_a_per_process_memo(monkeypatch):
    monkeypatch.setattr(shared_memo, "_LOCAL", {})
    monkeypatch.setattr(shared_memo, "_DIR", None)
    calls = []
    assert shared_memo.shared("k", lambda: calls.append(1) or 5) == 5
    assert shared_memo.shared("k", lambda: calls.append(1) or 6) == 5
    assert calls == [1]
