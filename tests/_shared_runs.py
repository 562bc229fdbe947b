"""Two slow tests that must compare what they computed: each hands its result to the other through a folder.

The two quick reproductions (2 workers and 1 worker) are separate tests in separate files, so that on
pytest-xdist (``--dist loadfile``) they run at the same time on the two workers instead of one after
the other on one. Each test writes ``<name>.started`` when it begins and ``<name>.json`` (or
``<name>.failed``) when it ends. Each publishes its result before it looks for the other's, so the test
that finishes second always finds the first's and compares; the first never waits (a waiting test would
hold its xdist worker idle while the other runs: measured, the 2-worker run waited so for the 1-worker one).

The folder is this run's: beside the xdist workers' own temporary folders, or pytest's base temporary
folder outside xdist.
"""

from __future__ import annotations

import json
import os
from contextlib import contextmanager
from pathlib import Path


def run_folder(tmp_path_factory, name: str) -> Path:
    base = tmp_path_factory.getbasetemp()
    folder = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / name
    folder.mkdir(exist_ok=True)
    return folder


@contextmanager
def shared_run(folder: Path, name: str):
    """Mark run ``name`` started; on an exception mark it failed (the other test then fails, not waits)."""
    (folder / f"{name}.started").touch()
    try:
        yield
    except BaseException:
        (folder / f"{name}.failed").touch()
        raise


def publish(folder: Path, name: str, sections: dict[str, str]) -> None:
    tmp = folder / f"{name}.json.tmp"
    tmp.write_text(json.dumps(sections))
    tmp.replace(folder / f"{name}.json")  # atomic: the other test never reads half a file


def other_run(folder: Path, name: str) -> dict[str, str] | None:
    """The other run's sections if it has finished, else None (it will compare when it finishes); an
    AssertionError if it failed (there is nothing to compare with)."""
    done, failed = folder / f"{name}.json", folder / f"{name}.failed"
    if done.exists():
        return json.loads(done.read_text())
    if failed.exists():
        raise AssertionError(f"the other run ({name}) failed, so the two runs cannot be compared")
    return None
