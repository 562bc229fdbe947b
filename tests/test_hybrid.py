"""The hybrid transcription: a collocated single-support phase and a rigid impact, seeded from a
contact-implicit optimum (refine_gait), and checked by forward integration with numeric Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest

from ernie_rws import codegen
from ernie_rws.errors import ConfigError
from ernie_rws.model import build_model
from ernie_rws.robot import load_description
from ernie_rws.solve import hybrid_config, refine_gait
from ernie_rws.transcription.constraints import clearance
from ernie_rws.verify.integrate import _Plant, integrate_gait

N_H = 10  # the smallest grid that shows each property here


@pytest.fixture(scope="module")
def refined(point_mass_gait):
    """The N = 20 point-mass optimum at v* 0.18 (conftest) refined on 10 Hermite-Simpson intervals."""
    return refine_gait(point_mass_gait, N_H)


@pytest.fixture(scope="module")
def plant(refined):
    return _Plant(build_model(load_description(refined.urdf)))


def test_refined_gait_converges_and_meets_every_constraint(refined, point_mass_gait):
    """IPOPT converges, every constraint group holds to 1e-7, the speed is the source's, and the file
    records the transcription."""
    assert refined.is_optimal(), refined.status
    assert refined.config.transcription == "hybrid" and refined.config.N == N_H and refined.N == 2 * N_H + 1
    assert refined.max_constraint_violation < 1e-7, {k: v for k, v in refined.violations.items() if v >= 1e-7}
    assert refined.speed == pytest.approx(point_mass_gait.speed, abs=1e-9)
    assert refined.seed.startswith("refined:contact-implicit:")


def test_duration_bounds_are_the_sources(point_mass_gait):
    """The half step's duration keeps the source's bounds (N - 1) [h_min, h_max], spread over N_h intervals."""
    cfg = hybrid_config(point_mass_gait.config, N_H)
    src = point_mass_gait.config
    assert N_H * cfg.h_min == pytest.approx((src.N - 1) * src.h_min)
    assert N_H * cfg.h_max == pytest.approx((src.N - 1) * src.h_max)


def test_swing_foot_clears_and_lands_and_stance_force_is_in_the_cone(refined, plant):
    """Numeric Pinocchio: the swing foot keeps the clearance parabola (11) at every point and lands at
    z = 0; the stance force is in the friction cone with at least lambda_min."""
    cfg = refined.config
    swing = np.array([plant.foot(q, 1) for q in refined.q])
    s = refined.t / refined.duration
    assert np.all(swing[:, 1] >= clearance(s, cfg.clearance_max, cfg.clearance_scale) - 1e-7)
    assert abs(swing[-1, 1]) < 1e-7
    lx, lz = refined.lam[:, 0], refined.lam[:, 1]
    assert np.all(lz >= cfg.lambda_min - 1e-6) and np.all(np.abs(lx) <= cfg.mu * lz + 1e-6)
    assert np.all(refined.lam[:, 2:] == 0.0)  # no force on the swing foot, no knee stop


def test_impact_is_the_rigid_plastic_map_and_the_old_stance_foot_lifts(refined, plant):
    """The plan's velocity after touchdown equals numeric Pinocchio's rigid, perfectly plastic impact map
    of its pre-impact state; the impulse is in the cone and pushes up; the old stance foot leaves the ground."""
    v_plus = plant.impact(refined.q[-1], refined.v[-1])
    np.testing.assert_allclose(refined.impact["v_plus"], v_plus, atol=1e-7)
    Lx, Lz = refined.impact["impulse"]
    assert Lz > 0.0 and abs(Lx) <= refined.config.mu * Lz + 1e-9
    _, J1, _, _ = plant._kinematics(refined.q[-1], v_plus, 0)
    assert (J1 @ v_plus)[1] >= -1e-8  # [m/s] old stance foot's vertical velocity after the impact


def test_torques_integrated_over_each_interval_return_the_plan(refined, point_mass_gait):
    """Each interval's torques, integrated from the plan's state at its start, return the plan's next knot:
    on the coarse N_h = 10 grid to 1e-2 rad and 2e-2 rad/s (measured 2.0e-3 rad and 9.7e-3 rad/s), but for the
    first two intervals and the last two, where the impact's transients are (measured up to 2.2e-2 rad and
    0.33 rad/s there: a uniform grid does not resolve them; with the foot pinned at every point the optimum's
    touchdown transient reaches into the second-to-last interval, 2.1e-2 rad/s); and at least 5x closer than the
    contact-implicit optimum it was refined from (N = 20 backward-Euler intervals, measured 0.23 rad/s)."""
    check = integrate_gait(refined)
    assert check.interval_q_errors[2:-2].max() < 1e-2, check.interval_q_errors
    assert check.interval_v_errors[2:-2].max() < 2e-2, check.interval_v_errors
    source = integrate_gait(point_mass_gait)
    assert check.interval_v_errors[2:-2].max() < source.interval_v_errors[2:-2].max() / 5
    assert check.stance_drift < 1e-9  # the integrator's own pin holds


def test_a_distorted_plan_fails_the_integration_check(refined):
    """Scaling the torques by 0.8 makes the local integration error several times the true plan's."""
    from dataclasses import replace

    true = integrate_gait(refined).interval_v_errors[2:-1].max()
    wrong = integrate_gait(replace(refined, u=0.8 * refined.u)).interval_v_errors[2:-1].max()
    assert wrong > 5 * true


@pytest.mark.parametrize("field, value", [("knee_flex", 0.0), ("energy", "blend")])
def test_what_the_hybrid_transcription_does_not_model_is_refused(point_mass_gait, field, value):
    """A straight-knee (hardstop) gait and the eta blend are refused, naming the field."""
    from ernie_rws.solve import build_solver

    cfg = hybrid_config(point_mass_gait.config, N_H, **{field: value})
    with pytest.raises(ConfigError, match=field):
        build_solver(cfg)


def test_hybrid_gait_file_round_trip(refined, tmp_path):
    """A hybrid gait file keeps its transcription, its 2 N + 1 points and its impact."""
    from ernie_rws.result import load_gait, save_gait

    back = load_gait(save_gait(refined, tmp_path / "h.npz"))
    assert back.config == refined.config and back.N == refined.N
    for k in ("v_plus", "impulse", "a"):
        np.testing.assert_array_equal(back.impact[k], refined.impact[k])
    assert back.cost_of_transport == refined.cost_of_transport


def test_cli_optimize_hybrid_refines_a_seed_and_says_so(point_mass_gait, tmp_path, capsys):
    """`ernie-rws optimize --transcription hybrid --seed GAIT` refines the seed and prints a hybrid summary."""
    import json

    from ernie_rws.cli import main
    from ernie_rws.result import load_gait, save_gait

    seed = save_gait(point_mass_gait, tmp_path / "pm.npz")
    out = tmp_path / "hyb.npz"
    code = main(["optimize", "--robot", "point-mass", "--speed", "0.18", "-N", "20", "--transcription", "hybrid",
                 "--intervals", str(N_H), "--seed", str(seed), "--out", str(out), "--json"])
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(lines[-1])
    assert code == 0 and summary["transcription"] == "hybrid" and summary["success"] is True
    assert "Hermite-Simpson" in "\n".join(lines)
    assert load_gait(out).config.transcription == "hybrid"


def test_plan_inconsistency_is_small_for_a_hybrid_plan_and_grows_with_a_distorted_path(refined):
    """u_ID along the plan's path (continuous-time inverse dynamics, stance pinned) is within 8 % of the
    hybrid plan's torques in mid-stance (measured 4.8 % at N_h = 10, 0.5 % at N_h = 20); bending the hips' path by 0.05 rad
    makes it several times larger."""
    from dataclasses import replace

    from ernie_rws.verify.integrate import plan_inconsistency

    true = plan_inconsistency(refined, samples=100)
    q = refined.q.copy()
    s = refined.t / refined.duration
    for name in ("left_hip", "right_hip"):
        q[:, refined.coordinate_names.index(name)] += 0.05 * np.sin(np.pi * s)
    bent = plan_inconsistency(replace(refined, q=q), samples=100)
    assert true["inconsistency"] < 0.08
    assert bent["inconsistency"] > 5 * true["inconsistency"]


@pytest.mark.slow
def test_a_refined_gait_walks_in_mujoco_near_its_plan():
    """The paper-grid point-mass optimum at v* 0.18 refined on 20 intervals walks 10 half steps in MuJoCo
    under the existing controller: simulated c_et within 8 % of its plan (measured +4.8 % over 30 half
    steps) and mid-stance feedback within 5 % of the feedforward (measured 0.027), where the
    contact-implicit optimum it came from needs 5x more (measured 0.27) and costs 44 % above its plan."""
    from ernie_rws.simulate.measure import simulate_gait

    from conftest import solved
    from problems import PAPER_N

    source = solved("point_mass", PAPER_N)
    hybrid = refine_gait(source, 20)
    assert hybrid.is_optimal(), hybrid.status
    m, _, _ = simulate_gait(hybrid, 10)
    c, _, _ = simulate_gait(source, 10)
    assert not m.fell and m.half_steps_walked == 10
    assert abs(m.cost_of_transport_sim / hybrid.cost_of_transport - 1) < 0.08
    assert m.feedback_effort_mid_stance < 0.05
    assert c.feedback_effort_mid_stance > 5 * m.feedback_effort_mid_stance


@pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler on this machine")
def test_a_hybrid_solver_whose_library_is_cached_is_restored_without_its_graph_and_solves_alike(point_mass_gait, monkeypatch,
                                                                                               tmp_path):
    """A new process's hybrid solver (the in-process cache cleared) finds its library and its transcription in the
    cache, builds no graph, and solves from the same seed to the same iterates as the solver that compiled it."""
    from ernie_rws.solve import solver as refine

    monkeypatch.setenv("ERNIE_RWS_CACHE", str(tmp_path))
    monkeypatch.setenv("ERNIE_RWS_COMPILE", "wait")
    monkeypatch.setattr(refine, "_SOLVERS", {})
    cfg = hybrid_config(point_mass_gait.config, 4)
    built = refine.build_solver(cfg)
    assert built.library is not None and built.numeric.nlp is not None
    first = refine.solve_hybrid(cfg, point_mass_gait)
    monkeypatch.setattr(refine, "_SOLVERS", {})
    restored = refine.build_solver(cfg)
    assert restored.library == built.library and restored.numeric.nlp is None
    again = refine.solve_hybrid(cfg, point_mass_gait)
    assert again.iterations == first.iterations and again.status == first.status
    np.testing.assert_array_equal(again.q, first.q)
    assert again.cost_of_transport == first.cost_of_transport and again.violations == first.violations
    assert restored.transcription.nlp is not None  # the graph, when asked for


def test_the_stance_foot_is_pinned_at_position_and_velocity_level_at_every_point(refined):
    """At every collocation point of the N_h = 10 optimum (numeric Pinocchio) the stance foot stays within 1e-6 m of
    where it stood at the first point and moves at most 1e-5 m/s; the pin's slacks relax q' = v by at most 1e-3 m over
    any interval; and the acceleration level, imposed at the first point, holds there to 1e-6 m/s^2."""
    from ernie_rws.verify import stance_pin

    pin = stance_pin(refined)
    assert len(pin["drift"]) == len(pin["speed"]) == refined.N == 2 * N_H + 1
    assert pin["drift"].max() <= 1e-6, pin["drift"]
    assert pin["speed"].max() <= 1e-5, pin["speed"]
    assert len(pin["relaxation"]) == N_H and pin["relaxation"].max() <= 1e-3, pin["relaxation"]
    assert pin["acceleration"][0] <= 1e-6


def test_the_pin_check_finds_a_sliding_foot(refined):
    """The check is not vacuous: the same plan with its stance foot moved 1 mm forward at the last point (x_h shifted)
    reads as a 1 mm drift there."""
    import dataclasses

    from ernie_rws.verify import stance_pin

    q = refined.q.copy()
    q[-1, refined.coordinate_names.index("x_h")] += 1e-3
    drift = stance_pin(dataclasses.replace(refined, q=q))["drift"]
    assert drift[-1] == pytest.approx(1e-3, rel=1e-6) and drift[:-1].max() <= 1e-6


def test_solve_gait_dispatches_a_hybrid_configuration_to_the_hybrid_transcription(refined, point_mass_gait):
    """The one solver: ``solve_gait`` given the hybrid configuration and the gait to start from solves the hybrid NLP
    (2 N_h + 1 points, the same optimum as refine_gait to 1e-9); without a gait it refuses, naming the seed."""
    from ernie_rws.solve import hybrid_config, solve_gait

    cfg = hybrid_config(point_mass_gait.config, N_H)
    result = solve_gait(cfg, point_mass_gait)
    assert result.config.transcription == "hybrid" and result.N == 2 * N_H + 1 and result.impact is not None
    assert result.cost_of_transport == pytest.approx(refined.cost_of_transport, abs=1e-9)
    with pytest.raises(ConfigError, match="seed"):
        solve_gait(cfg)


def test_the_clearance_between_the_points_is_measured_and_finds_a_higher_curve(refined):
    """verify.clearance_between_points: at the points the swing foot keeps the curve (11) to 1e-7 m; along the collocation
    polynomial between them it may dip below it near the phase's start, where c(s) rises at 4 k C_max per unit s, by
    at most a few mm on this coarse grid (measured 3.6 mm at N_h 20 on the optimal gait); the check is not vacuous: the
    same gait against a curve twice as high reads as centimetres below it."""
    import dataclasses

    from ernie_rws.verify import clearance_between_points

    check = clearance_between_points(refined)
    assert check["min_gap_at_points"] >= -1e-7 and -1e-2 < check["min_gap"] <= check["min_gap_at_points"] + 1e-12
    higher = dataclasses.replace(refined, config=refined.config.replace(clearance_max=2 * refined.config.clearance_max))
    assert clearance_between_points(higher)["min_gap"] < -1e-2
