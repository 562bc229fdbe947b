"""Two slow tests that must compare what they computed: each hands its result to the other through a folder.

The two quick reproductions (2 workers and 1 worker) are separate tests in separate files, so that on
pytest-xdist (``--dist loadfile``) they run at the same time on the two workers instead of one after
the other on one. Each test writes ``<name>.started`` when it begins and ``<name>.json`` (or
``<name>.failed``) when it ends. The test that finishes second compares: a test that finishes first
waits for the other only if the other has started (it runs on another worker, now); if the other has
not started, it runs later in this process and compares then.

The folder is this run's: beside the xdist workers' own temporary folders, or pytest's base temporary
folder outside xdist.
"""

from __future__ import annotations

import json
import os
import time
from contextlib import contextmanager
from pathlib import Path

POLL = 5.0  # [s]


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


def other_run(folder: Path, name: str, timeout: float) -> dict[str, str] | None:
    """The other run's sections: at once if it has finished, after waiting if it is running now (up to
    ``timeout`` seconds), None if it has not started (it will compare when it ends)."""
    done, failed, started = (folder / f"{name}{ext}" for ext in (".json", ".failed", ".started"))
    if not started.exists():
        return None
    end = time.monotonic() + timeout
    while not done.exists():
        if failed.exists():
            raise AssertionError(f"the other run ({name}) failed, so the two runs cannot be compared")
        if time.monotonic() > end:
            raise AssertionError(f"the other run ({name}) did not finish within {timeout:.0f} s")
        time.sleep(POLL)
    return json.loads(done.read_text())
