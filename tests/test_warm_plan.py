"""The primal-dual warm start from a neighbouring optimum (issue 21): eps 1e-4 before the final stage."""

from __future__ import annotations

import pytest
from test_optimizer import _assert_passes_independent_check

from ernie_rws.config import ProblemConfig
from ernie_rws.solve import build_solver
from ernie_rws.transcription import ContactImplicitTranscription
from ernie_rws.transcription.seeds import Start

CONFIG = ProblemConfig(robot="wheel", added_mass=10.0, eta_neg_wheel=1.0, speed=0.18, N=20)


@pytest.fixture(scope="module")
def runs():
    """The v* = 0.18 problem cold, and warm from the v* = 0.20 optimum under the plan and under the former one."""
    solver = build_solver(CONFIG, compiled=False)  # the virtual machine: no compiler needed, the same iterates
    neighbour = solver.solve(CONFIG.replace(speed=0.20))
    assert neighbour.is_optimal() and neighbour.duals is not None
    return {"new": solver.solve(CONFIG, neighbour), "old": solver.solve(CONFIG, neighbour, stages=(1e-5,)),
            "cold": solver.solve(CONFIG)}


def test_warm_start_at_eps_1e4_beats_the_plan_it_replaced(runs):
    """From the v* = 0.20 optimum with its multipliers, the v* = 0.18 problem takes the plan eps 1e-4, then the final
    stage, and needs under 0.6 of the iterations of the former plan (eps 1e-5; measured 41 against 101 here, 57-80
    against 70-97 at N = 60) and under half those of a cold solve, reaching the same optimum, which passes the
    independent check (verify.py)."""
    assert ContactImplicitTranscription.HOMOTOPY[Start.DUAL] == (1e-4,)
    new, old, cold = runs["new"], runs["old"], runs["cold"]
    assert new.is_optimal() and old.is_optimal() and cold.is_optimal()
    assert [s["eps"] for s in new.stages] == [1e-4, 0.9 * CONFIG.complementarity_tol]
    assert new.iterations < 0.6 * old.iterations, (new.iterations, old.iterations)
    assert new.iterations < 0.5 * cold.iterations, (new.iterations, cold.iterations)
    assert new.cost_of_transport == pytest.approx(old.cost_of_transport, rel=1e-6)
    assert new.complementarity_residual <= CONFIG.complementarity_tol
    _assert_passes_independent_check("wheel, warm from v* 0.20", new)


def test_stage_records_count_cpu_time_and_inertia_corrections(runs):
    """Every stage records its CPU time, the part spent in the NLP's functions and IPOPT's inertia-corrected
    iterations; the cold first stage from the built-in seed needs corrections (measured: about half its iterations)."""
    cold = runs["cold"]
    for s in cold.stages:
        assert s["cpu_seconds"] > 0.0
        assert 0.0 < s["function_cpu_seconds"] <= s["cpu_seconds"]
        assert 0 <= s["inertia_corrections"] <= s["iterations"]
    assert cold.stages[0]["inertia_corrections"] > 0
