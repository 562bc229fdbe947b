"""The hybrid transcription's double-support phase (``ProblemConfig.double_support``): after the touchdown both feet
pinned, both forces in their cones with at least lambda_min, the trailing foot's lift-off at its end. Checked against
numeric Pinocchio (``verify.double_support_check``), which shares no code with the NLP."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ernie_rws.config import ProblemConfig
from ernie_rws.errors import ConfigError
from ernie_rws.result import load_gait, save_gait
from ernie_rws.solve import build_solver, refine_gait, source_double_support
from ernie_rws.solve.solver import DOUBLE_SUPPORT_INTERVALS
from ernie_rws.transcription.energy import motor_constants, motor_power
from ernie_rws.transcription.hybrid import simpson_weights, touchdown_split
from ernie_rws.verify import double_support_check, integrate_gait, single_support_points, stance_pin

N_H, N_D = 8, 2  # the smallest grid that shows each property here


@pytest.fixture(scope="module")
def both(point_mass_gait):
    """The N = 20 point-mass optimum at v* 0.18 (conftest) refined with and without a double-support phase."""
    return refine_gait(point_mass_gait, N_H, double_support=N_D), refine_gait(point_mass_gait, N_H, double_support=0)


@pytest.fixture(scope="module")
def gait(both):
    return both[0]


def test_the_double_support_optimum_converges_with_both_phases(gait, point_mass_gait):
    """IPOPT converges, every constraint group holds to 1e-7, the points are both phases', the speed is the source's, and
    the double-support phase starts at the touchdown's instant (its first point the single-support phase's last q)."""
    assert gait.is_optimal(), gait.status
    assert gait.max_constraint_violation < 1e-7, {k: v for k, v in gait.violations.items() if v >= 1e-7}
    n = single_support_points(gait)
    assert n == 2 * N_H + 1 and gait.N == n + 2 * N_D + 1
    assert gait.speed == pytest.approx(point_mass_gait.speed, abs=1e-9)
    assert gait.t[n] == gait.t[n - 1] and np.array_equal(gait.q[n], gait.q[n - 1])
    np.testing.assert_allclose(gait.v[n], gait.impact["v_plus"], atol=1e-9)
    assert np.all(np.diff(gait.t) >= 0.0)


def test_both_feet_are_pinned_and_loaded_in_double_support(gait):
    """Numeric Pinocchio: both feet stay within 1e-6 m of where they stood at the touchdown and move at most 1e-5 m/s at
    every double-support point; both normal forces are at least lambda_min in the plan and in the cone; the pinned
    dynamics at the plan's states and torques load both feet (no foot pulls on the ground); the swing foot carries no
    force in single support."""
    check, cfg, n = double_support_check(gait), gait.config, single_support_points(gait)
    assert check["drift"].max() <= 1e-6 and check["speed"].max() <= 1e-5, (check["drift"], check["speed"])
    lam = gait.lam[n:]
    names = gait.contact_names
    for foot in ("left", "right"):
        lx, lz = lam[:, names.index(f"{foot}_foot_x")], lam[:, names.index(f"{foot}_foot_z")]
        assert np.all(lz >= cfg.lambda_min - 1e-6) and np.all(np.abs(lx) <= cfg.mu * lz + 1e-6)
    assert check["normal_force"].min() > 0.0, check["normal_force"]
    assert np.all(gait.lam[:n, names.index("right_foot_z")] == 0.0)
    assert stance_pin(gait)["drift"].max() <= 1e-6  # the stance foot stays through both phases


def test_the_touchdown_into_double_support_is_the_rigid_map_with_both_feet_at_rest(gait):
    """The plan's v+ is numeric Pinocchio's perfectly plastic impact with both feet at rest after it; both impulses push
    up inside the cone."""
    check = double_support_check(gait)
    assert check["v_plus_error"] < 1e-7
    mu = gait.config.mu
    for Lx, Lz in (gait.impact["impulse"], gait.impact["stance_impulse"]):
        assert Lz >= -1e-7 and abs(Lx) <= mu * Lz + 1e-7  # to the constraints' 1e-7, as above


def test_the_trailing_foot_lifts_off_at_the_end_of_double_support(gait):
    """At the next single-support phase's first point the trailing foot (leg 2 after the swap) is on the ground at rest,
    and the single-support dynamics with the plan's torques accelerate it upward (numeric Pinocchio)."""
    check = double_support_check(gait)
    assert check["liftoff_acceleration"] >= -1e-6, check["liftoff_acceleration"]


def test_double_support_torques_integrated_over_each_interval_return_the_plan(gait):
    """Each double-support interval's torques, integrated with both feet pinned from the plan's state at its start, return
    its next knot (measured 1.2e-4 rad and 1.5e-3 rad/s at N_d = 2 on the optimal gait); a plan with its torques scaled by
    0.8 does not."""
    check = double_support_check(gait)
    assert check["interval_q_errors"].max() < 2e-3 and check["interval_v_errors"].max() < 2e-2, check
    n = single_support_points(gait)
    u = gait.u.copy()
    u[n:] *= 0.8
    wrong = double_support_check(dataclasses.replace(gait, u=u))
    assert wrong["interval_v_errors"].max() > 5 * check["interval_v_errors"].max()


def test_the_energy_is_simpsons_rule_over_both_phases(gait):
    """E recomputed from the file's points with eq. (12)-(13) on each phase's own interval: equal to 1e-9 J; the
    double-support phase's share is counted."""
    cfg, n = gait.config, single_support_points(gait)
    from ernie_rws.model import build_model
    from ernie_rws.robot import load_description

    robot = build_model(load_description(gait.urdf))
    m = motor_constants(cfg, robot)
    power = motor_power(gait.u, gait.v @ robot.B, m.resistive, m.eta_pos, m.eta_neg, None).sum(axis=1)
    h, h_d = (gait.t[n - 1] - gait.t[0]) / N_H, (gait.t[-1] - gait.t[n]) / N_D
    single = h / 6 * simpson_weights(N_H, cfg.mesh_grading) @ power[:n]
    double = h_d / 6 * simpson_weights(N_D) @ power[n:]
    assert gait.energy == pytest.approx(single + double, abs=1e-9)
    assert abs(double) > 1e-6


def test_the_sequence_is_chosen_by_cost_and_single_support_is_cheaper_here(both):
    """Measured: at v* 0.18 the point mass's double-support optimum (its phase at its shortest, N_d h_min) costs more
    than the single-support one; a study keeps the cheaper. This fails if the double-support phase came for free."""
    double, single = both
    assert single.is_optimal() and double.is_optimal()
    assert double.cost_of_transport > single.cost_of_transport


def test_a_double_support_gait_file_round_trips_and_seeds_its_own_grid_exactly(gait, tmp_path):
    """The file keeps the phases; a solver of the same problem packs the gait to the decision vector it came from (a
    hybrid source of the same grid and phases is taken as it is)."""
    again = load_gait(save_gait(gait, tmp_path / "ds.npz"))
    assert single_support_points(again) == single_support_points(gait)
    np.testing.assert_array_equal(again.impact["stance_impulse"], gait.impact["stance_impulse"])
    solver = build_solver(gait.config)
    x = solver.numeric.pack_seed(solver.numeric.seed(again, gait.config))
    z = solver.numeric.unpack(x)
    np.testing.assert_allclose(z["q"], gait.q, atol=1e-12)
    assert z["h_double"] == pytest.approx((gait.t[-1] - gait.t[single_support_points(gait)]) / N_D, rel=1e-12)
    assert touchdown_split(again)[1] == single_support_points(gait)


def test_the_pin_check_finds_a_sliding_foot_in_double_support(gait):
    """The check is not vacuous: the touched-down foot moved 1 mm at the last point (the right knee bent a little) reads
    as a drift of about that size there."""
    q = gait.q.copy()
    q[-1, gait.coordinate_names.index("right_knee")] += 2e-3
    drift = double_support_check(dataclasses.replace(gait, q=q))["drift"]
    assert drift[-1] > 5e-4 and drift[:-1].max() <= 1e-6


def test_the_default_sequence_is_the_sources(point_mass_gait, gait):
    """A contact-implicit optimum that loads its swing foot before the touchdown gives a double-support phase of
    DOUBLE_SUPPORT_INTERVALS intervals; one that does not, none; a hybrid gait, its own."""
    assert source_double_support(point_mass_gait) == 0
    lam = point_mass_gait.lam.copy()
    lam[-4:-1, point_mass_gait.contact_names.index("right_foot_z")] = 50.0
    loaded = dataclasses.replace(point_mass_gait, lam=lam)
    assert source_double_support(loaded) == DOUBLE_SUPPORT_INTERVALS
    t_td, k = touchdown_split(loaded)
    assert k == point_mass_gait.N - 4 and t_td == pytest.approx(point_mass_gait.t[k] - point_mass_gait.h / 2 - point_mass_gait.t[0])
    assert source_double_support(gait) == N_D


@pytest.mark.parametrize("value", [-1, 1.5, True])
def test_a_bad_double_support_is_refused_naming_the_field(value):
    with pytest.raises(ConfigError, match="double_support"):
        ProblemConfig(transcription="hybrid", double_support=value)


def test_the_contact_implicit_transcription_refuses_a_double_support_phase_naming_the_field():
    """It finds its contact sequence itself: its check (run by build_transcription and the solver) refuses one."""
    from ernie_rws.transcription import transcription_class

    config = ProblemConfig(double_support=2)
    with pytest.raises(ConfigError, match="double_support"):
        transcription_class(config).check(config)


def test_the_contact_implicit_plan_of_the_single_support_phase_is_still_checked_alone(gait):
    """integrate_gait checks the single-support phase of a double-support gait and its touchdown into double support:
    the plan's v+ from the integrated state's impact map is finite and the stance foot holds."""
    check = integrate_gait(gait)
    assert np.isfinite(check.v_plus_error) and check.stance_drift < 1e-9
    assert check.interval_v_errors.shape == (N_H,)


def test_the_touchdown_and_work_checks_read_a_double_support_gait_by_its_phases(gait):
    """The energy lost at the touchdown is read at the single-support phase's end (v- there, v+ after), and the motors'
    net work over both phases by their own Simpson weights equals the plan's mechanical work recomputed phase by phase."""
    from ernie_rws.model import build_model
    from ernie_rws.robot import load_description
    from ernie_rws.verify import booked_work, touchdown_energy

    n = single_support_points(gait)
    lost = touchdown_energy(gait)
    assert lost["lost"] >= 0.0 and lost["before"] >= lost["after"] - 1e-9
    robot = build_model(load_description(gait.urdf))
    power = (gait.u * (gait.v @ robot.B)).sum(axis=1)
    h, h_d = (gait.t[n - 1] - gait.t[0]) / N_H, (gait.t[-1] - gait.t[n]) / N_D
    net = h / 6 * simpson_weights(N_H) @ power[:n] + h_d / 6 * simpson_weights(N_D) @ power[n:]
    assert booked_work(gait)["dynamics_net"] == pytest.approx(net, abs=1e-9)


@pytest.mark.slow
def test_at_a_long_step_on_the_papers_grid_double_support_converges_checks_out_and_costs_more():
    """The point mass at d_s/l 1.0 (N = 60 contact-implicit optimum, N_h = 20, N_d = 4): both sequences converge; the
    double-support optimum's feet hold, its touchdown is the two-foot rigid map, its intervals integrate to 2e-2 rad/s;
    and it costs more than the single-support optimum (measured 0.375 against 0.226)."""
    from ernie_rws.solve import solve_gait

    source = solve_gait(ProblemConfig(robot="point-mass", added_mass=10.0, speed=None, step_length=1.0), wait=True)
    single = refine_gait(source, 20, double_support=0, wait=True)
    double = refine_gait(source, 20, double_support=4, wait=True)
    assert single.is_optimal() and double.is_optimal(), (single.status, double.status)
    check = double_support_check(double)
    assert check["drift"].max() <= 1e-6 and check["speed"].max() <= 1e-5 and check["v_plus_error"] < 1e-7
    assert check["interval_v_errors"].max() < 2e-2 and check["liftoff_acceleration"] >= -1e-6
    assert double.cost_of_transport > single.cost_of_transport


def test_a_double_support_gait_seeds_a_single_support_problem_from_its_single_support_phase(gait):
    """Without a double-support phase wanted, a hybrid source's single-support phase is resampled alone: the seed's last
    point is the source's pre-impact state, not a state from its double-support phase."""
    from ernie_rws.transcription.hybrid import hybrid_seed

    config = gait.config.replace(double_support=0)
    n = single_support_points(gait)
    seed = hybrid_seed(gait, config, build_solver(config).numeric.robot)
    assert seed.q.shape[0] == 2 * N_H + 1
    assert seed.h == pytest.approx((gait.t[n - 1] - gait.t[0]) / N_H, rel=1e-12)  # its phase's duration, not the half step's
    np.testing.assert_allclose(seed.q, gait.q[:n], atol=1e-9)
    np.testing.assert_allclose(seed.v[-1], gait.v[n - 1], atol=1e-12)
