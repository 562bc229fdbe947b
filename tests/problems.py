"""Shared problem factories: the seeded cases of the optimiser issue, by name."""

from __future__ import annotations

from ernie_rws.config import ProblemConfig

SPEED = 0.18  # normalized speed of Fig. 6 and of the seeded cases

CASES: dict[str, ProblemConfig] = {
    "base": ProblemConfig(robot="base", speed=SPEED),
    "point_mass": ProblemConfig(robot="point-mass", added_mass=10.0, speed=SPEED),
    "wheel_regen0": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=0.0, speed=SPEED),
    "wheel_regen50": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=0.5, speed=SPEED),
    "wheel": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=SPEED),
    "point_mass_optimal": ProblemConfig(robot="point-mass", added_mass=10.0, speed=None),
    "wheel_optimal": ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=None),
    "point_mass_straight_knee": ProblemConfig(robot="point-mass", added_mass=10.0, speed=None, knee_flex=0.0),
    "point_mass_straight_knee_no_clearance": ProblemConfig(robot="point-mass", added_mass=10.0, speed=None, knee_flex=0.0, clearance=False),
}
