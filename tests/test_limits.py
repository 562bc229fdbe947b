"""The feasibility limit (issue 10, item 6) and the wheel-reduction variant (item 7a): the stored
results' keys, the resistive constants, the bisection on a fake optimiser, and the binding
constraints of one real small solve."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from ernie_rws.config import ProblemConfig
from ernie_rws.errors import ConfigError
from ernie_rws.model import GRAVITY, LEG_LENGTH, build_model
from ernie_rws.robot import robot_description
from ernie_rws.studies.binding import GROUP_NAMES, binding_constraints, binding_summary
from ernie_rws.studies.limits import feasibility_limit, limits_plan
from ernie_rws.studies.reporting.figures import plot_limits
from ernie_rws.studies.reporting.report import limits_section
from ernie_rws.studies.storage.store import ResultStore
from ernie_rws.transcription.energy import gait_energy, motor_constants

from _fake_solve import INFEASIBLE_STATUS, make_result

# ProblemConfig().key() on f630df5, before wheel_reduction existed: the stored-results compatibility
# check (a changed key orphans every results store; see ProblemConfig.key and KEY_EXEMPT_DEFAULTS)
F630DF5_DEFAULT_KEY = "99e3a76b2dcec121a1ab"
F630DF5_OPTIMAL_POINT_MASS_KEY = "17a2f98c4f0bc97a2415"  # point_mass(speed=None), also on f630df5


def test_default_config_key_is_the_one_stored_results_carry():
    """ProblemConfig().key() is still the key of f630df5, with wheel_reduction left at or set to its default."""
    assert ProblemConfig().key() == F630DF5_DEFAULT_KEY
    assert ProblemConfig(wheel_reduction=None).key() == F630DF5_DEFAULT_KEY
    assert ProblemConfig(robot="point-mass", speed=None).key() == F630DF5_OPTIMAL_POINT_MASS_KEY
    assert ProblemConfig(wheel_reduction=91.0).key() != F630DF5_DEFAULT_KEY


def test_wheel_reduction_is_refused_unless_a_positive_ratio():
    """A wheel reduction of 0 or a string is refused, naming the field."""
    for bad in (0.0, -2.0, "91"):
        with pytest.raises(ConfigError, match="wheel_reduction"):
            ProblemConfig(wheel_reduction=bad)


def _wheel_robot():
    return build_model(robot_description("wheel", 10.0, 0.1))


def test_one_gear_ratio_scales_the_wheel_resistive_constant_and_leaves_the_limbs():
    """wheel_reduction 91 divides the wheel motor's R_a/(k_t N_r)^2 by (91/45.5)^2; the limb motors keep theirs."""
    robot = _wheel_robot()
    default, one = motor_constants(ProblemConfig(), robot), motor_constants(ProblemConfig(wheel_reduction=91.0), robot)
    wheel = np.array([n == "wheel" for n in robot.actuator_names])
    assert wheel.sum() == 1
    np.testing.assert_allclose(default.resistive[wheel] / one.resistive[wheel], (91.0 / 45.5) ** 2, rtol=1e-12)
    np.testing.assert_array_equal(default.resistive[~wheel], one.resistive[~wheel])
    np.testing.assert_allclose(default.resistive[~wheel], 319.0 / 91.0 ** 2, rtol=1e-12)


def test_one_gear_ratio_changes_the_nlp_energy_by_the_wheel_resistive_term():
    """The NLP's c_et of one fixed trajectory with a torque on the wheel drops, under wheel_reduction 91, by
    exactly h sum u_w^2 R_a/k_t^2 (1/45.5^2 - 1/91^2) / (m g d_s), and matches gait_energy both ways."""
    from ernie_rws.dynamics import build_dynamics
    from ernie_rws.studies.seed_labels import wheel_seeds
    from ernie_rws.transcription import build_transcription

    robot = _wheel_robot()
    dyn = build_dynamics(robot, None)
    cet = {}
    for reduction in (None, 91.0):
        cfg = ProblemConfig(N=20, wheel_reduction=reduction)
        tr = build_transcription(cfg, robot, dyn)
        _, seed = wheel_seeds(cfg)[0]  # a wheel kick: u_w far from zero
        x = tr.pack(seed.q, seed.v, seed.u, seed.lam, seed.h)
        cet[reduction] = float(tr.functions["cost_of_transport"](x, tr.parameters(1e-6, cfg)))
        m = motor_constants(cfg, robot)
        energy, _ = gait_energy(seed.u, seed.v, seed.h, robot.B, m.resistive, m.eta_pos, m.eta_neg, None, cfg.rate_rule)
        weight = robot.total_mass * GRAVITY * (seed.q[-1, robot.index("x_h")] - seed.q[0, robot.index("x_h")])
        assert cet[reduction] == pytest.approx(energy / weight, rel=1e-9)
    u_w = seed.u[1:, robot.actuator_names.index("wheel")]
    expected = seed.h * np.sum(u_w ** 2) * 319.0 * (1 / 45.5 ** 2 - 1 / 91.0 ** 2) / weight
    assert expected > 1e-4
    assert cet[None] - cet[91.0] == pytest.approx(expected, rel=1e-9)


# -- the bisection on a fake optimiser ------------------------------------------------------------


class ThresholdSolve:
    """Converges iff d_s/l <= threshold and the seed is not the nearest optimum (so later seeds are
    tried too); counts the calls per step."""

    def __init__(self, threshold: float):
        self.threshold = threshold
        self.calls: dict[float, int] = {}

    def __call__(self, config, seed=None):
        self.calls[config.step_length] = self.calls.get(config.step_length, 0) + 1
        ok = config.step_length <= self.threshold and not hasattr(seed, "cost_of_transport")
        return make_result(config, success=ok)


def _template(**kw) -> ProblemConfig:
    return ProblemConfig(robot="point-mass", N=5, speed=None, **kw)


def test_bisection_finds_the_threshold_within_tol_and_needs_every_seed_to_fail(tmp_path):
    """With feasibility below d_s/l 1.63 the bisection brackets 1.63 within tol, and a trial is
    infeasible only after both seeds (nearest optimum, built-in) failed; every attempt is stored."""
    solve, store = ThresholdSolve(1.63), ResultStore(tmp_path)
    lim = feasibility_limit(_template(), 1.0, 2.0, tol=0.05, store=store, solve=solve)
    assert lim.last_feasible <= 1.63 < lim.first_infeasible
    assert lim.first_infeasible - lim.last_feasible <= 0.05
    assert [t.step for t in lim.trials][:3] == [1.0, 2.0, 1.5]
    for t in lim.trials:
        assert t.feasible == (t.step <= 1.63)
        if t.step == 1.0:
            assert solve.calls[t.step] == 1 and t.seeds == ("built-in",)
        elif t.feasible:  # the nearest optimum fails here by construction, the built-in seed converges
            assert solve.calls[t.step] == 2 and t.seeds[1] == "built-in"
        else:
            assert solve.calls[t.step] == 2 and all(s == INFEASIBLE_STATUS for s in t.statuses)
        assert len(store.record(lim.trial_config(t.step))["attempts"]) == solve.calls[t.step]
    assert lim.result is not None and lim.result.config.step_length == lim.last_feasible
    # replayed from the store: the same verdict, no solve
    again = feasibility_limit(_template(), 1.0, 2.0, tol=0.05, store=store, solve=None)
    assert (again.last_feasible, again.first_infeasible, again.complete) == (lim.last_feasible, lim.first_infeasible, True)


def test_bisection_stops_at_the_step_bound_when_it_is_feasible(tmp_path):
    """A configuration feasible everywhere reports the cap step_max / l and no infeasible step."""
    solve = ThresholdSolve(10.0)
    lim = feasibility_limit(_template(step_max=1.5), 1.0, 3.0, tol=0.05, store=tmp_path, solve=solve)
    assert lim.bound == pytest.approx(1.5 / LEG_LENGTH)
    assert lim.last_feasible == pytest.approx(1.5 / LEG_LENGTH, abs=1e-6) and lim.first_infeasible is None
    assert lim.bound_reached and len(lim.trials) == 2


def test_stored_neighbours_seed_the_trial_nearest_to_them(tmp_path):
    """A stored optimum at d_s/l 1.9 (a Fig. 7 point, say) is the nearest-optimum seed of the trial at 2.0."""
    store = ResultStore(tmp_path)
    near = _template().replace(step_length=1.9)
    store.put(make_result(near), attempts=[{"seed": "fig7", "success": True}])
    lim = feasibility_limit(_template(), 1.0, 2.0, tol=0.5, store=store, solve=ThresholdSolve(1.2), neighbours=(1.9,))
    assert lim.trials[1].step == 2.0 and lim.trials[1].seeds[0] == "nearest:1.9"


def test_a_wheel_trial_tries_the_wheel_kick_seeds_before_declaring_infeasible(tmp_path):
    """Above the threshold a wheel trial runs nearest, built-in and both wheel-kick seeds (4 calls; no
    point-mass baseline given)."""
    solve = ThresholdSolve(1.2)
    lim = feasibility_limit(ProblemConfig(robot="wheel", N=5, speed=None), 1.0, 2.0, tol=0.5, store=tmp_path, solve=solve)
    failed = [t for t in lim.trials if not t.feasible]
    assert failed and all(solve.calls[t.step] == 4 for t in failed)
    assert {s.split(":")[0] for s in failed[0].seeds} == {"nearest", "built-in", "wheel-kick", "wheel-kick-reversed"}


def test_a_wheel_trial_is_seeded_from_the_point_mass_optimum_at_the_nearest_stored_step(tmp_path):
    """With the point mass stored at d_s/l 1.0 only, the wheel's trials get an idling-wheel seed from it."""
    from ernie_rws.robot import WHEEL_RADIUS

    store = ResultStore(tmp_path)
    pm = ProblemConfig(robot="point-mass", N=5, speed=None)
    store.put(make_result(pm.replace(step_length=1.0)), attempts=[{"seed": "built-in", "success": True}])
    lim = feasibility_limit(ProblemConfig(robot="wheel", N=5, speed=None, wheel_radius=WHEEL_RADIUS), 1.0, 2.0,
                            tol=0.5, store=store, solve=ThresholdSolve(1.2), baseline=pm)
    failed = [t for t in lim.trials if not t.feasible]
    assert failed and all("idle-wheel:1" in t.seeds for t in failed)


def test_limits_report_names_every_case_and_the_quick_plan_is_small(tmp_path):
    """The quick plan is the point mass and one wheel at N = 30; the section has a row per case and a figure."""
    plan = limits_plan(quick=True)
    assert [c.config.N for c in plan.cases] == [30, 30] and plan.cases[1].baseline == plan.cases[0].config
    assert len(limits_plan().cases) == 8 and all(c.config.speed is None for c in limits_plan().cases)
    solve = ThresholdSolve(1.4)
    limits = [feasibility_limit(_template(), 1.0, 2.0, tol=0.2, store=tmp_path, solve=solve, label="pm")]
    text = limits_section(tmp_path, limits, figure="limits.png")
    assert "| pm |" in text and "limits.png" in text
    assert plot_limits(limits).axes


# -- the binding constraints of one real solve ---------------------------------------------------


def test_binding_constraints_of_a_real_long_step_name_known_groups_and_some_are_active():
    """A point-mass gait at d_s/l 1 (N = 20): every group has a known name, some limit is active, and
    the stationarity weights are finite."""
    from ernie_rws.solve import solve_gait

    result = solve_gait(ProblemConfig(robot="point-mass", N=20, speed=None, step_length=1.0))
    assert result.success
    bindings = binding_constraints(result)
    known = {n for n, _ in GROUP_NAMES.values()} | {
        "hip height", "torso pitch", "knee flexion", "joint rate", "wheel rate", "joint torque", "wheel torque",
        "normal force >= 0 (5)", "knee stop torque >= 0", "energy split s >= 0", "time step", "pinned start"}
    assert {b.name for b in bindings} <= known
    assert {"friction cone (6)", "joint torque", "knee flexion", "hip height"} <= {b.name for b in bindings}
    assert any(b.limit and b.active > 0 for b in bindings)
    assert all(math.isfinite(b.weight) and b.weight >= 0 for b in bindings)
    assert binding_summary(bindings) != "none active"


# -- the elastic verdict in the bisection ---------------------------------------------------------


class ThresholdElastic:
    """An elastic verdict: the constraints can be met iff d_s/l <= threshold; a seed labelled in ``bad``
    ends in an elastic local optimum above tolerance wherever it starts (the wrong verdict of one seed);
    ``unconverged``: labels whose elastic solve stops unconverged. Counts the calls per step."""

    def __init__(self, threshold: float, bad: tuple[str, ...] = (), unconverged: tuple[str, ...] = ()):
        self.threshold, self.bad, self.unconverged = threshold, bad, unconverged
        self.calls: dict[float, list[str]] = {}

    def __call__(self, config, seed=None, label="built-in"):
        from ernie_rws.solve.elastic import ElasticVerdict

        self.calls.setdefault(config.step_length, []).append(label)
        base = label.split(":")[0]
        ok = config.step_length <= self.threshold and base not in self.bad
        status = "Maximum_Iterations_Exceeded" if base in self.unconverged else "Solve_Succeeded"
        violation = 1e-7 if ok else 0.3
        return ElasticVerdict(config, label, violation, status, 50, 0.1, () if ok else (("fixed step length", 0.3),),
                              cpu_seconds=0.1)


class CountingSolve:
    """The energy problem: converges iff d_s/l <= threshold (from any seed); counts the calls per step."""

    def __init__(self, threshold: float):
        self.threshold = threshold
        self.calls: dict[float, int] = {}

    def __call__(self, config, seed=None):
        self.calls[config.step_length] = self.calls.get(config.step_length, 0) + 1
        return make_result(config, success=config.step_length <= self.threshold)


def test_the_elastic_verdict_decides_an_infeasible_trial_without_solving_the_energy_problem(tmp_path):
    """With the elastic verdict a trial above the threshold is infeasible after one elastic solve per seed and
    no energy solve; a feasible trial runs the energy problem from the first seed the elastic problem accepts;
    the stored replay gives the same verdicts."""
    from ernie_rws.studies.limits import ELASTIC_INFEASIBLE, INFEASIBLE, SOLVED

    solve, elastic, store = CountingSolve(1.63), ThresholdElastic(1.63), ResultStore(tmp_path)
    lim = feasibility_limit(_template(), 1.0, 2.0, tol=0.05, store=store, solve=solve, elastic=elastic)
    assert lim.last_feasible <= 1.63 < lim.first_infeasible and lim.first_infeasible - lim.last_feasible <= 0.05
    assert lim.settled
    for t in lim.trials:
        if t.step <= 1.63:
            assert t.verdict == SOLVED and solve.calls[t.step] == 1 and len(elastic.calls[t.step]) == 1
        else:
            assert t.verdict == INFEASIBLE and t.step not in solve.calls
            assert elastic.calls[t.step] == [s.split("|", 1)[1] for s in t.seeds] == ["nearest:" + s.split(":")[1]
                                                                               for s in t.seeds[:1]] + ["built-in"]
            assert len(elastic.calls[t.step]) == 2 and all(v > 1e-4 and conv for _, v, conv, _ in t.elastic)
            assert store.record(lim.trial_config(t.step))["status"] == ELASTIC_INFEASIBLE
    again = feasibility_limit(_template(), 1.0, 2.0, tol=0.05, store=store, solve=None)
    assert [(t.step, t.verdict, t.elastic) for t in again.trials] == [(t.step, t.verdict, t.elastic) for t in lim.trials]


def test_one_seed_in_a_bad_elastic_basin_does_not_make_a_feasible_step_infeasible(tmp_path):
    """The built-in seed's elastic optimum stays above tolerance everywhere (the wrong verdict at d_s/l 1.3 of
    issue 20); the nearest optimum's does not, so every step up to the threshold is still found feasible."""
    from ernie_rws.studies.limits import SOLVED

    elastic, solve = ThresholdElastic(1.63, bad=("built-in",)), CountingSolve(1.63)
    # d_s/l 1.0 has no nearby optimum: the built-in seed's refusal is not trusted, the energy problem decides it
    lim = feasibility_limit(_template(), 1.0, 2.0, tol=0.05, store=tmp_path, solve=solve, elastic=elastic)
    assert lim.trials[0].verdict == SOLVED and solve.calls[1.0] == 1 and lim.last_feasible <= 1.63 < lim.first_infeasible
    store = ResultStore(tmp_path / "two")
    store.put(make_result(_template().replace(step_length=1.0)), attempts=[{"seed": "fig7", "success": True}])
    lim = feasibility_limit(_template(), 1.0, 2.0, tol=0.05, store=store, solve=CountingSolve(1.63), elastic=elastic,
                            neighbours=(1.0,))
    assert lim.last_feasible <= 1.63 < lim.first_infeasible
    assert all(t.verdict == SOLVED for t in lim.trials if t.step <= 1.63)


def test_an_unconverged_elastic_solve_or_a_failing_energy_problem_leaves_a_trial_undecided(tmp_path):
    """An elastic solve that stops unconverged proves nothing, and a feasible elastic point from which the energy
    problem does not converge decides nothing: the trial is undecided, counted as not feasible, and the report
    says so."""
    from ernie_rws.studies.limits import UNDECIDED, UNDECIDED_STATUS

    store = ResultStore(tmp_path)
    # the energy problem fails above 1.3, the elastic problem is feasible up to 1.63 and unconverged from the built-in seed
    lim = feasibility_limit(_template(), 1.0, 2.0, tol=0.05, store=store, solve=CountingSolve(1.3),
                            elastic=ThresholdElastic(1.63, unconverged=("built-in",)))
    assert not lim.settled and lim.undecided
    undecided = [t for t in lim.trials if t.verdict == UNDECIDED]
    assert undecided and all(t.step > 1.3 for t in undecided)
    assert all(store.record(lim.trial_config(t.step))["status"] == UNDECIDED_STATUS for t in undecided)
    assert lim.last_feasible <= 1.3 < lim.first_infeasible
    assert not lim.trial_at(lim.first_infeasible).decided and "(undecided)" in limits_section(store, [lim])


def test_the_limit_study_and_the_reproduction_use_the_elastic_verdict(tmp_path):
    """run_limits judges trials by the elastic verdict unless told otherwise, and the full plan covers the point
    mass and the three wheels under both rate rules."""
    import inspect

    from ernie_rws.config import RATE_RULES
    from ernie_rws.studies import reproduce
    from ernie_rws.studies.limits import LimitCase, LimitPlan, default_elastic, run_limits

    assert inspect.signature(run_limits).parameters["elastic"].default is default_elastic
    assert "elastic=default_elastic if solve is None" in inspect.getsource(reproduce.run_passes)
    full = limits_plan()
    assert len(full.cases) == 8 and {c.config.rate_rule for c in full.cases} == set(RATE_RULES)
    assert all(c.baseline.rate_rule == c.config.rate_rule for c in full.cases if c.baseline is not None)
    elastic = ThresholdElastic(1.4)
    plan = LimitPlan((LimitCase(_template()),), 1.0, 2.0, 0.25)
    (lim,) = run_limits(plan, tmp_path, solve=CountingSolve(1.4), elastic=elastic)
    assert elastic.calls and all(t.elastic for t in lim.trials)


def test_hybrid_trial_seeds_are_the_nearest_hybrid_optimum_the_contact_implicit_optimum_and_the_idle_point_mass(tmp_path):
    """HybridSeeds: the nearest hybrid optimum first; then the contact-implicit optimum at the trial's step, read
    from the store when it is there (no solve), else solved (the built-in seed at first, then from the elastic
    optimum of the nearest one known, and not at all where that elastic verdict refuses the step); a
    contact-implicit optimum with a double-support phase is left out; a wheel also gets the point
    mass's hybrid optimum with the wheel idling."""
    import dataclasses

    from ernie_rws.solve import hybrid_config
    from ernie_rws.studies.limits import HybridSeeds, step_config

    calls = []

    def solve(config, seed=None):
        calls.append((config.step_length, None if seed is None else seed.config.step_length))
        result = make_result(config)
        if config.step_length == 1.5:  # loads the swing foot mid-step: double support
            lam = result.lam.copy()
            lam[1:-1, result.contact_names.index("right_foot_z")] = 50.0
            result = dataclasses.replace(result, lam=lam)
        return result

    store = ResultStore(tmp_path)
    source = ProblemConfig(robot="wheel", N=5, speed=None, added_mass=10.0)
    stored = make_result(step_config(source, 1.25))
    store.put(stored)
    judged = []

    def elastic(config, seed, label):  # the contact-implicit verdict before a solve away from the first trial
        judged.append((config.step_length, seed.config.step_length, label))
        return SimpleNamespace(feasible=config.step_length != 1.75, point=seed)

    seeds = HybridSeeds(source, store, solve, elastic)
    target = hybrid_config(source, 4)
    first = seeds(step_config(target, 1.0), None, None)
    assert [label.split(":")[0] for label, _ in first] == ["refined"] and calls == [(1.0, None)]
    nearest = (1.0, make_result(step_config(target, 1.0).replace(transcription="contact-implicit")))
    from_store = seeds(step_config(target, 1.25), nearest, None)
    assert [label.split(":")[0] for label, _ in from_store] == ["nearest", "refined"] and len(calls) == 1
    assert from_store[1][1].config.key() == stored.config.key()
    pm = make_result(ProblemConfig(robot="point-mass", N=9, speed=None, added_mass=10.0, step_length=1.5))
    pm = dataclasses.replace(pm, q=pm.q[:, :7], v=pm.v[:, :7], u=pm.u[:, :4], coordinate_names=pm.coordinate_names[:7],
                             actuator_names=pm.actuator_names[:4])
    double = seeds(step_config(target, 1.5), nearest, pm)
    assert calls[-1] == (1.5, 1.25)  # solved from the elastic optimum of the nearest contact-implicit optimum known
    assert judged == [(1.5, 1.25, "nearest:1.25")]
    assert [label.split(":")[0] for label, _ in double] == ["nearest", "idle-wheel"]  # the double-support optimum left out
    assert double[1][1].coordinate_names[-1] == "wheel" and np.all(double[1][1].u[:, -1] == 0.0)
    refused = seeds(step_config(target, 1.75), nearest, None)  # the elastic verdict refuses it: no solve
    assert [label.split(":")[0] for label, _ in refused] == ["nearest"] and calls[-1] == (1.5, 1.25)
    resumed = HybridSeeds(source, ResultStore(tmp_path / "other"), solve, elastic)  # nothing known: the anchor first
    resumed(step_config(target, 1.5), nearest, None)
    assert calls[-2:] == [(1.0, None), (1.5, 1.0)]


def test_a_real_hybrid_bisection_decides_each_trial_by_the_elastic_verdict_and_replays_from_the_store(tmp_path):
    """The point mass on the hybrid transcription (N_h 10, from the fast grid's contact-implicit template),
    bracket [1, 1.25] to 0.25: d_s/l 1 is solved (seeded by the contact-implicit optimum there); a trial refused
    is refused by every seed's converged elastic optimum above tolerance; the solved trials' optima are hybrid
    gaits within the constraints; the bisection replays from the store with nothing solved."""
    from ernie_rws.solve.elastic import VIOLATION_TOL
    from ernie_rws.studies.limits import INFEASIBLE, SOLVED, LimitCase, LimitPlan, run_hybrid_limits
    from ernie_rws.studies.paper import point_mass

    plan = LimitPlan((LimitCase(point_mass(10.0, speed=None, N=20)),), 1.0, 1.25, 0.25, ())
    (lim,) = run_hybrid_limits(plan, tmp_path, 10)
    assert lim.trials[0].step == 1.0 and lim.trials[0].verdict == SOLVED and lim.settled
    assert lim.trials[0].seeds[0].startswith("elastic|refined:trapezoid:")
    for t in lim.trials:
        assert t.verdict in (SOLVED, INFEASIBLE)
        if t.verdict == INFEASIBLE:
            assert t.elastic and all(conv and v > VIOLATION_TOL for _, v, conv, _ in t.elastic)
        else:
            result = ResultStore(tmp_path).get(lim.trial_config(t.step))
            assert result.config.transcription == "hybrid" and result.success and result.max_constraint_violation < 1e-6
    (again,) = run_hybrid_limits(plan, tmp_path, 10, solve=None)
    assert (again.last_feasible, again.first_infeasible, again.complete) == (lim.last_feasible, lim.first_infeasible, True)
    # benchmarks/limits.py's section of it: the bracket, and at a refused step the groups left violated
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import limits as bench

    row = next(line for line in bench.hybrid_section(ResultStore(tmp_path), [again], 10).splitlines()
               if line.startswith(f"| {lim.label}"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == f"{lim.last_feasible:.4g}"
    if lim.first_infeasible is not None:
        assert cells[2] == f"{lim.first_infeasible:.4g}" and cells[8] != "-"


class RuleElastic(ThresholdElastic):
    """The elastic verdict of two templates with the same constraints: under w_i = v_i every seed's elastic
    optimum meets them up to d_s/l 1.63; under the trapezoid rule only a sibling's gait finds that, the other
    seeds end in elastic local optima above tolerance beyond 1.3 (the disagreeing bisections of issue 20)."""

    def __call__(self, config, seed=None, label="built-in"):
        from ernie_rws.solve.elastic import ElasticVerdict

        self.calls.setdefault((config.rate_rule, config.step_length), []).append(label)
        reach = 1.63 if config.rate_rule == "backward-euler" or label.startswith("sibling") else 1.3
        ok = config.step_length <= reach
        return ElasticVerdict(config, label, 1e-7 if ok else 0.3, "Solve_Succeeded", 50, 0.1,
                              () if ok else (("fixed step length", 0.3),), cpu_seconds=0.1)


def test_a_refusal_a_siblings_gait_contradicts_is_re_examined_so_one_robots_bisections_agree(tmp_path):
    """eta_neg and the rate rule enter only the energy: the trapezoid and the w_i = v_i point mass share one
    feasible set. The trapezoid bisection, run first, refuses beyond 1.3 from its own seeds; once the w_i = v_i
    bisection has walked 1.63, run_limits re-examines those refusals from its gaits (the stored attempts kept),
    and both bisections end on the same bracket. A re-run solves nothing; without pooling the refusals stand."""
    from ernie_rws.studies.limits import INFEASIBLE, SOLVED, LimitCase, LimitPlan, run_limits, same_constraints, siblings_of

    trap, be = _template(rate_rule="trapezoid"), _template(rate_rule="backward-euler")
    assert same_constraints(trap, be) and be in siblings_of(trap) and not same_constraints(trap, trap)
    assert not same_constraints(trap, trap.replace(N=6)) and not same_constraints(trap, trap.replace(robot="wheel"))
    plan = LimitPlan((LimitCase(trap), LimitCase(be)), 1.0, 2.0, 0.05)
    alone = run_limits(plan, tmp_path / "alone", solve=CountingSolve(2.0), elastic=RuleElastic(0.0), pool=False)
    assert alone[0].last_feasible <= 1.3 < alone[0].first_infeasible and alone[1].last_feasible <= 1.63 < alone[1].first_infeasible

    store = ResultStore(tmp_path / "pooled")
    elastic = RuleElastic(0.0)
    first_pass = feasibility_limit(trap, 1.0, 2.0, tol=0.05, store=store, solve=CountingSolve(2.0), elastic=elastic,
                                   siblings=siblings_of(trap))
    refused = [t.step for t in first_pass.trials if t.verdict == INFEASIBLE]
    before = {s: store.record(first_pass.trial_config(s))["attempts"] for s in refused}
    lims = run_limits(plan, store, solve=CountingSolve(2.0), elastic=elastic)
    assert lims[0].reexamined and set(lims[0].reexamined) <= set(refused)  # every pass's re-examinations reported
    assert (lims[0].last_feasible, lims[0].first_infeasible) == (lims[1].last_feasible, lims[1].first_infeasible)
    assert lims[0].last_feasible <= 1.63 < lims[0].first_infeasible and lims[0].settled
    on_path = [s for s in refused if lims[0].trial_at(s) is not None]  # the others are off the new bisection's path
    assert any(s <= lims[1].last_feasible for s in on_path)
    for s in on_path:
        t = lims[0].trial_at(s)
        attempts = store.record(first_pass.trial_config(s))["attempts"]
        assert attempts[:len(before[s])] == before[s]  # the refusal's attempts kept, the sibling's after them
        contradicted = s <= lims[1].last_feasible  # the w_i = v_i bisection walked this step or a longer one
        assert any(str(a["seed"]).startswith("elastic|sibling:") for a in attempts[len(before[s]):]) == contradicted
        assert t.verdict == (SOLVED if contradicted else INFEASIBLE)
    calls = sum(len(v) for v in elastic.calls.values())
    again = run_limits(plan, store, solve=CountingSolve(2.0), elastic=elastic)
    assert sum(len(v) for v in elastic.calls.values()) == calls and not any(lim.reexamined for lim in again)
    assert [(t.step, t.verdict) for t in again[0].trials] == [(t.step, t.verdict) for t in lims[0].trials]
