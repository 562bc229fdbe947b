"""The hand-over between the two quick reproductions (tests/_shared_runs.py): the test that finishes
second compares, the first never waits, and a failed run is reported."""

from __future__ import annotations

import pytest
from _shared_runs import other_run, publish, shared_run


def test_a_run_not_finished_is_not_waited_for(tmp_path):
    assert other_run(tmp_path, "b") is None
    with shared_run(tmp_path, "b"):
        assert other_run(tmp_path, "b") is None  # started, still running: the first test goes on


def test_the_second_to_finish_reads_the_first(tmp_path):
    with shared_run(tmp_path, "a"):
        publish(tmp_path, "a", {"claims": "| x |"})
        assert other_run(tmp_path, "b") is None
    with shared_run(tmp_path, "b"):
        publish(tmp_path, "b", {"claims": "| y |"})
        assert other_run(tmp_path, "a") == {"claims": "| x |"}


def test_a_failed_run_fails_the_comparison(tmp_path):
    with pytest.raises(RuntimeError), shared_run(tmp_path, "b"):
        raise RuntimeError("solver crashed")
    with pytest.raises(AssertionError, match="failed"):
        other_run(tmp_path, "b")
