"""Initial guesses: a built-in inverted-pendulum walk, and warm starts from earlier results.

The built-in seed (PROBLEM.md, "known to matter"): the hip moves at constant height over the
stance foot; both legs follow by two-link inverse kinematics, the swing foot along the clearance
curve plus a margin; torques and contact forces are fitted to eq. (4) by least squares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .config import ProblemConfig
from .model import GRAVITY, LEG_LENGTH, ErnieModel
from .result import GaitResult
from .transcription.constraints import CONTACT_NAMES, clearance

THIGH, SHANK = 0.36, 0.36  # [m]
DEFAULT_STEP = 0.45  # [m] step length of the seed when the problem leaves it free
DEFAULT_SPEED = 0.2  # [-] normalized speed of the seed when the problem leaves it free
SWING_MARGIN = 0.02  # [m] above the clearance curve


@dataclass
class Seed:
    """A primal initial guess; ``label`` says where it came from (recorded in the result)."""

    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    lam: np.ndarray
    h: float
    label: str


def _leg_ik(dx: np.ndarray, dz: np.ndarray, min_flex: float) -> tuple[np.ndarray, np.ndarray]:
    """Absolute thigh angle and knee flexion placing the foot at (dx, dz) from the hip (dz < 0).

    Angles about +y: a positive thigh angle swings the foot backwards; the knee bends forwards.
    """
    r = np.sqrt(dx**2 + dz**2)
    r = np.minimum(r, (THIGH + SHANK) * math.cos(min_flex / 2))
    cos_k = (r**2 - THIGH**2 - SHANK**2) / (2 * THIGH * SHANK)
    flex = np.arccos(np.clip(cos_k, -1.0, 1.0))
    # direction of the hip-to-foot line, measured like the joints (0 = straight down, + = backwards)
    line = np.arctan2(-dx, -dz)
    # the thigh leans forward of that line by the interior angle at the hip
    alpha = np.arcsin(np.clip(SHANK * np.sin(flex) / r, -1.0, 1.0))
    return line - alpha, flex


def _fit_controls(robot: ErnieModel, q, v, h, config: ProblemConfig) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares u and stance-foot force from eq. (4) at each waypoint."""
    model, data = robot.model, robot.model.createData()
    N, nv, nu = q.shape[0], robot.nv, robot.nu
    u = np.zeros((N, nu))
    lam = np.zeros((N, len(CONTACT_NAMES)))
    fid = robot.foot_frame_id(robot.foot_frames[0])
    for i in range(N):
        qp = robot.to_pinocchio_q(q[i])
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(model, data, qp, v[i])
        dv = (v[i] - v[i - 1]) if i > 0 else np.zeros(nv)
        pin.computeJointJacobians(model, data, qp)
        pin.framesForwardKinematics(model, data, qp)
        J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[[0, 2], :]
        # M dv / h + b = B u + J^T lam
        A = np.hstack([robot.B, J.T])
        sol, *_ = np.linalg.lstsq(A, M @ dv / h + b, rcond=None)
        u[i] = sol[:nu]
        lam[i, 0:2] = sol[nu:]
    umax = np.array([config.wheel_torque_max if n == "wheel" else config.joint_torque_max for n in robot.actuator_names])
    u = np.clip(u, -0.9 * umax, 0.9 * umax)
    lam[:, 1] = np.maximum(lam[:, 1], config.lambda_min + 5.0)
    lam[:, 0] = np.clip(lam[:, 0], -0.8 * config.mu * lam[:, 1], 0.8 * config.mu * lam[:, 1])
    return u, lam


def pendulum_seed(config: ProblemConfig, robot: ErnieModel, step: float | None = None, speed: float | None = None) -> Seed:
    """The built-in seed: an inverted-pendulum walk at the problem's speed or step length."""
    N = config.N
    vel_scale = math.sqrt(GRAVITY * LEG_LENGTH)
    if config.step_length is not None:
        d_s = config.step_length * LEG_LENGTH
    else:
        d_s = DEFAULT_STEP if step is None else step
    vstar = config.speed if config.speed is not None else (DEFAULT_SPEED if speed is None else speed)
    h = float(np.clip(d_s / (vstar * vel_scale) / (N - 1), config.h_min, config.h_max))
    flex_min = math.radians(config.knee_flex) + math.radians(8.0)
    reach = (THIGH + SHANK) * math.cos(flex_min / 2)
    z_h = float(np.clip(math.sqrt(max(reach**2 - (d_s / 2) ** 2, 0.0)), config.hip_height_min + 0.01, config.hip_height_max - 0.01))

    s = np.linspace(0.0, 1.0, N)
    x_h = s * d_s  # hip from x = 0 ...
    stance_x = d_s / 2  # ... over the stance foot at d_s / 2 ...
    smooth = s * s * (3 - 2 * s)
    swing_x = -d_s / 2 + smooth * 2 * d_s  # ... while the swing foot goes from -d_s/2 to 3 d_s/2
    lift = clearance(s, config.clearance_max, config.clearance_scale) if config.clearance else 0.05 * 4 * s * (1 - s)
    swing_z = lift + SWING_MARGIN * 4 * s * (1 - s)

    th1, k1 = _leg_ik(stance_x - x_h, -z_h * np.ones(N), flex_min)
    th2, k2 = _leg_ik(swing_x - x_h, swing_z - z_h, flex_min)
    k2 = np.maximum(k2, flex_min)
    q = np.zeros((N, robot.nv))
    q[:, robot.index("x_h")] = x_h
    q[:, robot.index("z_h")] = z_h
    q[:, robot.index("left_hip")] = th1
    q[:, robot.index("left_knee")] = np.maximum(k1, flex_min)
    q[:, robot.index("right_hip")] = th2
    q[:, robot.index("right_knee")] = k2
    q = _make_periodic(robot, q)
    v = np.zeros_like(q)
    v[1:] = (q[1:] - q[:-1]) / h
    v[0] = robot.swap_legs() @ v[-1]
    u, lam = _fit_controls(robot, q, v, h, config)
    return Seed(q, v, u, lam, h, "pendulum")


def _make_periodic(robot: ErnieModel, q: np.ndarray) -> np.ndarray:
    """Blend the ends so that q_N = swap(q_1) except x_h (keeps the seed consistent)."""
    P = robot.swap_legs()
    target = P @ q[0]
    target[robot.index("x_h")] = q[-1, robot.index("x_h")]
    err = target - q[-1]
    ramp = np.linspace(0.0, 1.0, q.shape[0])[:, None]
    return q + ramp * err


def seed_from_result(result: GaitResult, config: ProblemConfig, robot: ErnieModel) -> Seed:
    """A warm start from an earlier result (another speed, wheel mass, N or robot variant).

    Coordinates and actuators are matched by name (a wheel is added at rest or dropped);
    trajectories are resampled when N differs; h follows the new speed if one is fixed.
    """
    N = config.N
    s_old = np.linspace(0, 1, result.N)
    s_new = np.linspace(0, 1, N)

    def resample(a):
        return np.column_stack([np.interp(s_new, s_old, a[:, j]) for j in range(a.shape[1])]) if a.shape[1] else np.zeros((N, 0))

    def by_name(a, names, new_names):
        out = np.zeros((a.shape[0], len(new_names)))
        for j, n in enumerate(new_names):
            if n in names:
                out[:, j] = a[:, names.index(n)]
        return out

    q = resample(by_name(result.q, result.coordinate_names, robot.coordinate_names))
    v = resample(by_name(result.v, result.coordinate_names, robot.coordinate_names))
    u = resample(by_name(result.u, result.actuator_names, robot.actuator_names))
    lam = resample(result.lam)
    h = result.h * (result.N - 1) / (N - 1)
    d_s = result.step_length
    if config.step_length is not None:
        scale = config.step_length * LEG_LENGTH / d_s
        q[:, robot.index("x_h")] *= scale
        v[:, robot.index("x_h")] *= scale
        d_s *= scale
    if config.speed is not None:
        h_new = d_s / (config.speed * math.sqrt(GRAVITY * LEG_LENGTH)) / (N - 1)
        v *= h / h_new
        h = h_new
    h = float(np.clip(h, config.h_min, config.h_max))
    return Seed(q, v, u, lam, h, f"result:{result.config.key()}")
