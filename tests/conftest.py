"""Session fixtures: each seeded optimisation runs once and is shared by every test that needs it.

The fixtures solve on the fast tier's grid (:data:`problems.FAST_N`); a slow test that needs the paper's
grid asks for ``solved(name, PAPER_N)``.

The tiers run on pytest-xdist's workers (``make test``: ``-n 2``). There a seeded case is solved by the
first worker that needs it, under a file lock, and written as a gait file into the folder beside the
workers' own temporary folders (pytest's base temporary folder of this run, which pytest rotates); the
others read it (the gait file holds everything a GaitResult holds).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from filelock import FileLock

from problems import FAST_N, case

_SOLVED: dict[tuple[str, int], object] = {}
_SHARED: list[Path] = []  # the folder this run's xdist workers share (empty outside xdist)


@pytest.fixture(scope="session", autouse=True)
def _shared_fixture_folder(tmp_path_factory):
    if os.environ.get("PYTEST_XDIST_WORKER"):
        _SHARED.append(tmp_path_factory.getbasetemp().parent / "seeded-cases")


def solved(name: str, N: int = FAST_N):
    """The result of CASES[name] on N waypoints from the built-in seed, solved once per test run."""
    if (name, N) not in _SOLVED:
        from ernie_rws.result import load_gait, save_gait
        from ernie_rws.solve import solve_gait

        if not _SHARED:
            _SOLVED[name, N] = solve_gait(case(name, N))
        else:
            _SHARED[0].mkdir(exist_ok=True)
            path = _SHARED[0] / f"{name}-N{N}.npz"
            with FileLock(str(path) + ".lock"):
                if path.exists():
                    _SOLVED[name, N] = load_gait(path)
                else:
                    _SOLVED[name, N] = solve_gait(case(name, N))
                    save_gait(_SOLVED[name, N], path)
    return _SOLVED[name, N]


@pytest.fixture(scope="session")
def wheel_gait():
    """The default 10 kg, 100 % regenerative wheel gait at v* = 0.18 (Fig. 6)."""
    return solved("wheel")


@pytest.fixture(scope="session")
def base_gait():
    return solved("base")


@pytest.fixture(scope="session")
def point_mass_gait():
    return solved("point_mass")


@pytest.fixture(scope="session")
def wheel_gait_file(tmp_path_factory, wheel_gait):
    """The wheel gait written to a gait file."""
    from ernie_rws.result import save_gait

    return save_gait(wheel_gait, tmp_path_factory.mktemp("gaits") / "wheel.npz")


# Files whose tests share no module fixture and run long (worker pools, Dask clusters, compiles): on xdist
# (``--dist loadgroup``) each of their tests may go to either worker; every other file is one group, so that
# its module fixtures solve once. Measured on a fresh clone (quiet, loadfile): test_execution.py alone was
# about 170 s of the fast tier's 333 s, on one worker.
SPREAD = frozenset({"test_execution.py", "test_store.py", "test_cluster.py", "test_solver.py"})


def pytest_collection_modifyitems(config, items):
    """Tests that state a timeout above the default start first (the longest first), so that on xdist the
    quick reproduction runs from the start on one worker while the other tests fill the other. Each test
    of a file not in :data:`SPREAD` is marked with its file as its xdist group."""
    for item in items:
        if item.path.name not in SPREAD:
            item.add_marker(pytest.mark.xdist_group(item.path.name))
    default = float(config.getini("timeout") or 0)

    def declared(item) -> float:
        mark = item.get_closest_marker("timeout")
        return float(mark.args[0]) if mark is not None and mark.args else default

    items.sort(key=declared, reverse=True)  # stable: the collection order otherwise


@pytest.fixture(scope="module")
def chromium():
    """Headless Chromium for the browser tests: skipped without it, but failed under CI=true (it must run there)."""
    from ernie_rws.playback.browser import INSTALL_HINT, find_chromium

    path = find_chromium()
    if path is None:
        message = f"no headless Chromium; {INSTALL_HINT}"
        if os.environ.get("CI") == "true":
            pytest.fail(message + " (CI=true: the browser test must run)")
        pytest.skip(message)
    return path
