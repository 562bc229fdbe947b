"""The elastic (phase-1) feasibility problem: a verdict that converges instead of wandering."""

from __future__ import annotations

import pytest

from ernie_rws.config import ProblemConfig
from ernie_rws.studies.elastic import elastic_verdict

N = 20  # waypoints: a small grid, so that the verdicts take seconds to minutes on the virtual machine


@pytest.mark.slow
def test_elastic_verdict_finds_a_gait_where_one_exists():
    """The point mass's d_s/l 0.6 (a step the studies solve) has an elastic optimum of zero violation."""
    verdict = elastic_verdict(ProblemConfig(robot="point-mass", added_mass=10.0, speed=None, step_length=0.6, N=N))
    assert verdict.converged and verdict.feasible, verdict


@pytest.mark.slow
def test_elastic_verdict_refuses_a_step_beyond_the_legs_reach():
    """d_s/l 2.5 (1.8 m) exceeds what two 0.72 m legs within Table I's 90 deg limb angles can span (1.44 m):
    the elastic optimum keeps a violation far above the tolerance, the fixed step length among its groups."""
    verdict = elastic_verdict(ProblemConfig(robot="point-mass", added_mass=10.0, speed=None, step_length=2.5, N=N))
    assert verdict.converged and not verdict.feasible and verdict.violation > 0.1, verdict
    assert "fixed step length" in dict(verdict.worst)
