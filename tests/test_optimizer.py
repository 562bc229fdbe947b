"""The gait optimiser: the seeded cases converge, and the optimum passes an independent check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ernie_rws.model import GRAVITY, LEG_LENGTH
from ernie_rws.verify.recheck import check_gait

from conftest import solved
from problems import CASES, PAPER_N, case

# Tolerances of the independent check, in each constraint's units. IPOPT's constraint tolerance is
# 1e-8 on scaled constraints; the complementarity relaxation ends at 0.9e-6; bound multipliers may
# push variables by IPOPT's bound_relax_factor (1e-8 relative, on scaled variables).
EXACT = 1e-7  # [m, rad, N, N m s] equalities and bounds
COMPLEMENTARITY = 1e-6  # [N m], [N m / s]: the final residual of PROBLEM.md
# IPOPT relaxes variable bounds by bound_relax_factor = 1e-8 on the *scaled* variables: contact forces
# are scaled by 100 N and torques by 10 N m (|bound| 4), so their bounds hold to 1e-6 N and 4e-7 N m
SCALED_BOUND = 1e-6
SCALED_BOUND_KEYS = {"eq5_normal_force", "eq5_knee_stop_torque", "torque"}


@pytest.mark.parametrize("name", list(CASES))
def test_seeded_case_converges_from_builtin_seed(name):
    """Every seeded case of the issue converges from the built-in seed to a residual <= 1e-6."""
    r = solved(name)
    assert r.success, f"{name}: {r.status}"
    assert r.status == "Solve_Succeeded"
    assert r.is_optimal()
    assert r.complementarity_residual <= 1e-6
    assert r.max_constraint_violation < 1e-6, r.violations
    assert 0.0 < r.cost_of_transport < 1.0


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_seeded_case_converges_on_the_papers_grid(name):
    """On the paper's N = 60 grid every seeded case converges from the built-in seed, and passes the independent check."""
    r = solved(name, PAPER_N)
    assert r.is_optimal(), f"{name}: {r.status}"
    assert r.complementarity_residual <= 1e-6
    _assert_passes_independent_check(name, r)


def _assert_passes_independent_check(name, result):
    report = check_gait(result)
    complementarity = {k for k in report if k.startswith(("eq9", "eq10"))}
    for key, value in report.items():
        tol = COMPLEMENTARITY if key in complementarity else SCALED_BOUND if key in SCALED_BOUND_KEYS else EXACT
        assert value <= tol, f"{name}: {key} violated by {value:.3g} (tolerance {tol:g})"


@pytest.mark.parametrize("name", ["base", "point_mass", "wheel", "wheel_optimal", "point_mass_straight_knee_no_clearance"])
def test_independent_check_of_the_optimum(name):
    """With numeric Pinocchio and numpy only, the optimum satisfies eqs. (3)-(11), Table I and periodicity."""
    _assert_passes_independent_check(name, solved(name))


def test_fixed_speed_is_met(wheel_gait):
    """v* = d_s / (T sqrt(g l)) equals the requested 0.18."""
    T = (wheel_gait.N - 1) * wheel_gait.h
    assert wheel_gait.step_length / (T * math.sqrt(GRAVITY * LEG_LENGTH)) == pytest.approx(0.18, abs=1e-9)
    assert wheel_gait.speed == pytest.approx(0.18, abs=1e-9)


def test_stance_foot_sticks_and_swing_foot_clears(wheel_gait):
    """Leg 1 stays put on the ground through the step; leg 2 lifts over the clearance parabola."""
    from ernie_rws.model import build_model
    from ernie_rws.robot import load_description

    robot = build_model(load_description(wheel_gait.urdf))
    feet = np.array([robot.foot_positions(q) for q in wheel_gait.q])
    stance = feet[1:, 0]
    assert np.ptp(stance[:, 0]) < 1e-5 and np.abs(stance[:, 1]).max() < 1e-5
    swing_height = feet[:, 1, 1]
    assert swing_height[wheel_gait.N // 2] >= 0.1 - 1e-7  # C_max at mid-step (k = 2 clips the parabola)
    lz_swing = wheel_gait.lam[1:-1, wheel_gait.contact_names.index("right_foot_z")]
    assert lz_swing.max() < 1e-4  # no force on a foot in the air


def test_minimum_knee_flexion_binds_on_the_stance_knee(point_mass_gait):
    """K_flex = 15 deg holds at every waypoint on both knees."""
    knees = point_mass_gait.q[:, [point_mass_gait.coordinate_names.index(n) for n in ("left_knee", "right_knee")]]
    assert knees.min() >= math.radians(15.0) - 1e-7


def test_straight_knee_gait_uses_the_hardstop():
    """With K_flex = 0 the stance knee locks at the hardstop: flexion 0 with a positive stop torque."""
    r = solved("point_mass_straight_knee_no_clearance")
    knee = r.q[:, r.coordinate_names.index("left_knee")]
    stop = r.lam[:, r.contact_names.index("left_knee_stop")]
    locked = knee < 1e-4
    assert locked.sum() >= 5, "the stance knee never reaches the hardstop"
    assert stop[locked].max() > 0.1  # [N m] the stop carries load where the knee is locked
    assert np.all(stop[~locked] < 1e-2)  # and only there (complementarity: flexion * lam_k <= 1e-6)


def test_optimal_gait_is_no_worse_than_fixed_speed():
    """Freeing speed and step length cannot raise the optimum (up to local optima, 1 %)."""
    free, fixed = solved("point_mass_optimal"), solved("point_mass")
    assert free.cost_of_transport <= fixed.cost_of_transport * 1.01


def test_warm_start_from_neighbouring_speed_converges(point_mass_gait):
    """A gait at v* = 0.20 seeded from the v* = 0.18 optimum converges, recording its seed."""
    from ernie_rws.solve import solve_gait

    cfg = case("point_mass").replace(speed=0.20)
    r = solve_gait(cfg, seed=point_mass_gait)
    assert r.is_optimal(), r.status
    assert r.seed.startswith("result:")
    assert r.speed == pytest.approx(0.20, abs=1e-9)


def test_warm_start_across_wheel_mass(wheel_gait):
    """A 5 kg wheel gait seeded from the 10 kg one converges."""
    from ernie_rws.solve import solve_gait

    r = solve_gait(case("wheel").replace(added_mass=5.0), seed=wheel_gait)
    assert r.is_optimal(), r.status
    assert r.total_mass == pytest.approx(23.6)


def test_unconverged_solve_is_reported_as_such():
    """An iteration cap that IPOPT cannot meet gives success=False and a status, never an optimum."""
    from ernie_rws.errors import SolveError
    from ernie_rws.solve import solve_gait

    cfg = case("base").replace(ipopt=(("max_iter", 3),))
    r = solve_gait(cfg)
    assert not r.success and not r.is_optimal()
    assert "Maximum_Iterations" in r.status
    assert r.q.shape == (cfg.N, 7)  # the last iterate is kept
    with pytest.raises(SolveError) as info:
        solve_gait(cfg, raise_on_failure=True)
    assert info.value.result is not None and not info.value.result.success


def test_stage_cpu_time_cap_ends_a_solve_as_not_converged():
    """Every IPOPT stage carries the CPU-time cap and the wall-time hang guard (a configuration's own
    limit wins); a capped solve is a failure, its last iterate kept."""
    from ernie_rws.solve import solver as _solve
    from ernie_rws.transcription.base import StageKind

    for extra in _solve.STAGE_OPTIONS.values():
        opts = _solve._ipopt_options(case("base"), **extra)
        assert opts["ipopt.max_cpu_time"] == _solve.STAGE_CPU_TIME
        assert opts["ipopt.max_wall_time"] == _solve.STAGE_WALL_TIME > _solve.STAGE_CPU_TIME
    cfg = case("base").replace(ipopt=(("max_cpu_time", 0.05),))
    assert _solve._ipopt_options(cfg, **_solve.STAGE_OPTIONS[StageKind.COLD])["ipopt.max_cpu_time"] == 0.05
    r = _solve.solve_gait(cfg)
    assert not r.success and not r.is_optimal()
    assert "CpuTime" in r.status, r.status
    assert r.q.shape == (cfg.N, 7)  # the last iterate is kept


def test_wheel_can_always_match_its_point_mass(point_mass_gait):
    """Seeded with the point-mass optimum and an idle wheel, the wheel biped costs no more than the point mass."""
    from ernie_rws.solve import solve_gait
    from ernie_rws.studies.seed_labels import idle_wheel_seed

    cfg = case("wheel")
    seed = idle_wheel_seed(point_mass_gait, cfg)
    assert np.all(seed.u[:, -1] == 0.0)
    r = solve_gait(cfg, seed=seed)
    assert r.is_optimal(), r.status
    assert r.cost_of_transport <= point_mass_gait.cost_of_transport * (1 + 1e-4)
    seed.start = "feasible"  # it satisfies the wheel's constraints as it is: straight to the final relaxation
    f = solve_gait(cfg, seed=seed)
    assert f.is_optimal(), f.status
    assert f.cost_of_transport <= point_mass_gait.cost_of_transport * (1 + 1e-5)
    assert [s["eps"] for s in f.stages] == [cfg.complementarity_tol * 0.9]  # one stage, the final one
