"""Shared problem factories: the seeded cases of the optimiser issue, by name.

:data:`CASES` are the paper's configurations on the paper's grid (N = 60); the fast tier solves them on
:data:`FAST_N` waypoints (:func:`case`), which shows every property that does not depend on the grid.
"""

from __future__ import annotations

from ernie_rws.config import ProblemConfig

SPEED = 0.18  # normalized speed of Fig. 6 and of the seeded cases
PAPER_N = 60  # the paper's grid: the slow tier's
FAST_N = 20  # the fast tier's grid: every seeded case converges on it (measured, 85-261 iterations)

CASES: dict[str, ProblemConfig] = {
    "base": ProblemConfig(robot="base", speed=SPEED),
    "point_mass": ProblemConfig(robot="point-mass", added_mass=10.0, speed=SPEED),
    "wheel_regen0": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=0.0, speed=SPEED),
    "wheel_regen50": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=0.5, speed=SPEED),
    "wheel": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=SPEED),
    "point_mass_optimal": ProblemConfig(robot="point-mass", added_mass=10.0, speed=None),
    "wheel_optimal": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=None),
    "point_mass_straight_knee": ProblemConfig(robot="point-mass", added_mass=10.0, speed=None, knee_flex=0.0),
    # at v* 0.18, not speed-free: speed-free on N = 20 it has a near-passive shuffle at the step-length bound
    # (d_s 0.100 m, v* 0.075, c_et 0.0003, a stop torque of at most 0.087 N m), which on this machine IPOPT
    # reached from the built-in seed; at v* 0.18 it walks (d_s 0.237 m) with the stop loaded to 2.8 N m
    "point_mass_straight_knee_no_clearance": ProblemConfig(robot="point-mass", added_mass=10.0, speed=SPEED, knee_flex=0.0,
                                                           clearance=False),
}


def case(name: str, N: int = FAST_N) -> ProblemConfig:
    """CASES[name] on N waypoints (the fast tier's grid by default)."""
    return CASES[name].replace(N=N)
