"""The CasADi dynamics against Pinocchio's C++ algorithms, for every backend and every robot variant.

Coordinates are minimal (``ErnieModel.to_pinocchio_q`` maps them to Pinocchio's q, where the wheel's
continuous joint is stored as (cos, sin)); velocities are Pinocchio's v, so Pinocchio's Jacobians and
tangent-space derivatives are the derivatives with respect to the minimal coordinates.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from ernie_rws.dynamics import available_backends, build_dynamics
from ernie_rws.errors import ConfigError
from ernie_rws.model import build_model

N_STATES = 20
TOL = 1e-10  # values of order 1e2 (gravity on 28.6 kg): about 1e4 ulps of headroom, no more
TOL_DERIVATIVES = 1e-8
FD_STEP = 1e-5  # [rad or m] central differences: truncation ~ h^2 / 6 ~ 2e-11, rounding ~ 1e-16 / h ~ 1e-11
TOL_FD = 1e-8
KINDS = ("base", "wheel", "point-mass")


def random_states(robot, n=N_STATES, seed=0):
    """n seeded (q, v): hip near standing height, every angle over a full turn, the wheel over several."""
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(n):
        q = rng.uniform(-np.pi, np.pi, robot.nv)
        q[:2] = rng.uniform([-1.0, 0.4], [1.0, 0.8])
        if robot.has_wheel:
            q[robot.index("wheel")] = rng.uniform(-20.0, 20.0)
        states.append((q, rng.normal(0.0, 3.0, robot.nv)))
    return states


@pytest.fixture(scope="module", params=KINDS)
def robot(request):
    return build_model(kind=request.param, mass=10.0)


@pytest.fixture(scope="module", params=available_backends())
def dynamics(request, robot):
    return build_dynamics(robot, request.param)


@pytest.fixture(scope="module")
def bias_derivatives(dynamics):
    q, v = ca.SX.sym("q", dynamics.nv), ca.SX.sym("v", dynamics.nv)
    b = dynamics.bias(q, v)
    return ca.Function("bias_derivatives", [q, v], [ca.jacobian(b, q), ca.jacobian(b, v)], ["q", "v"], ["db_dq", "db_dv"])


def _close(actual, expected, tol=TOL):
    np.testing.assert_allclose(np.asarray(actual, dtype=float), expected, rtol=0, atol=tol)


def _feet(robot):
    return [robot.foot_frame_id(f) for f in robot.foot_frames]


def test_backends_include_the_fallback():
    """The package's own CasADi RNEA is always available, so the dynamics never depend on a conda build."""
    assert "casadi-rnea" in available_backends()


def test_unknown_backend_is_refused(robot):
    """Asking for a backend that does not exist names it and lists the available ones."""
    with pytest.raises(ConfigError, match="backend.*'nope'.*casadi-rnea"):
        build_dynamics(robot, "nope")


def test_mass_matrix_equals_crba(dynamics):
    """The CasADi mass matrix equals pinocchio.crba (symmetrized) at 20 random states."""
    robot = dynamics.robot
    data = robot.model.createData()
    for q, _ in random_states(robot):
        M = pin.crba(robot.model, data, robot.to_pinocchio_q(q)).copy()
        M = np.triu(M) + np.triu(M, 1).T
        M_ca = np.asarray(dynamics.mass_matrix(q))
        _close(M_ca, M)
        _close(M_ca, M_ca.T, 1e-12)  # M is a Jacobian of RNEA here: symmetric up to rounding


def test_bias_equals_non_linear_effects(dynamics):
    """The CasADi bias C(q, v) v + G(q) equals pinocchio.nonLinearEffects at 20 random states."""
    robot = dynamics.robot
    data = robot.model.createData()
    for q, v in random_states(robot):
        _close(dynamics.bias(q, v), pin.nonLinearEffects(robot.model, data, robot.to_pinocchio_q(q), v)[:, None])


def test_gravity_equals_generalized_gravity(dynamics):
    """The CasADi gravity vector equals pinocchio.computeGeneralizedGravity at 20 random states."""
    robot = dynamics.robot
    data = robot.model.createData()
    for q, _ in random_states(robot):
        _close(dynamics.gravity(q), pin.computeGeneralizedGravity(robot.model, data, robot.to_pinocchio_q(q))[:, None])


def test_foot_positions_equal_frame_kinematics(dynamics):
    """The CasADi foot positions equal the (x, z) of pinocchio.framesForwardKinematics' oMf at 20 random states."""
    robot = dynamics.robot
    data = robot.model.createData()
    for q, _ in random_states(robot):
        pin.framesForwardKinematics(robot.model, data, robot.to_pinocchio_q(q))
        expected = np.concatenate([data.oMf[f].translation[[0, 2]] for f in _feet(robot)])
        _close(dynamics.foot_position(q).full().ravel(), expected)


def test_foot_jacobians_equal_frame_jacobians(dynamics):
    """The CasADi foot Jacobians equal rows x and z of pinocchio.getFrameJacobian(LOCAL_WORLD_ALIGNED)."""
    robot = dynamics.robot
    data = robot.model.createData()
    for q, _ in random_states(robot):
        pin.computeJointJacobians(robot.model, data, robot.to_pinocchio_q(q))
        pin.updateFramePlacements(robot.model, data)
        expected = np.vstack([pin.getFrameJacobian(robot.model, data, f, pin.LOCAL_WORLD_ALIGNED)[[0, 2]] for f in _feet(robot)])
        _close(dynamics.foot_jacobian(q), expected)


def test_foot_velocities_equal_jacobian_times_v(dynamics):
    """The CasADi foot velocities equal J(q) v and Pinocchio's LOCAL_WORLD_ALIGNED frame velocities (x, z)."""
    robot = dynamics.robot
    data = robot.model.createData()
    for q, v in random_states(robot):
        pdot = dynamics.foot_velocity(q, v).full().ravel()
        _close(pdot, np.asarray(dynamics.foot_jacobian(q)) @ v)
        pin.forwardKinematics(robot.model, data, robot.to_pinocchio_q(q), v)
        pin.updateFramePlacements(robot.model, data)
        expected = [pin.getFrameVelocity(robot.model, data, f, pin.LOCAL_WORLD_ALIGNED).linear[[0, 2]] for f in _feet(robot)]
        _close(pdot, np.concatenate(expected))


def chain_model(robot):
    """The same robot with the planar base as three single-DOF joints (PX, PZ, RY) instead of one composite.

    Pinocchio 4.1's RNEA derivatives are wrong for a composite joint whose motion subspace depends on its own
    configuration (here: the x and z rows of the pitch column of dtau_dq, the base columns of dtau_dv), while
    its crba and nonLinearEffects are right; the chain has the same q, v and dynamics and correct derivatives.
    """
    model = robot.model
    chain = pin.Model()
    chain.gravity = model.gravity
    parent = 0
    for part, name in zip(model.joints[1].extract().joints, ("x", "z", "pitch")):
        parent = chain.addJoint(parent, part, pin.SE3.Identity(), f"base_{name}")
    ids = {1: parent}
    chain.appendBodyToJoint(parent, model.inertias[1], pin.SE3.Identity())
    for j in range(2, model.njoints):
        ids[j] = chain.addJoint(ids[model.parents[j]], model.joints[j], model.jointPlacements[j], model.names[j])
        chain.appendBodyToJoint(ids[j], model.inertias[j], pin.SE3.Identity())
    assert (chain.nq, chain.nv) == (model.nq, model.nv)
    return chain


def test_chain_model_is_the_same_robot(robot):
    """The single-DOF-chain reference model has the composite-base model's M, bias and gravity at 20 states."""
    chain = chain_model(robot)
    data, cdata = robot.model.createData(), chain.createData()
    for q, v in random_states(robot):
        qp = robot.to_pinocchio_q(q)
        _close(pin.crba(chain, cdata, qp), pin.crba(robot.model, data, qp), 1e-12)
        _close(pin.nonLinearEffects(chain, cdata, qp, v), pin.nonLinearEffects(robot.model, data, qp, v), 1e-12)


def test_reference_rnea_derivatives_equal_finite_differences(robot):
    """The reference derivatives (Pinocchio on the chain model) equal central differences of nonLinearEffects
    of the composite-base model, so they are the derivatives of the very bias tested above."""
    chain = chain_model(robot)
    data, cdata = robot.model.createData(), chain.createData()
    step = 1e-6  # values of order 1e2: rounding ~ 1e2 * 1e-16 / h ~ 1e-8, truncation ~ 1e2 * h^2 ~ 1e-10

    def nle(q, v):
        return pin.nonLinearEffects(robot.model, data, robot.to_pinocchio_q(q), v)

    for q, v in random_states(robot, n=5, seed=2):
        pin.computeRNEADerivatives(chain, cdata, robot.to_pinocchio_q(q), v, np.zeros(robot.nv))
        fd_q, fd_v = np.empty((robot.nv, robot.nv)), np.empty((robot.nv, robot.nv))
        for k in range(robot.nv):
            e = np.zeros(robot.nv)
            e[k] = step
            fd_q[:, k] = (nle(q + e, v) - nle(q - e, v)) / (2 * step)
            fd_v[:, k] = (nle(q, v + e) - nle(q, v - e)) / (2 * step)
        _close(cdata.dtau_dq, fd_q, 1e-6)
        _close(cdata.dtau_dv, fd_v, 1e-6)


def test_bias_derivatives_equal_rnea_derivatives(dynamics, bias_derivatives):
    """CasADi's d b / d q and d b / d v equal pinocchio.computeRNEADerivatives(q, v, a = 0) at 20 random states
    (on the chain form of the model, see chain_model)."""
    robot = dynamics.robot
    chain = chain_model(robot)
    data = chain.createData()
    zero = np.zeros(robot.nv)
    for q, v in random_states(robot):
        pin.computeRNEADerivatives(chain, data, robot.to_pinocchio_q(q), v, zero)
        db_dq, db_dv = bias_derivatives(q, v)
        _close(db_dq, data.dtau_dq, TOL_DERIVATIVES)
        _close(db_dv, data.dtau_dv, TOL_DERIVATIVES)


def test_foot_jacobian_equals_finite_differences(robot):
    """The CasADi foot Jacobian equals central differences of Pinocchio's numeric foot positions."""
    dynamics = build_dynamics(robot)
    for q, _ in random_states(robot, seed=1):
        fd = np.empty((4, robot.nv))
        for k in range(robot.nv):
            dq = np.zeros(robot.nv)
            dq[k] = FD_STEP
            fd[:, k] = (robot.foot_positions(q + dq) - robot.foot_positions(q - dq)).ravel() / (2 * FD_STEP)
        _close(dynamics.foot_jacobian(q), fd, TOL_FD)


def test_feet_do_not_depend_on_the_wheel_angle():
    """Turning the wheel relative to the torso moves no foot: the wheel column of the foot Jacobian is zero."""
    robot = build_model(kind="wheel", mass=10.0)
    dynamics = build_dynamics(robot)
    for q, _ in random_states(robot, n=5):
        np.testing.assert_array_equal(np.asarray(dynamics.foot_jacobian(q))[:, robot.index("wheel")], 0.0)
