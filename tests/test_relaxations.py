"""Relaxations cost no more (issue 20, item 4): lambda_min = 0, clearance k = 1 and h_max raised (item 2) against
the default, the relaxed problem re-solved from the default's optimum (N = 20), and the pass over a store (fake solves)."""

from __future__ import annotations

import dataclasses

import pytest

from ernie_rws.config import ProblemConfig
from ernie_rws.errors import ConfigError
from ernie_rws.solve import solve_gait
from ernie_rws.studies import ResultStore
from ernie_rws.studies.convergence import time_step_bounds
from ernie_rws.studies.ordering import ORDERING_RTOL
from ernie_rws.studies.relaxations import (
    DIRECTIONS,
    RELAXATIONS,
    is_relaxation,
    relaxation_checks,
    relaxation_pairs,
    relaxation_pass,
    relaxation_seed,
    relaxation_violations,
    relaxed,
    relaxed_value,
)
from ernie_rws.studies.time_step import fig7_studies, hmax_pairs, hmax_rows, on_bound, relaxed_chains, relaxed_neighbour_pass
from ernie_rws.transcription.seeds import FEASIBLE

from _fake_solve import make_config, make_result


@pytest.mark.parametrize("parameter", sorted(RELAXATIONS))
def test_a_relaxed_problem_seeded_from_the_default_optimum_ends_no_dearer(wheel_gait, parameter):
    target = relaxed(wheel_gait.config, parameter)
    seed, label = relaxation_seed(wheel_gait, target)
    assert seed.start == FEASIBLE and label == f"feasible:{wheel_gait.config.key()}"
    result = solve_gait(target, seed)
    assert result.is_optimal(), result.status
    assert result.cost_of_transport <= wheel_gait.cost_of_transport * (1 + ORDERING_RTOL)


def test_only_a_lower_minimum_force_or_clearance_is_a_relaxation():
    config = make_config()
    with pytest.raises(ConfigError, match="lambda_min=20.0.*relaxation"):
        relaxed(config, "lambda_min", 20.0)
    with pytest.raises(ConfigError, match="mu"):
        relaxed(config, "mu", 0.5)
    assert relaxed(config, "clearance_scale").clearance_scale == 1.0


def test_h_max_relaxes_upwards_and_scales_with_the_grid():
    assert DIRECTIONS == {"lambda_min": -1, "clearance_scale": -1, "h_max": 1}
    assert is_relaxation("h_max", 0.1) and not is_relaxation("h_max", 0.04) and not is_relaxation("h_max", 0.05)
    assert relaxed(ProblemConfig(), "h_max").h_max == 0.1  # Table I's grid
    coarse = ProblemConfig(N=30, **time_step_bounds(30))
    assert relaxed_value("h_max", 30) == pytest.approx(2 * coarse.h_max) == pytest.approx(0.1 * 59 / 29)
    with pytest.raises(ConfigError, match=r"h_max=0\.04 .*relaxation.*above its default"):
        relaxed(ProblemConfig(), "h_max", 0.04)
    with pytest.raises(ConfigError, match=r"h_max=0\.08 .*above the configuration's value 0\.1"):
        relaxed(ProblemConfig(h_max=0.1), "h_max", 0.08)  # a relaxation of the default, a tightening of this config


def test_a_long_step_on_h_max_re_solved_at_a_raised_h_max_leaves_the_bound_and_costs_less(tmp_path):
    """N = 20, d_s/l 1.0 with Table I's unscaled h_max (a 0.95 s half step at most): the optimum sits on h_max;
    the relaxation pass re-solves it from itself at h_max 0.1 s, lower, off the old bound; the rows read both back."""
    store = ResultStore(tmp_path)
    default = ProblemConfig(robot="point-mass", added_mass=10.0, speed=None, step_length=1.0, N=20)
    result = solve_gait(default)
    assert result.is_optimal(), result.status
    assert on_bound(result)
    store.put(result)
    pair = [default, relaxed(default, "h_max", 0.1)]
    relaxation_pass(pair, store, solve_gait)
    (row,) = hmax_rows(store, [pair])
    assert row.relaxed_result.is_optimal(), row.relaxed_result.status
    assert [a["seed"] for a in store.record(pair[1])["attempts"]] == [f"feasible:{default.key()}"] and row.relaxed_seed == "own default"
    assert row.excess <= ORDERING_RTOL and row.excess < 0  # the bound was active: a longer step time pays
    assert default.h_max < row.relaxed_result.h <= 0.1 * (1 + 1e-9)
    pairs = hmax_pairs(fig7_studies())  # Fig. 7 from d_s/l 1.0: 5 steps x 4 cases x 2 rate rules, each h_max doubled
    assert len(pairs) == 40 and {d.step_length for d, _ in pairs} == {1.0, 1.1, 1.2, 1.25, 1.3}
    assert all(r == relaxed(d, "h_max") and r.h_max == 0.1 and d.h_max == 0.05 for d, r in pairs)


class SourceSolve:
    """A fake optimiser landing at ``factor`` times the c_et of the stored result its seed came from."""

    def __init__(self, store, factor):
        self.store, self.factor, self.calls = store, factor, []

    def __call__(self, config, seed=None):
        source_key = seed.label.split(":")[1]
        self.calls.append((config.key(), source_key))
        cost = self.store.get(source_key).cost_of_transport * self.factor
        return dataclasses.replace(make_result(config), cost_of_transport=cost, seed=seed.label)


def test_the_pass_repairs_a_dearer_relaxed_optimum_and_never_repeats_its_attempt(tmp_path):
    store = ResultStore(tmp_path)
    default = make_config()
    pairs = relaxation_pairs([relaxed(default, p) for p in sorted(RELAXATIONS)])
    assert [[a.key(), b.key()] for a, b in pairs] == [[default.key(), relaxed(default, p).key()] for p in sorted(RELAXATIONS)]
    store.put(dataclasses.replace(make_result(default), cost_of_transport=0.100))
    store.put(dataclasses.replace(make_result(pairs[0][1]), cost_of_transport=0.103))  # the kind of break
    store.put(dataclasses.replace(make_result(pairs[1][1]), cost_of_transport=0.098))
    store.put(dataclasses.replace(make_result(pairs[2][1]), cost_of_transport=0.097))
    (broken,) = relaxation_violations(store, pairs)
    assert broken.relaxed.key() == pairs[0][1].key() and broken.excess == pytest.approx(0.03)
    solve = SourceSolve(store, 0.999)
    for pair in pairs:
        relaxation_pass(pair, store, solve)
    assert relaxation_violations(store, pairs) == []
    assert [c.relaxed_cost for c in relaxation_checks(store, pairs)] == pytest.approx([0.0999, 0.098, 0.097])  # the cheaper kept
    n = len(solve.calls)
    for pair in pairs:
        relaxation_pass(pair, store, solve)
    assert len(solve.calls) == n == 3


def test_the_neighbour_pass_keeps_a_cheaper_basin_from_the_longer_step_and_never_repeats(tmp_path):
    """Relaxed points along d_s/l: the shorter one stuck in its default's basin (0.30) is re-solved from the
    longer one's optimum (fake: 0.9 of the seed's c_et) and keeps the cheaper; a re-run solves nothing."""
    store = ResultStore(tmp_path)
    defaults = [make_config(speed=None, step_length=x) for x in (1.25, 1.2)]  # out of order: the chain sorts them
    pairs = [[d, relaxed(d, "h_max")] for d in defaults]
    (chain,) = relaxed_chains(pairs)
    assert [c.step_length for c in chain] == [1.2, 1.25] and all(c.h_max > d.h_max for c, d in zip(chain, defaults[::-1]))
    store.put(dataclasses.replace(make_result(chain[0]), cost_of_transport=0.30))
    store.put(dataclasses.replace(make_result(chain[1]), cost_of_transport=0.20))
    calls = []

    def solve(config, seed=None):
        calls.append(config.key())
        return dataclasses.replace(make_result(config), cost_of_transport=0.9 * seed.cost_of_transport)

    (improved,) = relaxed_neighbour_pass(chain, store, solve)
    assert improved["key"] == chain[0].key() and improved["seed"] == "neighbour-after"
    assert store.get(chain[0]).cost_of_transport == pytest.approx(0.18)
    assert relaxed_neighbour_pass(chain, store, solve) == [] and calls == [chain[0].key()]
