"""The hand-over between the two quick reproductions (tests/_shared_runs.py): the test that finishes
second compares, a test waits only for a run that has started, and a failed run is reported, not waited for."""

from __future__ import annotations

import threading
import time

import _shared_runs
import pytest
from _shared_runs import other_run, publish, shared_run


def test_a_run_not_started_is_not_waited_for(tmp_path):
    assert other_run(tmp_path, "b", timeout=60) is None


def test_a_started_run_is_waited_for_and_read(tmp_path, monkeypatch):
    monkeypatch.setattr(_shared_runs, "POLL", 0.01)
    (tmp_path / "b.started").touch()
    later = threading.Timer(0.2, publish, (tmp_path, "b", {"claims": "| x |"}))
    later.start()
    t0 = time.monotonic()
    assert other_run(tmp_path, "b", timeout=30) == {"claims": "| x |"}
    assert time.monotonic() - t0 >= 0.15  # it waited for the publication


def test_a_failed_run_fails_the_comparison_at_once(tmp_path, monkeypatch):
    monkeypatch.setattr(_shared_runs, "POLL", 0.01)
    with pytest.raises(RuntimeError), shared_run(tmp_path, "b"):
        raise RuntimeError("solver crashed")
    with pytest.raises(AssertionError, match="failed"):
        other_run(tmp_path, "b", timeout=30)


def test_a_run_that_never_finishes_times_out(tmp_path, monkeypatch):
    monkeypatch.setattr(_shared_runs, "POLL", 0.01)
    (tmp_path / "b.started").touch()
    with pytest.raises(AssertionError, match="did not finish"):
        other_run(tmp_path, "b", timeout=0.05)
