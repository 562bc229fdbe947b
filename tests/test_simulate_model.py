"""The MuJoCo model equals the optimiser's Pinocchio model: mass, M(q), bias and feet (all three variants)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ernie_rws.model import build_model
from ernie_rws.robot import ROBOT_KINDS
from ernie_rws.simulate.plant import build_mujoco


@pytest.fixture(scope="module", params=ROBOT_KINDS)
def pair(request):
    robot = build_model(kind=request.param, mass=10.0)
    return robot, build_mujoco(robot)


def test_total_mass_equals_pinocchio(pair):
    """The MuJoCo bodies weigh what the URDF's links weigh (torso, legs, point mass or wheel) [kg]."""
    robot, sim = pair
    assert sim.total_mass == pytest.approx(robot.total_mass, abs=1e-12)


def test_mass_matrix_bias_and_feet_equal_pinocchio(pair):
    """At 20 seeded states M(q) (mj_fullM) equals crba, qfrc_bias equals nonLinearEffects to 1e-8, and the foot points coincide."""
    robot, sim = pair
    rng = np.random.default_rng(12)
    data = robot.model.createData()
    for _ in range(20):
        q, v = rng.uniform(-1.0, 1.0, robot.nv), rng.uniform(-3.0, 3.0, robot.nv)
        sim.set_state(q, v)
        qp = robot.to_pinocchio_q(q)
        M = pin.crba(robot.model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(sim.mass_matrix(), M, rtol=0, atol=1e-8)
        np.testing.assert_allclose(sim.bias(), pin.nonLinearEffects(robot.model, data, qp, v), rtol=0, atol=1e-8)
        np.testing.assert_allclose(sim.foot_positions(), robot.foot_positions(q), rtol=0, atol=1e-12)


def test_actuators_saturate_at_table_one_limits(pair):
    """One torque actuator per motor, limited to 40 N m (limbs) and 20 N m (wheel); knees stop at zero flexion."""
    robot, sim = pair
    expected = [20.0 if n == "wheel" else 40.0 for n in robot.actuator_names]
    np.testing.assert_array_equal(sim.limits, expected)
    np.testing.assert_array_equal(sim.model.actuator_ctrlrange[sim.actuator_index, 1], expected)
    for knee in ("left_knee", "right_knee"):
        j = sim.model.joint(knee)
        assert j.limited[0] and j.range[0] == 0.0
