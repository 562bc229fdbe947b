"""The Pinocchio model: masses, the wheel's inertia, leg symmetry, the zero configuration, sign conventions."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ernie_rws.model import BASE_JOINT, LEG_LENGTH, build_model
from ernie_rws.robot import robot_description

N_STATES = 20
TORSO = dict(mass=13.6, com=np.array([0.0, 0.0, 0.14]), inertia=0.09)  # Table I
WHEEL_AXLE_INERTIA = 10.0 * 0.10**2  # [kg m^2] 10 kg, all of it at r = 0.10 m


def _random_q(robot, rng):
    """Hip anywhere near standing height, every angle over a full turn (the wheel over several)."""
    q = rng.uniform(-np.pi, np.pi, robot.nv)
    q[:2] = rng.uniform([-1.0, 0.4], [1.0, 0.8])
    if robot.has_wheel:
        q[robot.index("wheel")] = rng.uniform(-20.0, 20.0)
    return q


def _mass_matrix(robot, q):
    data = robot.model.createData()
    M = pin.crba(robot.model, data, robot.to_pinocchio_q(q))
    return np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle


def _gravity(robot, q):
    return pin.computeGeneralizedGravity(robot.model, robot.model.createData(), robot.to_pinocchio_q(q))


def _bias(robot, q, v):
    return pin.nonLinearEffects(robot.model, robot.model.createData(), robot.to_pinocchio_q(q), v)


@pytest.fixture(scope="module")
def robots():
    return {
        "base": build_model(kind="base"),
        "wheel": build_model(kind="wheel", mass=10.0),
        "point-mass": build_model(kind="point-mass", mass=10.0),
    }


@pytest.mark.parametrize("kind, total", [("base", 18.6), ("wheel", 28.6), ("point-mass", 28.6)])
def test_total_mass(robots, kind, total):
    """ERNIE weighs 18.6 kg; a 10 kg wheel or a 10 kg point mass makes it 28.6 kg."""
    robot = robots[kind]
    assert robot.total_mass == pytest.approx(total, abs=1e-12)
    # the translational block of M is the total mass: the same number seen by the dynamics
    M = _mass_matrix(robot, robot.neutral())
    np.testing.assert_allclose(np.diag(M)[:2], [total, total], rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["wheel", "point-mass"])
@pytest.mark.parametrize("mass", [1.0, 2.5, 5.0])
def test_added_mass_is_exactly_the_requested_mass(kind, mass):
    """A wheel or point mass of m kg adds exactly m kg to the biped (the study masses of Fig. 8)."""
    assert build_model(kind=kind, mass=mass).total_mass == pytest.approx(18.6 + mass, abs=1e-12)


@pytest.mark.parametrize("mass, radius", [(10.0, 0.10), (2.5, 0.20), (1.0, 0.10)])
def test_wheel_axle_inertia_is_m_r_squared(mass, radius):
    """The wheel carries all of its mass at its radius: m kg and m r^2 about its axle, COM on the axle."""
    robot = build_model(robot_description("wheel", mass, radius))
    inertia = robot.model.inertias[robot.model.getJointId("wheel_joint")]
    assert inertia.mass == pytest.approx(mass, abs=1e-14)
    np.testing.assert_array_equal(inertia.lever, np.zeros(3))
    assert inertia.inertia[1, 1] == pytest.approx(mass * radius**2, abs=1e-14)
    M = _mass_matrix(robot, robot.neutral())
    assert M[robot.index("wheel"), robot.index("wheel")] == pytest.approx(mass * radius**2, abs=1e-14)


def test_wheel_adds_m_r_squared_to_the_torso_pitch_and_nothing_else(robots):
    """Against an equal point mass at the hip, the wheel adds I_w = m r^2 to the pitch inertia and couples to
    pitch by I_w: its kinetic energy is I_w (pitch rate + wheel rate)^2 / 2 since it is driven from the torso."""
    wheel, point = robots["wheel"], robots["point-mass"]
    assert wheel.coordinate_names[:7] == point.coordinate_names
    iw, ip = wheel.index("wheel"), wheel.index("pitch")
    rng = np.random.default_rng(1)
    for _ in range(N_STATES):
        q = _random_q(wheel, rng)
        Mw, Mp = _mass_matrix(wheel, q), _mass_matrix(point, q[:7])
        expected = np.zeros((8, 8))
        expected[:7, :7] = Mp
        expected[ip, ip] += WHEEL_AXLE_INERTIA
        expected[ip, iw] = expected[iw, ip] = expected[iw, iw] = WHEEL_AXLE_INERTIA
        np.testing.assert_allclose(Mw, expected, rtol=0, atol=1e-12)


def test_wheel_adds_no_gravity_or_velocity_terms_beyond_its_mass(robots):
    """The wheel's COM is on the hip axis and its inertia is constant: gravity and C v equal the point mass's,
    with a zero wheel row (no gravitational torque on the wheel, no gyroscopic term in the plane)."""
    wheel, point = robots["wheel"], robots["point-mass"]
    rng = np.random.default_rng(2)
    for _ in range(N_STATES):
        q, v = _random_q(wheel, rng), rng.normal(0.0, 3.0, wheel.nv)
        np.testing.assert_allclose(_gravity(wheel, q), np.r_[_gravity(point, q[:7]), 0.0], rtol=0, atol=1e-10)
        np.testing.assert_allclose(_bias(wheel, q, v), np.r_[_bias(point, q[:7], v[:7]), 0.0], rtol=0, atol=1e-10)


@pytest.mark.parametrize("kind", ["base", "wheel", "point-mass"])
def test_legs_mirror(robots, kind):
    """Left and right legs are identical: M, gravity, bias and feet are invariant under the leg swap P
    (P M(q) P = M(P q), P g(q) = g(P q), P b(q, v) = b(P q, P v), feet exchanged)."""
    robot = robots[kind]
    P = robot.swap_legs()
    np.testing.assert_array_equal(P @ P, np.eye(robot.nv))
    assert not np.array_equal(P, np.eye(robot.nv))
    for leg in ("hip", "knee"):
        e = np.zeros(robot.nv)
        e[robot.index(f"left_{leg}")] = 1.0
        assert (P @ e)[robot.index(f"right_{leg}")] == 1.0
    rng = np.random.default_rng(3)
    for _ in range(N_STATES):
        q, v = _random_q(robot, rng), rng.normal(0.0, 3.0, robot.nv)
        np.testing.assert_allclose(P @ _mass_matrix(robot, q) @ P, _mass_matrix(robot, P @ q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(P @ _gravity(robot, q), _gravity(robot, P @ q), rtol=0, atol=1e-10)
        np.testing.assert_allclose(P @ _bias(robot, q, v), _bias(robot, P @ q, P @ v), rtol=0, atol=1e-10)
        np.testing.assert_allclose(robot.foot_positions(q)[::-1], robot.foot_positions(P @ q), rtol=0, atol=1e-14)
    left = [robot.model.inertias[robot.model.getJointId(f"left_{j}")] for j in ("hip", "knee")]
    right = [robot.model.inertias[robot.model.getJointId(f"right_{j}")] for j in ("hip", "knee")]
    for a, b in zip(left, right):
        assert a.isApprox(b, 0.0)


@pytest.mark.parametrize("kind", ["base", "wheel", "point-mass"])
def test_zero_configuration_is_upright_with_legs_straight_down(robots, kind):
    """At q = 0 both feet are 0.72 m straight below the hip, the knees halfway, the torso COM above the hip."""
    robot = robots[kind]
    q = robot.neutral()
    q[:2] = [0.3, 0.7]  # hip at (0.3, 0.7) m
    np.testing.assert_allclose(robot.foot_positions(q), [[0.3, 0.7 - LEG_LENGTH]] * 2, rtol=0, atol=1e-15)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.to_pinocchio_q(q))
    for leg in ("left", "right"):
        knee = data.oMi[robot.model.getJointId(f"{leg}_knee")]
        np.testing.assert_allclose(knee.translation, [0.3, 0.0, 0.7 - 0.36], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(knee.rotation, np.eye(3))
    torso = robot.model.getJointId(BASE_JOINT)
    com = data.oMi[torso].act(robot.model.inertias[torso].lever)
    assert com[0] == pytest.approx(0.3, abs=1e-15) and com[2] > 0.7


def test_positive_angles_follow_the_plus_y_convention(robots):
    """Rotation about +y carries +z towards +x: positive pitch leans the torso forward, a positive hip angle
    swings the foot backward, positive knee flexion folds the shank backward and raises the foot."""
    robot = robots["base"]
    a = 0.3  # [rad]
    q = robot.neutral()
    q[robot.index("pitch")] = a
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.to_pinocchio_q(q))
    torso = robot.model.getJointId(BASE_JOINT)
    com = data.oMi[torso].act(robot.model.inertias[torso].lever)
    np.testing.assert_allclose(com, [0.14 * np.sin(a), 0.0, 0.14 * np.cos(a)], rtol=0, atol=1e-15)
    q = robot.neutral()
    q[robot.index("left_hip")] = a
    np.testing.assert_allclose(robot.foot_positions(q)[0], [-LEG_LENGTH * np.sin(a), -LEG_LENGTH * np.cos(a)], rtol=0, atol=1e-15)
    q = robot.neutral()
    q[robot.index("left_knee")] = a
    np.testing.assert_allclose(robot.foot_positions(q)[0], [-0.36 * np.sin(a), -0.36 - 0.36 * np.cos(a)], rtol=0, atol=1e-15)
    np.testing.assert_allclose(robot.foot_positions(q)[1], [0.0, -LEG_LENGTH], rtol=0, atol=1e-15)


def test_left_leg_is_leg_one():
    """The feet are ordered left (leg 1, stance in the half step) then right."""
    robot = build_model(kind="base")
    assert robot.foot_frames == ("left_foot", "right_foot")
    assert robot.coordinate_names == ("x_h", "z_h", "pitch", "left_hip", "left_knee", "right_hip", "right_knee")


def test_point_mass_torso_is_the_parallel_axis_combination(robots):
    """The point mass at the hip is lumped into the torso: its mass, COM and inertia are those of the torso
    plus a particle at the hip, combined about their common COM (parallel-axis theorem)."""
    robot = robots["point-mass"]
    lumped = robot.model.inertias[robot.model.getJointId(BASE_JOINT)]
    torso = pin.Inertia(TORSO["mass"], TORSO["com"], TORSO["inertia"] * np.eye(3))
    particle = pin.Inertia(10.0, np.zeros(3), np.zeros((3, 3)))
    combined = torso + particle
    assert lumped.mass == pytest.approx(combined.mass, abs=1e-12)
    np.testing.assert_allclose(lumped.lever, combined.lever, rtol=0, atol=1e-15)
    np.testing.assert_allclose(lumped.inertia, combined.inertia, rtol=0, atol=1e-14)
    # the same by hand: COM at 13.6 * 0.14 / 23.6 above the hip
    c = 13.6 * 0.14 / 23.6
    assert lumped.lever[2] == pytest.approx(c, abs=1e-15)
    assert lumped.inertia[1, 1] == pytest.approx(0.09 + 13.6 * (0.14 - c) ** 2 + 10.0 * c**2, abs=1e-15)
    # and the model's pitch dynamics equal those of the base biped carrying the particle
    base = robots["base"]
    rng = np.random.default_rng(4)
    for _ in range(N_STATES):
        q = _random_q(robot, rng)
        dM = _mass_matrix(robot, q) - _mass_matrix(base, q)
        expected = np.zeros((7, 7))
        expected[0, 0] = expected[1, 1] = 10.0  # a particle at the hip adds only translational inertia
        np.testing.assert_allclose(dM, expected, rtol=0, atol=1e-12)


def test_has_wheel_flags_exactly_the_wheel_variant():
    """Only the wheel variant has a wheel coordinate, and ErnieModel.has_wheel says so."""
    assert build_model(kind="wheel").has_wheel
    assert not build_model(kind="point-mass").has_wheel
    assert not build_model(kind="base").has_wheel
