"""Grid convergence study: the chains it solves, and the table it draws from a store."""

from __future__ import annotations

import dataclasses

import pytest

from ernie_rws.config import ProblemConfig
from ernie_rws.model import GRAVITY
from ernie_rws.studies import ResultStore
from ernie_rws.studies.convergence import (
    CASES,
    GRIDS,
    ROBOTS,
    converged_from,
    convergence_chains,
    convergence_rows,
    point_config,
)
from ernie_rws.studies.reporting.figures import plot_convergence
from ernie_rws.studies.reporting.report import convergence_report

from _fake_solve import make_result


def test_chains_refine_one_configuration_under_each_rule():
    """One chain per case, robot and rate rule, each coarse to fine over the same configuration."""
    chains = convergence_chains()
    assert len(chains) == len(CASES) * len(ROBOTS) * 2
    for chain in chains:
        assert [c.N for c in chain] == list(GRIDS)
        assert len({(c.robot, c.speed, c.rate_rule, c.added_mass) for c in chain}) == 1


def test_converged_from_finds_the_first_grid_within_tolerance():
    """c_et moving 2 %, 0.3 %, 0.1 % towards the finest grid is converged (0.5 %) from the second grid."""
    assert converged_from([(30, 1.02), (60, 1.003), (120, 1.001), (240, 1.0)]) == 60
    assert converged_from([(30, 1.02), (60, 1.0), (120, 1.03), (240, 1.0)]) == 240
    assert converged_from([(30, 1.0), (60, None)]) is None


def _fake(config, pm_cost, wheel_cost):
    r = make_result(config)
    cost = pm_cost if config.robot == "point-mass" else wheel_cost
    weight = r.total_mass * GRAVITY * r.step_length
    return dataclasses.replace(r, energy_by_rule={"trapezoid": cost * weight, "backward-euler": 1.1 * cost * weight})


def test_report_reads_both_rules_and_the_reduction(tmp_path):
    """From a store of optima whose c_et converges like 1/N^2, the table holds both rules and the wheel's reduction."""
    store = ResultStore(tmp_path / "store")
    for chain in convergence_chains():
        for cfg in chain:
            store.put(_fake(cfg, 0.08 * (1 + 10.0 / cfg.N**2), 0.076 * (1 + 10.0 / cfg.N**2)))
    rows = convergence_rows(store)
    row = next(r for r in rows if r.case == "v* 0.18" and r.rule == "trapezoid" and r.N == 60)
    assert row.cost["point mass", "trapezoid"] == pytest.approx(0.08 * (1 + 10.0 / 3600))
    assert row.cost["wheel", "backward-euler"] == pytest.approx(1.1 * 0.076 * (1 + 10.0 / 3600))
    assert row.reduction == pytest.approx(5.0)
    text = convergence_report(store)
    # c_et is 1.1 % off the finest grid at N = 30 and 0.28 % at 60; the reduction is 5 % on every grid
    assert "| v* 0.18 | trapezoid | 60 / 60 | 30 |" in text
    fig = plot_convergence(store)
    assert len(fig.axes) == len(CASES)


def test_point_config_is_the_headline_configuration():
    """The 10 kg point mass and 10 kg wheel (eta_neg 1), fixed speed 0.18 or free."""
    c = point_config("v* 0.18", "wheel", "backward-euler", 60)
    assert (c.robot, c.added_mass, c.eta_neg_wheel, c.speed, c.rate_rule, c.N) == ("wheel", 10.0, 1.0, 0.18, "backward-euler", 60)
    assert point_config("optimal gait", "point mass", "trapezoid", 30).speed is None
    assert point_config("v* 0.18", "wheel", "trapezoid", 60) == ProblemConfig(added_mass=10.0, speed=0.18)  # the paper's


def test_time_step_bounds_keep_the_half_step_duration_bounds_on_every_grid():
    """(N - 1) h_min and (N - 1) h_max are the same on every grid (Table I's at N = 60)."""
    default = ProblemConfig()
    for N in (20, 30, 60, 120, 240):
        c = point_config("v* 0.18", "point mass", "trapezoid", N)
        assert (N - 1) * c.h_min == pytest.approx(59 * default.h_min, rel=1e-10)
        assert (N - 1) * c.h_max == pytest.approx(59 * default.h_max, rel=1e-10)


def test_second_pass_tries_the_built_in_seed_and_the_other_optima_once(tmp_path):
    """At each (case, N) every point is re-solved from the built-in seed and from the other three
    optima, the cheapest kept (so the wheel ends at or below its point mass); a re-run solves nothing."""
    import dataclasses

    from ernie_rws.studies.convergence import convergence_groups, convergence_pass

    from _fake_solve import make_result

    (group, *_) = convergence_groups(grids=(5,))
    store = ResultStore(tmp_path)
    costs = {c.key(): 0.1 + 0.01 * k for k, c in enumerate(group)}  # the wheel starts above the point mass
    for c in group:
        store.put(dataclasses.replace(make_result(c), cost_of_transport=costs[c.key()]))
    calls = []

    def solve(config, seed=None):
        calls.append((config.key(), getattr(seed, "label", None) if seed is not None else "built-in"))
        source = getattr(seed, "config", None)
        base = 0.2 if seed is None else (costs[source.key()] if source is not None else 0.1)
        return dataclasses.replace(make_result(config), cost_of_transport=base * 0.999)

    convergence_pass(group, store, solve)
    assert len(calls) == len(group) * len(group)  # built-in + the other three, per point
    assert sum(label == "built-in" for _, label in calls) == len(group)
    pm = [c for c in group if not c.has_wheel]
    wheels = [c for c in group if c.has_wheel]
    for w in wheels:
        same_rule_pm = next(p for p in pm if p.rate_rule == w.rate_rule)
        assert store.get(w).cost_of_transport <= store.get(same_rule_pm).cost_of_transport
    convergence_pass(group, store, solve)
    assert len(calls) == len(group) * len(group)
