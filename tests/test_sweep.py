"""Continuation sweeps: seeding from neighbours, jump detection and retries, infeasible points kept."""

from __future__ import annotations

import dataclasses
import math

import pytest

from ernie_rws.errors import ConfigError
from ernie_rws.studies import ResultStore
from ernie_rws.studies.execution.continuation import continuation_chain
from ernie_rws.studies.study import Case, Study, apply_axis

from _fake_solve import make_config, make_result


class SeedAwareSolve:
    """A fake optimiser with two local optima: seeded from a neighbour at speed 0.3 it finds a bad one."""

    def __init__(self, bad_speed=0.3, fail_speed=None):
        self.calls = []
        self.bad_speed, self.fail_speed = bad_speed, fail_speed

    def __call__(self, config, seed=None):
        label = "built-in" if seed is None else getattr(seed, "label", None) or f"result:{seed.config.key()}"
        self.calls.append((config.speed, label))
        result = make_result(config, success=not (self.fail_speed is not None and config.speed >= self.fail_speed), seed=label)
        if config.speed == self.bad_speed and seed is not None and not hasattr(seed, "label"):
            result = dataclasses.replace(result, cost_of_transport=result.cost_of_transport * 1.5)
        return result


def _chain(speeds):
    return [make_config(speed=s).replace(robot="point-mass") for s in speeds]


def test_each_point_is_seeded_from_its_converged_neighbour(tmp_path):
    """Along a smooth chain every point after the first is solved from its predecessor, once."""
    solve = SeedAwareSolve(bad_speed=None)
    store = ResultStore(tmp_path)
    chain = _chain([0.28, 0.3, 0.32])
    continuation_chain(chain, store, solve)
    assert [label for _, label in solve.calls] == ["built-in", f"result:{chain[0].key()}", f"result:{chain[1].key()}"]


def test_off_trend_point_is_resolved_and_lowest_cost_kept(tmp_path):
    """A point whose c_et jumps off the trend is re-solved from other seeds; the cheapest is stored."""
    solve = SeedAwareSolve(bad_speed=0.3)
    store = ResultStore(tmp_path)
    chain = _chain([0.26, 0.28, 0.3, 0.32])
    continuation_chain(chain, store, solve)
    kept = store.get(chain[2])
    assert kept.cost_of_transport == pytest.approx(make_result(chain[2]).cost_of_transport)
    attempts = store.record(chain[2])["attempts"]
    assert {a["seed"] for a in attempts} >= {"neighbour-before", "built-in"}
    assert len(attempts) >= 2
    assert max(a["cost_of_transport"] for a in attempts) > kept.cost_of_transport * 1.4


def test_non_converged_point_is_stored_infeasible_not_dropped(tmp_path):
    """Points that fail from every seed are recorded with the solver's status and no cost."""
    solve = SeedAwareSolve(bad_speed=None, fail_speed=0.3)
    store = ResultStore(tmp_path)
    chain = _chain([0.26, 0.28, 0.3, 0.32])
    outcomes = continuation_chain(chain, store, solve)
    assert [o["outcome"] for o in outcomes] == ["solved", "solved", "infeasible", "infeasible"]
    for cfg in chain[2:]:
        assert store.has(cfg) and store.get(cfg) is None
        assert store.status(cfg) == "Infeasible_Problem_Detected"
    table = store.table().set_index("key")
    assert table.loc[chain[2].key(), "cost_of_transport"] != table.loc[chain[2].key(), "cost_of_transport"]  # NaN


def test_rerun_of_a_finished_chain_solves_nothing(tmp_path):
    """Re-running a chain whose points are all stored calls the optimiser zero times."""
    chain = _chain([0.1, 0.2, 0.3, 0.4])
    continuation_chain(chain, ResultStore(tmp_path), SeedAwareSolve())
    again = SeedAwareSolve()
    outcomes = continuation_chain(chain, ResultStore(tmp_path), again)
    assert again.calls == [] and {o["outcome"] for o in outcomes} == {"skipped"}


def test_wheel_chain_start_tries_wheel_torque_seeds(tmp_path):
    """The first wheel point is also solved from seeds in which the wheel kicks before touchdown."""
    solve = SeedAwareSolve(bad_speed=None)
    continuation_chain([make_config(speed=0.2)], ResultStore(tmp_path), solve)
    labels = [label for _, label in solve.calls]
    assert labels[0] == "built-in" and any(label.startswith("wheel-kick") for label in labels)


def test_axes_map_to_configuration_fields():
    """speed/step-length free the other quantity; mass-ratio adds a hip mass; wheel-mass sets the mass."""
    cfg = make_config()
    assert apply_axis(cfg, "step-length", 0.8).step_length == 0.8 and apply_axis(cfg, "step-length", 0.8).speed is None
    assert apply_axis(cfg, "mass-ratio", 13.6 / 5.0 + 1.0).added_mass == pytest.approx(5.0)
    assert apply_axis(cfg, "mass-ratio", 13.6 / 5.0).robot == "point-mass"
    # the base biped's own ratio is exactly 0 kg added, the same configuration (key) as a 0 kg point mass
    at_base = apply_axis(cfg, "mass-ratio", 13.6 / 5.0)
    assert math.copysign(1.0, at_base.added_mass) == 1.0
    assert at_base.key() == dataclasses.replace(cfg, robot="point-mass", added_mass=0.0).key()
    assert apply_axis(cfg, "wheel-mass", 2.5).added_mass == 2.5
    with pytest.raises(ConfigError, match="axis"):
        apply_axis(cfg, "colour", 1.0)
    with pytest.raises(ConfigError, match="mass-ratio"):
        apply_axis(cfg, "mass-ratio", 1.0)
    study = Study("s", "speed", (0.1, 0.2), (Case("a", cfg), Case("b", cfg.replace(eta_neg_wheel=0.0))))
    assert [len(c) for c in study.chains()] == [2, 2]


def _group_store(tmp_path, costs: dict[float | None, float]):
    """A store holding a point mass (key None) and wheels (key eta_neg) at v* 0.2 with the given c_et."""
    store = ResultStore(tmp_path)
    wheels = {e: make_config(speed=0.2, eta_neg_wheel=e) for e in (0.0, 0.5, 1.0)}
    configs = {None: make_config(speed=0.2).replace(robot="point-mass"), **wheels}
    for k, cost in costs.items():
        store.put(dataclasses.replace(make_result(configs[k]), cost_of_transport=cost))
    return store, configs


class CrossSolve:
    """A fake optimiser that, from another case's optimum, lands at ``factor`` times that optimum's c_et."""

    def __init__(self, factor=1.0):
        self.factor, self.calls = factor, []

    def __call__(self, config, seed=None):
        source = getattr(seed, "config", None)
        label = getattr(seed, "label", "")
        if source is None:  # an idle-wheel Seed: the point mass's key is in its label
            source_key = label.split(":")[1]
        else:
            source_key = source.key()
        self.calls.append((config.key(), source_key))
        cost = self.costs[source_key] * self.factor
        return dataclasses.replace(make_result(config), cost_of_transport=cost, seed=label)


def test_ordering_pass_makes_both_orderings_hold_and_never_repeats_an_attempt(tmp_path):
    """A wheel above its point mass and a wheel above its lower-regeneration twin are both re-solved from
    their bounds in the group's order (point mass, then eta_neg rising); afterwards no ordering is broken,
    and a re-run tries nothing."""
    from ernie_rws.studies.ordering import ordering_groups, ordering_pass, ordering_violations
    from ernie_rws.studies.study import Case, Study

    pm_cost = 0.10
    store, configs = _group_store(tmp_path, {None: pm_cost, 0.0: 0.12, 0.5: 0.095, 1.0: 0.099})
    study = Study("s", "speed", (0.2,), (Case("pm", configs[None]),) + tuple(
        Case(f"w{e}", configs[e].replace(speed=None), "pm") for e in (0.0, 0.5, 1.0)))
    assert len(ordering_violations(store, [study])) == 2  # eta 0 above the point mass; eta 1 above eta 0.5
    groups = ordering_groups([study])
    assert [[c.key() for c in g] for g in groups] == [[configs[k].key() for k in (None, 0.0, 0.5, 1.0)]]

    solve = CrossSolve(0.999)

    def costs():
        return {c.key(): store.get(c).cost_of_transport for c in configs.values()}

    solve.costs = costs()
    original = solve.__call__

    def tracking(config, seed=None):  # the fake reads the store's current optima, as seeds would be
        solve.costs = costs()
        return original(config, seed)

    ordering_pass(groups[0], store, tracking)
    assert ordering_violations(store, [study]) == []
    order = [k for k, _ in solve.calls]
    assert order == sorted(order, key=[configs[k].key() for k in (None, 0.0, 0.5, 1.0)].index)  # targets in order
    assert len(solve.calls) == 4 * 3  # every member from every other member
    labels = [a["seed"] for a in store.record(configs[0.0])["attempts"]]
    assert f"idle-wheel:{configs[None].key()}" in labels and f"feasible:{configs[1.0].key()}" in labels
    assert all(a["seed"].startswith("cross:") for a in store.record(configs[None])["attempts"][1:])  # wheel dropped
    n = len(solve.calls)
    ordering_pass(groups[0], store, tracking)  # a re-run tries no (point, source) pair again
    assert len(solve.calls) == n


def test_ordering_violations_name_the_broken_bound(tmp_path):
    """A wheel 1 % above its point mass is reported with its bound; one below is not."""
    from ernie_rws.studies.ordering import ordering_violations
    from ernie_rws.studies.study import Case, Study

    store, configs = _group_store(tmp_path, {None: 0.10, 0.0: 0.101, 0.5: 0.0999, 1.0: 0.0998})
    study = Study("s", "speed", (0.2,), (Case("pm", configs[None]),) + tuple(
        Case(f"w{e}", configs[e], "pm") for e in (0.0, 0.5, 1.0)))
    (v,) = ordering_violations(store, [study])
    assert v.point.key() == configs[0.0].key() and v.bound.key() == configs[None].key()
    assert v.rule == "wheel above its point mass" and v.cost == pytest.approx(0.101)
