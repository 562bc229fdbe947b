"""The motors' rotor inertia (issue 20, item 6): J_rotor N_r^2 on each actuated joint, in the URDF, in Pinocchio's
model (``armature``), in the CasADi dynamics, in MuJoCo, and in d c_et / d N_r of the wheel's gear ratio."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from test_limits import F630DF5_DEFAULT_KEY

from ernie_rws.config import MOTOR_ROTOR_INERTIA, ProblemConfig
from ernie_rws.dynamics import build_dynamics
from ernie_rws.errors import ConfigError, RobotDescriptionError
from ernie_rws.model import model_of
from ernie_rws.robot import load_description, robot_description, with_motors
from ernie_rws.simulate.measure import simulate_gait
from ernie_rws.simulate.plant import build_mujoco
from ernie_rws.solve import refine_gait, solve_gait
from ernie_rws.studies.design.parametric import finite_difference, parametric_sensitivities, wheel_resistive_energy
from ernie_rws.verify.integrate import plan_inconsistency

from problems import case

LIMB_REDUCTION = 91.0  # robots/ernie.urdf


def _q(robot, seed=0):
    return np.random.default_rng(seed).normal(size=robot.nv) * 0.4


def test_each_rotor_adds_j_n_squared_to_its_joint_alone_as_pinocchio_computes_it():
    """M(q) with rotors = M(q) without + diag(J N_r^2) on the actuated joints (the wheel at its configured ratio), in the
    CasADi RNEA and in Pinocchio's own crba; the bias C v + G does not change (a rotor adds inertia, not weight)."""
    bare = ProblemConfig(robot="wheel", wheel_reduction=200.0)
    rotors = bare.replace(rotor_inertia=MOTOR_ROTOR_INERTIA)
    r0, r1 = model_of(bare), model_of(rotors)
    J = MOTOR_ROTOR_INERTIA
    expected = np.zeros(r1.nv)
    for name in r1.actuator_names:
        expected[r1.index(name)] = J * (200.0 if name == "wheel" else LIMB_REDUCTION) ** 2
    np.testing.assert_allclose(r1.model.armature, expected, rtol=1e-12)
    d0, d1 = build_dynamics(r0, "casadi-rnea"), build_dynamics(r1, "casadi-rnea")
    for seed in range(3):
        q = _q(r1, seed)
        v = np.random.default_rng(seed + 10).normal(size=r1.nv)
        M0, M1 = np.array(d0.mass_matrix(q)), np.array(d1.mass_matrix(q))
        np.testing.assert_allclose(M1 - M0, np.diag(expected), atol=1e-12)
        Mp = pin.crba(r1.model, r1.model.createData(), r1.to_pinocchio_q(q))
        np.testing.assert_allclose(M1, np.triu(Mp) + np.triu(Mp, 1).T, atol=1e-10)
        np.testing.assert_allclose(np.array(d1.bias(q, v)), np.array(d0.bias(q, v)), atol=1e-12)
    assert expected[r1.index("wheel")] == pytest.approx(0.568)  # 1.42e-5 * 200^2: five times a 10 kg wheel's m r^2


def test_mujoco_walks_the_same_armature_as_the_optimiser_plans_with():
    robot = model_of(ProblemConfig(robot="wheel", rotor_inertia=MOTOR_ROTOR_INERTIA))
    sim = build_mujoco(robot)
    np.testing.assert_allclose(sim.model.dof_armature[sim.dof_index], robot.model.armature, rtol=1e-12)
    assert sim.model.dof_armature[sim.dof_index][robot.index("left_knee")] > 0.1  # 1.42e-5 * 91^2 = 0.118 kg m^2


def test_no_rotor_leaves_the_urdf_the_model_and_the_store_key_as_they_were():
    cfg = ProblemConfig(robot="wheel")
    assert model_of(cfg).description.text == robot_description("wheel", cfg.added_mass, cfg.wheel_radius).text
    assert not model_of(cfg).model.armature.any()
    assert ProblemConfig(rotor_inertia=0.0).key() == F630DF5_DEFAULT_KEY  # the key stored results carry (test_limits.py)
    assert cfg.replace(rotor_inertia=MOTOR_ROTOR_INERTIA).key() != cfg.key()


def test_the_urdf_carries_the_rotor_inertia_and_reads_it_back():
    described = with_motors(robot_description("wheel", 10.0, 0.1), 2e-5, wheel_reduction=120.0)
    again = load_description(described.text)  # what a gait file's URDF gives playback and simulation
    assert {a.joint: (a.reduction, a.rotor_inertia) for a in again.actuators} == {
        **{j: (LIMB_REDUCTION, 2e-5) for j in ("left_hip", "left_knee", "right_hip", "right_knee")},
        "wheel_joint": (120.0, 2e-5)}


def test_a_bad_rotor_inertia_is_refused_naming_the_field():
    with pytest.raises(ConfigError, match="rotor_inertia"):
        ProblemConfig(rotor_inertia=-1e-5)
    text = with_motors(robot_description("wheel", 10.0, 0.1), 2e-5).text.replace(">0.00002<", ">-3<")
    with pytest.raises(RobotDescriptionError, match="rotorInertia"):
        load_description(text)


def test_the_gear_ratio_derivative_takes_the_rotor_s_share_and_matches_a_central_difference():
    """With a rotor, a higher wheel ratio costs reflected inertia (J N_r^2) besides saving winding losses: the
    multipliers' d c_et / d N_r differs from the resistive term alone, and agrees with a central difference of
    re-solved optima (N = 20; the tolerance of tests/test_parametric.py's gear-ratio check)."""
    cfg = case("wheel").replace(rotor_inertia=MOTOR_ROTOR_INERTIA, wheel_reduction=150.0)
    gait = solve_gait(cfg, wait=False)
    assert gait.is_optimal()
    sens = parametric_sensitivities(gait, ("wheel_reduction",))["wheel_reduction"]
    resistive = -2.0 * wheel_resistive_energy(gait) / (150.0 * gait.total_mass * 9.81 * gait.step_length)
    assert abs(sens.derivative - resistive) > 0.05 * abs(resistive)  # the rotor's share is not negligible here
    fd = finite_difference(gait, "wheel_reduction", compiled=False)
    assert fd.statuses == ("Solve_Succeeded", "Solve_Succeeded")
    assert fd.derivative == pytest.approx(sens.derivative, rel=1e-4)


def test_a_gait_planned_with_rotors_walks_in_mujoco_at_its_planned_cost_and_needs_them_there():
    """A point-mass gait planned with rotors (N = 20, refined on the hybrid transcription's 20 intervals) walks 10 half
    steps in MuJoCo, whose model carries the same armature, at its planned c_et and with little feedback. Measured:
    plan inconsistency 0.0027, simulated c_et 0.998 of the plan, mid-stance feedback 0.032. The same gait with the
    rotors dropped from its URDF (plant and controller without armature) is inconsistent with its dynamics (0.21) and
    falls within 2 half steps: the armature is in the walk, not only in the optimiser."""
    source = solve_gait(case("point_mass").replace(rotor_inertia=MOTOR_ROTOR_INERTIA), wait=False)
    hybrid = refine_gait(source, 20)
    assert hybrid.is_optimal(), hybrid.status
    assert plan_inconsistency(hybrid, samples=100)["inconsistency"] < 0.02
    walked, _, _ = simulate_gait(hybrid, 10)
    assert not walked.fell and walked.half_steps_walked == 10
    assert abs(walked.cost_of_transport_sim / hybrid.cost_of_transport - 1) < 0.05
    assert walked.feedback_effort_mid_stance < 0.1
    bare = dataclasses.replace(hybrid, urdf=robot_description("point-mass", 10.0, 0.1).text)
    assert plan_inconsistency(bare, samples=100)["inconsistency"] > 10 * plan_inconsistency(hybrid, samples=100)["inconsistency"]
    dropped, _, _ = simulate_gait(bare, 10)
    assert dropped.fell
