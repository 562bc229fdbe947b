"""The elastic (phase-1) feasibility problem: a verdict that converges instead of wandering."""

from __future__ import annotations

import pytest

from ernie_rws.config import ProblemConfig
from ernie_rws.solve.elastic import elastic_verdict

N = 20  # waypoints: the fast tier's grid; a verdict takes seconds on the virtual machine


def _point_mass(step: float | None) -> ProblemConfig:
    return ProblemConfig(robot="point-mass", added_mass=10.0, speed=None, step_length=step, N=N)


def test_elastic_verdict_finds_a_gait_at_a_longer_step_from_a_shorter_optimum():
    """From the point mass's optimal gait (d_s/l about 0.6) the elastic problem of d_s/l 0.8 reaches zero
    violation (a step the fast grid solves), and the energy problem converges from that elastic optimum."""
    from ernie_rws.solve import solve_gait

    from conftest import solved

    seed = solved("point_mass_optimal")
    assert seed.success and seed.config.N == N
    verdict = elastic_verdict(_point_mass(0.8), seed, "optimal", compiled=False)
    assert verdict.converged and verdict.feasible and not verdict.infeasible, verdict
    assert verdict.cpu_seconds > 0 and verdict.record()["elastic"] and verdict.record()["success"]
    assert verdict.point is not None and verdict.point.start == "feasible"
    assert solve_gait(_point_mass(0.8), seed=verdict.point).success


def test_elastic_verdict_refuses_a_step_the_grid_cannot_walk():
    """d_s/l 1.89 (1.36 m) is within the legs' 2.0 l reach but not within the fast grid's half step of at most
    19 x 0.05 s: from the optimal gait the elastic optimum converges with a violation far above tolerance, the
    fixed step length among its violated groups."""
    from conftest import solved

    verdict = elastic_verdict(_point_mass(1.888889), solved("point_mass_optimal"), "optimal", compiled=False)
    assert verdict.converged and not verdict.feasible and verdict.infeasible and verdict.violation > 0.05, verdict
    assert "fixed step length" in dict(verdict.worst)
    assert verdict.record()["violation"] == verdict.violation and not verdict.record()["success"]


@pytest.mark.slow
def test_a_real_bisection_refuses_the_unreachable_steps_by_the_elastic_verdict(tmp_path):
    """The point mass on the fast grid, bracket [1, 2.78] to 1.0: d_s/l 1 is solved; the bound 2.78 is refused by the
    elastic verdict from both seeds (each converged, violation > 0.1), with no energy problem solved there; the
    midpoint 1.89 is left undecided, not refused: on the deduplicated contact-implicit form (issue 41) the built-in
    seed's elastic problem does not converge there (measured: violation 41 when it stopped), so one seed's refusal
    (the nearest optimum's, converged at 0.37) is not a verdict. Before the deduplication both seeds refused it."""
    from functools import partial

    from ernie_rws.solve import solve_gait
    from ernie_rws.studies.limits import INFEASIBLE, SOLVED, UNDECIDED, feasibility_limit

    calls = []

    def solve(config, seed=None):
        calls.append(config.step_length)
        return solve_gait(config, seed=seed)

    lim = feasibility_limit(_point_mass(None), 1.0, 3.0, tol=1.0, store=tmp_path, solve=solve,
                            elastic=partial(elastic_verdict, compiled=False))
    assert [(round(t.step, 6), t.verdict) for t in lim.trials] == [(1.0, SOLVED), (2.777778, INFEASIBLE),
                                                                  (1.888889, UNDECIDED)]
    far, mid = lim.trials[1], lim.trials[2]
    assert len(far.elastic) == 2 and all(v > 0.1 and conv for _, v, conv, _ in far.elastic)
    assert any(v > 0.1 and conv for _, v, conv, _ in mid.elastic) and not all(conv for _, _, conv, _ in mid.elastic)
    assert 2.777778 not in {round(c, 6) for c in calls if c is not None}


def test_the_hybrid_elastic_verdict_meets_the_constraints_near_an_optimum_and_refuses_an_unreachable_step():
    """On the hybrid transcription (N_h 10) from the fast grid's contact-implicit point-mass optimum: at d_s/l 0.8
    the elastic optimum meets the constraints and, as a hybrid gait, as a seed of the hybrid transcription, starts an energy problem that converges; at
    d_s/l 1.89 (beyond the grid's longest half step) it converges with a violation far above tolerance. A verdict
    without a gait to start from is refused, naming the seed."""
    from ernie_rws.errors import ConfigError
    from ernie_rws.solve import hybrid_config, solve_hybrid
    from ernie_rws.solve.elastic import hybrid_elastic_verdict

    from conftest import solved

    seed = solved("point_mass_optimal")
    near = hybrid_config(_point_mass(0.8), 10)
    verdict = elastic_verdict(near, seed, "optimal", compiled=False)  # dispatched on the transcription
    assert verdict.converged and verdict.feasible and verdict.violation <= verdict.tol, verdict
    assert verdict.point.a is not None and verdict.point.v_plus is not None  # a seed of the hybrid transcription
    assert verdict.point.q.shape[0] == 2 * near.N + 1
    result = solve_hybrid(near, verdict.point)
    assert result.success and result.max_constraint_violation < 1e-6
    far = hybrid_elastic_verdict(hybrid_config(_point_mass(1.888889), 10), seed, "optimal", compiled=False)
    assert far.converged and far.infeasible and far.violation > 0.05, far
    with pytest.raises(ConfigError, match="seed"):
        hybrid_elastic_verdict(near, None)


def test_a_start_that_meets_the_constraints_is_its_own_elastic_optimum_under_either_rate_rule():
    """A converged gait meets its constraints, so its elastic verdict is feasible with nothing solved (IPOPT started
    there can wander off to a worse elastic local optimum: measured at N = 60); the rate rule enters only the energy,
    so the trapezoid optimum meets the w_i = v_i problem's constraints too. A start that does not meet them is solved."""
    from ernie_rws.solve.elastic import FEASIBLE_START

    from conftest import solved

    seed = solved("point_mass_optimal")
    assert seed.config.rate_rule == "trapezoid"
    for config in (seed.config, seed.config.replace(rate_rule="backward-euler")):
        verdict = elastic_verdict(config, seed, "itself", compiled=False)
        assert verdict.status == FEASIBLE_START and verdict.iterations == 0 and verdict.feasible, verdict
        assert verdict.violation <= verdict.tol and verdict.point is not None and verdict.point.start == "feasible"
    # the same gait at a longer step (the seed stretched to d_s/l 0.8) does not meet them: IPOPT runs
    verdict = elastic_verdict(_point_mass(0.8), seed, "optimal", compiled=False)
    assert verdict.status != FEASIBLE_START and verdict.iterations > 0
