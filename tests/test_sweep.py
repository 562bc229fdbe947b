"""Continuation sweeps: seeding from neighbours, jump detection and retries, infeasible points kept."""

from __future__ import annotations

import dataclasses
import math

import pytest

from ernie_rws.errors import ConfigError
from ernie_rws.studies import ResultStore
from ernie_rws.studies.sweep import Case, Study, apply_axis, continuation_chain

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


def test_wheel_point_above_its_point_mass_is_resolved_from_the_idle_wheel(tmp_path):
    """baseline_chain re-solves a wheel point costing more than its point-mass equivalent from that gait."""
    from ernie_rws.studies.sweep import baseline_chain, point_mass_equivalent

    store = ResultStore(tmp_path)
    wheel = make_config(speed=0.2)
    pm = point_mass_equivalent(wheel)
    store.put(make_result(pm))
    store.put(dataclasses.replace(make_result(wheel), cost_of_transport=make_result(pm).cost_of_transport * 1.2))
    calls = []

    def solve(config, seed=None):
        calls.append(seed.label)
        return dataclasses.replace(make_result(config), cost_of_transport=make_result(pm).cost_of_transport * 0.99, seed=seed.label)

    baseline_chain([wheel], store, solve)
    assert calls and calls[0].startswith("idle-wheel:")
    assert store.get(wheel).cost_of_transport == pytest.approx(make_result(pm).cost_of_transport * 0.99)
    assert any(a["seed"].startswith("idle-wheel") for a in store.record(wheel)["attempts"])
    baseline_chain([wheel], store, solve)  # a re-run does not try again
    assert len(calls) == 1


def test_wheel_point_above_its_lower_regeneration_is_resolved_from_it(tmp_path):
    """With more regeneration a gait can only cost less: an eta_neg 0.5 point above its eta_neg 0 twin (and
    not above its point mass) is re-solved from the eta_neg 0 gait, and a re-run does not try again."""
    from ernie_rws.studies.sweep import baseline_chain, point_mass_equivalent

    store = ResultStore(tmp_path)
    half, zero = make_config(speed=0.2, eta_neg_wheel=0.5), make_config(speed=0.2, eta_neg_wheel=0.0)
    c0 = make_result(zero).cost_of_transport
    store.put(dataclasses.replace(make_result(point_mass_equivalent(half)), cost_of_transport=2 * c0))
    store.put(make_result(zero))
    store.put(dataclasses.replace(make_result(half), cost_of_transport=1.1 * c0))
    calls = []

    def solve(config, seed=None):
        calls.append(seed.config.key() if hasattr(seed, "config") else seed.label)
        return dataclasses.replace(make_result(config), cost_of_transport=0.98 * c0)

    baseline_chain([half], store, solve)
    assert calls == [zero.key()]  # seeded from the eta_neg 0 optimum itself
    assert store.get(half).cost_of_transport == pytest.approx(0.98 * c0)
    assert any(a["seed"] == f"lower-regen:{zero.key()}" for a in store.record(half)["attempts"])
    baseline_chain([half], store, solve)
    assert len(calls) == 1
