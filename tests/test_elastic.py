"""The elastic (phase-1) feasibility problem: a verdict that converges instead of wandering."""

from __future__ import annotations

from ernie_rws.config import ProblemConfig
from ernie_rws.studies.elastic import elastic_verdict

N = 20  # waypoints: the fast tier's grid; a verdict takes seconds on the virtual machine


def _point_mass(step: float) -> ProblemConfig:
    return ProblemConfig(robot="point-mass", added_mass=10.0, speed=None, step_length=step, N=N)


def test_elastic_verdict_finds_a_gait_where_one_exists():
    """The point mass's d_s/l 0.6 (a step the studies solve) has an elastic optimum of zero violation, and the
    energy problem converges from that optimum as a feasible start."""
    from ernie_rws.solve import solve_gait

    verdict = elastic_verdict(_point_mass(0.6), compiled=False)
    assert verdict.converged and verdict.feasible and not verdict.infeasible, verdict
    assert verdict.cpu_seconds > 0 and verdict.record()["elastic"] and verdict.record()["success"]
    assert verdict.point is not None and verdict.point.start == "feasible"
    assert solve_gait(_point_mass(0.6), seed=verdict.point).success


def test_elastic_verdict_refuses_a_step_beyond_the_legs_reach():
    """d_s/l 2.5 (1.8 m) exceeds what two 0.72 m legs within Table I's 90 deg limb angles can span (1.44 m):
    the elastic optimum keeps a violation far above the tolerance, the fixed step length among its groups."""
    verdict = elastic_verdict(_point_mass(2.5), compiled=False)
    assert verdict.converged and not verdict.feasible and verdict.infeasible and verdict.violation > 0.1, verdict
    assert "fixed step length" in dict(verdict.worst)
    assert verdict.record()["violation"] == verdict.violation and not verdict.record()["success"]


def test_a_real_bisection_refuses_the_unreachable_steps_by_the_elastic_verdict(tmp_path):
    """The point mass on the fast grid, bracket [1, 2.78] to 1.0: d_s/l 1 is solved; the bound 2.78 and the
    midpoint 1.89 (within the legs' 2.0 l reach, not within this grid's half step of at most 19 x 0.05 s) are
    refused by the elastic verdict from both seeds, with no energy problem solved there."""
    from functools import partial

    from ernie_rws.solve import solve_gait
    from ernie_rws.studies.limits import INFEASIBLE, SOLVED, feasibility_limit

    calls = []

    def solve(config, seed=None):
        calls.append(config.step_length)
        return solve_gait(config, seed=seed)

    lim = feasibility_limit(_point_mass(None), 1.0, 3.0, tol=1.0, store=tmp_path, solve=solve,
                            elastic=partial(elastic_verdict, compiled=False))
    assert [(t.step, t.verdict) for t in lim.trials] == [(1.0, SOLVED), (2.777778, INFEASIBLE), (1.888889, INFEASIBLE)]
    assert set(calls) == {1.0}
    assert all(len(t.elastic) == 2 and all(v > 0.1 and conv for _, v, conv, _ in t.elastic) for t in lim.trials[1:])
