"""Relaxations cost no more (issue 20, item 4): lambda_min = 0 and clearance k = 1 against the default,
the relaxed problem re-solved from the default's optimum (N = 20), and the pass over a store (fake solves)."""

from __future__ import annotations

import dataclasses

import pytest

from ernie_rws.errors import ConfigError
from ernie_rws.seed import FEASIBLE
from ernie_rws.solve import solve_gait
from ernie_rws.studies import ResultStore
from ernie_rws.studies.ordering import ORDERING_RTOL
from ernie_rws.studies.relaxations import (
    RELAXATIONS,
    relaxation_checks,
    relaxation_pairs,
    relaxation_pass,
    relaxation_seed,
    relaxation_violations,
    relaxed,
)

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
    (broken,) = relaxation_violations(store, pairs)
    assert broken.relaxed.key() == pairs[0][1].key() and broken.excess == pytest.approx(0.03)
    solve = SourceSolve(store, 0.999)
    for pair in pairs:
        relaxation_pass(pair, store, solve)
    assert relaxation_violations(store, pairs) == []
    assert [c.relaxed_cost for c in relaxation_checks(store, pairs)] == pytest.approx([0.0999, 0.098])  # the cheaper kept
    n = len(solve.calls)
    for pair in pairs:
        relaxation_pass(pair, store, solve)
    assert len(solve.calls) == n == 2
