"""Issue 41: a hybrid solve from a hybrid neighbour (a chain's step of 0.02 in v*) starts primal-dual from the
neighbour's multipliers (the hybrid transcription's Start.DUAL plan, StageKind.REFINE_WARM) and reaches the optimum
of the cold solve from the same point in fewer iterations."""

from __future__ import annotations

import dataclasses

import pytest

from ernie_rws.solve import build_solver, refine_gait, solve_hybrid
from ernie_rws.transcription.base import StageKind
from ernie_rws.transcription.seeds import Start

from conftest import solved

N_H = 10


@pytest.fixture(scope="module")
def neighbour():
    """The hybrid point mass at v* 0.18 on N_h = 10, refined from its N = 20 contact-implicit optimum."""
    result = refine_gait(solved("point_mass"), N_H)
    assert result.success and result.duals is not None
    return result


def test_the_hybrid_transcription_declares_a_primal_dual_start():
    from ernie_rws.transcription import HybridTranscription

    assert HybridTranscription.FIRST_STAGE[Start.DUAL] is StageKind.REFINE_WARM
    assert HybridTranscription.HOMOTOPY[Start.DUAL] == ()


@pytest.mark.parametrize("speed", [0.20, 0.16])
def test_a_warm_start_from_a_hybrid_neighbour_reaches_the_cold_optimum_in_fewer_iterations(neighbour, speed):
    """v* 0.18 -> ``speed``: with the neighbour's multipliers an optimum no dearer (to 1e-6) than the cold solve's from
    the same point, in fewer IPOPT iterations, one stage each. (On the transcription with the stance foot pinned at
    every point the two end on different local optima: measured, the warm one 0.28 % cheaper at v* 0.20 and 0.08 %
    at 0.16; before the pin they agreed to 1e-6.)"""
    cfg = neighbour.config.replace(speed=speed)
    seed = build_solver(cfg).numeric.seed(neighbour, cfg)
    assert seed.duals is not None and seed.start == Start.NEIGHBOUR
    cold = solve_hybrid(cfg, dataclasses.replace(neighbour, duals=None))
    warm = solve_hybrid(cfg, neighbour)
    assert cold.success and warm.success
    assert len(cold.stages) == len(warm.stages) == 1
    assert warm.cost_of_transport <= cold.cost_of_transport + 1e-6
    assert warm.iterations < cold.iterations, (warm.iterations, cold.iterations)


def test_a_feasible_start_stays_primal(neighbour):
    """A feasible point (an ordering's bound) is started with a small barrier and no multipliers, as before:
    the hybrid transcription has no plan for Start.DUAL_FEASIBLE."""
    from ernie_rws.transcription import HybridTranscription

    assert Start.DUAL_FEASIBLE not in HybridTranscription.HOMOTOPY
    again = solve_hybrid(neighbour.config, neighbour, feasible=True)
    assert again.success and again.cost_of_transport == pytest.approx(neighbour.cost_of_transport, rel=0, abs=1e-7)


def test_the_warm_seed_is_the_neighbours_path_retimed_to_the_new_speed(neighbour):
    """From v* 0.18 to 0.20 the seed keeps q, scales h by 0.9: the collocation rows and the fixed speed hold at it
    (to IPOPT's tolerance at the neighbour), while the neighbour's own point violates the new speed."""
    cfg = neighbour.config.replace(speed=0.20)
    tr = build_solver(cfg).numeric
    p = tr.parameters(0.0, cfg)
    seed = tr.seed(neighbour, cfg)
    assert seed.h == pytest.approx(neighbour.duration / cfg.N * 0.18 / 0.20, rel=1e-12)
    v = tr.violations(tr.pack_seed(seed), p)
    assert v["collocation"] < 1e-7 and v["speed"] < 1e-9
    primal = tr.violations(tr.pack_seed(tr.seed(dataclasses.replace(neighbour, duals=None), cfg)), p)
    assert primal["speed"] > 1e-3
