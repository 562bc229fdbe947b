"""Session fixtures: each seeded optimisation runs once and is shared by every test that needs it.

The fixtures solve on the fast tier's grid (:data:`problems.FAST_N`); a slow test that needs the paper's
grid asks for ``solved(name, PAPER_N)``.
"""

from __future__ import annotations

import pytest

from problems import FAST_N, case

_SOLVED: dict[tuple[str, int], object] = {}


def solved(name: str, N: int = FAST_N):
    """The result of CASES[name] on N waypoints from the built-in seed, solved once per test session."""
    if (name, N) not in _SOLVED:
        from ernie_rws.solve import solve_gait

        _SOLVED[name, N] = solve_gait(case(name, N))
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
