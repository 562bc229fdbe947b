"""Does a plan's motion follow from its torques? Forward integration with numeric Pinocchio and SciPy.

The planned torques drive the robot with its stance foot (leg 1) pinned: the index-1 form of the
constrained dynamics,

    [ M    -J_1^T ] [ a   ]   [ B u - b(q, v) ]
    [ J_1    0    ] [ lam ] = [ -Jdot_1 v     ],

is integrated by an adaptive Runge-Kutta method (DOP853, tolerances 1e-10) from the plan's first
state, piece by piece between the plan's points so that the torque's interpolant is smooth on each
piece. Nothing here uses the NLP's CasADi functions: the model is rebuilt from the URDF text stored in
the result.

- A hybrid gait: u is the quadratic through knot, midpoint and knot on each interval (linear when the
  midpoint's torque is the knots' mean, as the transcription makes it), the integration
  runs over the whole single-support phase, then the impact map of the touchdown,
  [M -J_2^T; J_2 0] [v+; Lambda] = [M v-; 0], gives the state after the impact. Compared: the state
  before the impact with the plan's last point, and v+ with the plan's.
- A contact-implicit gait: u_i acts over its backward-Euler interval (t_{i-1}, t_i] (piecewise
  constant); the integration runs from waypoint 1 to waypoint N - 1, the last one before the
  touchdown interval, and compares the state there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from .model import ErnieModel, build_model
from .result import GaitResult
from .robot import load_description

RTOL = ATOL = 1e-10


@dataclass(frozen=True)
class IntegrationCheck:
    """The gap between a plan and its torques integrated forward (largest absolute entries)."""

    transcription: str
    duration: float  # [s] integrated
    q_error: float  # [m, rad] at the end of the integration
    v_error: float  # [m/s, rad/s] at the end of the integration (before the impact)
    v_plus_error: float  # [m/s, rad/s] after the impact (hybrid gaits; nan otherwise)
    stance_drift: float  # [m] largest displacement of the pinned stance foot along the way

    def summary(self) -> dict:
        return {k: (float(v) if isinstance(v, float) else v) for k, v in vars(self).items()}


class _Plant:
    """Numeric Pinocchio for one robot: the pinned-stance accelerations and the impact map."""

    def __init__(self, robot: ErnieModel):
        self.robot, self.data = robot, robot.model.createData()
        self.B = robot.B

    def _kinematics(self, q, v, foot: int):
        model, data, robot = self.robot.model, self.data, self.robot
        qp = robot.to_pinocchio_q(q)
        pin.forwardKinematics(model, data, qp, v, np.zeros(robot.nv))
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        fid = robot.foot_frame_id(robot.foot_frames[foot])
        J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[[0, 2], :]
        Jdot_v = pin.getFrameClassicalAcceleration(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear[[0, 2]]
        return qp, J, Jdot_v, data.oMf[fid].translation[[0, 2]].copy()

    def mass(self, qp):
        M = pin.crba(self.robot.model, self.data, qp)
        return np.triu(M) + np.triu(M, 1).T

    def acceleration(self, q, v, u, foot: int = 0) -> np.ndarray:
        qp, J, Jdot_v, _ = self._kinematics(q, v, foot)
        M = self.mass(qp)
        b = pin.nonLinearEffects(self.robot.model, self.data, qp, v)
        nv = self.robot.nv
        K = np.block([[M, -J.T], [J, np.zeros((2, 2))]])
        return np.linalg.solve(K, np.concatenate([self.B @ u - b, -Jdot_v]))[:nv]

    def foot(self, q, foot: int = 0) -> np.ndarray:
        return self._kinematics(q, np.zeros(self.robot.nv), foot)[3]

    def impact(self, q, v_minus, foot: int = 1) -> np.ndarray:
        """v+ of a rigid, perfectly plastic touchdown of ``foot``."""
        qp, J, _, _ = self._kinematics(q, v_minus, foot)
        M = self.mass(qp)
        K = np.block([[M, -J.T], [J, np.zeros((2, 2))]])
        return np.linalg.solve(K, np.concatenate([M @ v_minus, np.zeros(2)]))[: self.robot.nv]


def _quadratic(t0, t1, u0, um, u1):
    """The quadratic through (t0, u0), ((t0 + t1) / 2, um), (t1, u1)."""
    def u(t):
        s = (t - t0) / (t1 - t0)
        return u0 * (1 - s) * (1 - 2 * s) + um * 4 * s * (1 - s) + u1 * s * (2 * s - 1)
    return u


def _integrate(plant: _Plant, x0: np.ndarray, pieces, stance_start: np.ndarray) -> tuple[np.ndarray, float]:
    """Integrate over each (t0, t1, u(t)) in turn; the final state and the stance foot's largest drift [m]."""
    nv = plant.robot.nv
    x, drift = np.asarray(x0, dtype=float), 0.0
    for t0, t1, u in pieces:
        def rhs(t, y, u=u):
            return np.concatenate([y[nv:], plant.acceleration(y[:nv], y[nv:], u(t))])
        sol = solve_ivp(rhs, (t0, t1), x, method="DOP853", rtol=RTOL, atol=ATOL)
        if not sol.success:
            raise RuntimeError(f"forward integration failed at t = {sol.t[-1]:.4f} s: {sol.message}")
        x = sol.y[:, -1]
        drift = max(drift, float(np.abs(plant.foot(x[:nv]) - stance_start).max()))
    return x, drift


def integrate_gait(result: GaitResult) -> IntegrationCheck:
    """Integrate ``result``'s torques forward (see the module docstring) and compare with its plan."""
    robot = build_model(load_description(result.urdf))
    plant = _Plant(robot)
    nv, q, v, u, t = robot.nv, result.q, result.v, result.u, result.t
    hybrid = result.config.transcription == "hybrid"
    last = len(t) - 1 if hybrid else len(t) - 2  # contact-implicit: waypoint N - 1, before the touchdown interval
    if hybrid:
        pieces = [(t[k], t[k + 2], _quadratic(t[k], t[k + 2], u[k], u[k + 1], u[k + 2])) for k in range(0, len(t) - 2, 2)]
    else:
        pieces = [(t[i - 1], t[i], (lambda _t, ui=u[i]: ui)) for i in range(1, last + 1)]
    x, drift = _integrate(plant, np.concatenate([q[0], v[0]]), pieces, plant.foot(q[0]))
    q_err = float(np.abs(x[:nv] - q[last]).max())
    v_err = float(np.abs(x[nv:] - v[last]).max())
    v_plus_err = float("nan")
    if hybrid:
        v_plus_err = float(np.abs(plant.impact(x[:nv], x[nv:]) - result.impact["v_plus"]).max())
    return IntegrationCheck(result.config.transcription, float(t[last] - t[0]), q_err, v_err, v_plus_err, drift)
