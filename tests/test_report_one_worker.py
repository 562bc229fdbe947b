"""The second quick reproduction, with 1 worker: it must agree with the 2-worker run of
``test_report.py``, cell for cell. A file of its own, so that on xdist the two runs go to the two workers
and run at the same time (``tests/_shared_runs.py``)."""

from __future__ import annotations

import time

import pytest
from _shared_runs import run_folder, shared_run
from test_report import ONE_WORKER, QUICK_TIMEOUT, TWO_WORKERS, agree_with_the_other_run, quick_sections


@pytest.mark.slow
@pytest.mark.timeout(QUICK_TIMEOUT)
def test_a_second_quick_reproduction_with_one_worker_agrees_cell_for_cell(tmp_path, tmp_path_factory):
    """``reproduce(workers=1, quick=True)`` gives the claims table and the orderings of the 2-worker run."""
    from ernie_rws.studies.reproduce import reproduce

    folder = run_folder(tmp_path_factory, "quick-reproductions")
    with shared_run(folder, ONE_WORKER):
        t0 = time.perf_counter()
        report = reproduce(tmp_path / "one", workers=1, quick=True, progress=False).read_text()
        print(f"quick reproduction: {time.perf_counter() - t0:.0f} s with 1 worker")
        agree_with_the_other_run(folder, ONE_WORKER, TWO_WORKERS, quick_sections(report))
