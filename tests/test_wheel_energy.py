"""Where a gait's energy goes (issue 20, item 5): the breakdown by motor, term and phase adds up to
the gait's energy under each rate rule, and the wheel's peak rate respects its bound."""

from __future__ import annotations

import numpy as np
import pytest

from ernie_rws.config import RATE_RULES
from ernie_rws.solve import build_solver
from ernie_rws.studies.wheel_energy import TERMS, energy_breakdown, touchdown_interval, wheel_rate_peak, wheel_rule_gap


def test_the_breakdown_adds_up_to_each_rules_energy_and_isolates_the_velocity_jump(wheel_gait):
    robot = build_solver(wheel_gait.config).robot
    b = energy_breakdown(wheel_gait, robot)
    for rule in RATE_RULES:
        total = sum(e for motor in b[rule].values() for term in motor.values() for e in term.values())
        assert total == pytest.approx(wheel_gait.energy_by_rule[rule], rel=1e-10)
        assert set(b[rule]) == set(robot.actuator_names) and all(set(m) == set(TERMS) for m in b[rule].values())
        assert all(m["negative"][p] <= 0.0 <= m["positive"][p] for m in b[rule].values() for p in m["negative"])
    i = touchdown_interval(wheel_gait)
    jumps = np.linalg.norm(np.diff(wheel_gait.v, axis=0), axis=1)
    assert b["touchdown_interval"] == i and jumps[i - 1] > 3 * np.median(jumps)  # one interval stands out


def test_the_wheel_rate_peak_is_within_its_bound(wheel_gait):
    peak = wheel_rate_peak(wheel_gait, build_solver(wheel_gait.config).robot)
    assert 0.0 < peak["fraction"] <= 1.0 + 1e-6
    assert peak["trapezoid"] <= peak["waypoints"] * (1 + 1e-12)  # the mean of two rates within the bound


def test_the_rules_differ_on_the_wheel_by_its_spin_damping_and_the_torso_term(wheel_gait):
    """I (omega_i - omega_{i-1}) = h u_i makes the difference of the two rules' wheel energies exact: measured at
    N = 60 on the 32 wheel optima of benchmarks/science.py (radii 0.05-0.2 m included), to 3e-15 relative. Its inertia part is positive and falls as 1 / (m_w r^2)."""
    robot = build_solver(wheel_gait.config).robot
    gap = wheel_rule_gap(wheel_gait, robot)
    assert gap["gap"] == pytest.approx(gap["inertia"] + gap["torso"], rel=1e-9, abs=1e-12)
    assert gap["inertia"] > 0.0
    b = energy_breakdown(wheel_gait, robot)  # eta_neg 1: the wheel's mechanical terms are linear in u w
    mech = {rule: sum(b[rule]["wheel"][t][p] for t in ("positive", "negative") for p in b[rule]["wheel"][t]) for rule in RATE_RULES}
    assert mech["backward-euler"] - mech["trapezoid"] == pytest.approx(gap["gap"], rel=1e-9)
