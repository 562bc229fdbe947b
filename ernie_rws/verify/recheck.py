"""An independent check of a gait: every constraint re-evaluated with numeric Pinocchio and numpy.

Nothing here uses the NLP's CasADi functions: the model is rebuilt from the URDF text stored in the
result, and eqs. (3)-(11), the bounds of Table I and the periodicity are evaluated at every
waypoint with ``pinocchio.crba``, ``nonLinearEffects`` and frame Jacobians. Each entry of the
report is a largest violation (0 when satisfied) in the constraint's own units.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicHermiteSpline

from ..model import GRAVITY, LEG_LENGTH, build_model
from ..result import GaitResult
from ..robot import WHEEL, load_description


def _clearance(s, c_max, k):
    # eq. (11), written out again on purpose (independent of the transcription's helper)
    return np.minimum(c_max, k * 4.0 * c_max * s * (1.0 - s))


class _Worst(dict):
    """Constraint name -> its largest violation so far (0 when never violated)."""

    def __call__(self, name: str, values) -> None:
        values = np.atleast_1d(np.asarray(values, dtype=float))
        self[name] = max(self.get(name, 0.0), float(np.max(values, initial=0.0)))


def check_gait(result: GaitResult) -> dict[str, float]:
    """Largest violation of each constraint of the problem, recomputed independently."""
    robot = build_model(load_description(result.urdf))
    idx = {n: result.coordinate_names.index(n) for n in result.coordinate_names}
    lam_idx = {n: result.contact_names.index(n) for n in result.contact_names}
    worst = _Worst()
    pos = _check_dynamics(result, robot, idx, lam_idx, worst)
    d_s = result.q[-1, idx["x_h"]] - result.q[0, idx["x_h"]]
    _check_contacts(result, pos, idx, lam_idx, d_s, worst)
    _check_bounds(result, idx, d_s, worst)
    _check_periodicity(result, idx, worst)
    return dict(worst)


def _check_dynamics(result: GaitResult, robot, idx: dict, lam_idx: dict, worst: _Worst) -> np.ndarray:
    """Eqs. (3) and (4) with numeric Pinocchio; returns the feet's (x, z) at every waypoint, [N, foot, 2]."""
    q, v, u, lam, h = result.q, result.v, result.u, result.lam, result.h
    model, data = robot.model, robot.model.createData()
    N, feet = len(result.t), result.foot_frames
    B = np.zeros((robot.nv, len(result.actuator_names)))
    for k, name in enumerate(result.actuator_names):
        B[idx[name], k] = 1.0
    pos = np.zeros((N, 2, 2))  # waypoint, foot, (x, z)
    for i in range(N):
        qp = robot.to_pinocchio_q(q[i])
        pin.computeJointJacobians(model, data, qp)
        pin.framesForwardKinematics(model, data, qp)
        J = []
        for f, foot in enumerate(feet):
            fid = model.getFrameId(foot)
            pos[i, f] = data.oMf[fid].translation[[0, 2]]
            J.append(pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[[0, 2], :])
        if i == 0:
            continue
        # eq. (3) and eq. (4), backward Euler
        worst("eq3_position", np.abs(q[i] - q[i - 1] - h * v[i]))
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(model, data, qp, v[i])
        gen_contact = np.zeros(robot.nv)
        for f, foot in enumerate(feet):
            side = foot.split("_")[0]
            gen_contact += J[f].T @ lam[i, [lam_idx[f"{side}_foot_x"], lam_idx[f"{side}_foot_z"]]]
            gen_contact[idx[f"{side}_knee"]] += lam[i, lam_idx[f"{side}_knee_stop"]]
        worst("eq4_momentum", np.abs(M @ (v[i] - v[i - 1]) + h * (b - B @ u[i] - gen_contact)))
    return pos


def _check_contacts(result: GaitResult, pos: np.ndarray, idx: dict, lam_idx: dict, d_s: float, worst: _Worst) -> None:
    """Eqs. (5)-(11): contact forces, complementarity, no slip, swing clearance."""
    cfg, q, lam, h = result.config, result.q, result.lam, result.h
    N = len(result.t)
    s = np.arange(N) / (N - 1)
    c = _clearance(s, cfg.clearance_max, cfg.clearance_scale) if cfg.clearance else np.zeros(N)
    for f, foot in enumerate(result.foot_frames):
        side = foot.split("_")[0]
        lx, lz = lam[:, lam_idx[f"{side}_foot_x"]], lam[:, lam_idx[f"{side}_foot_z"]]
        lk = lam[:, lam_idx[f"{side}_knee_stop"]]
        phi = pos[:, f, 1]
        knee = q[:, idx[f"{side}_knee"]]
        worst("eq5_normal_force", -lz)
        worst("eq5_knee_stop_torque", -lk)
        worst("eq6_friction_cone", np.abs(lx) - cfg.mu * lz)
        worst("eq8_foot_height", -phi)
        worst("eq8_knee_flexion", -knee)
        # eq. (9) as relaxed in the NLP: phi lam_z <= eps. A negative product comes only from a
        # penetration that IPOPT's constraint tolerance allows (about 1e-8 m), bounded by eq8 above.
        worst("eq9_height_complementarity", phi * lz)
        worst("eq9_knee_complementarity", knee * lk)
        # eq. (10): discrete displacement; waypoint 1's predecessor is waypoint N-1 with legs swapped, shifted by -d_s
        other = 1 - f
        prev = np.vstack([pos[N - 2, other] - np.array([d_s, 0.0]), pos[:-1, f]])
        rate = (pos[:, f] - prev) / h
        worst("eq10_no_slip", np.abs(rate * lz[:, None]))
        if side == "right":  # leg 2 swings
            worst("eq11_swing_clearance", c - phi)
    worst("eq7_min_normal_force", cfg.lambda_min - (lam[:, lam_idx["left_foot_z"]] + lam[:, lam_idx["right_foot_z"]]))


def _check_bounds(result: GaitResult, idx: dict, d_s: float, worst: _Worst) -> None:
    """Table I's bounds, the time step, the step length and a fixed speed or step length."""
    cfg, q, v, u, h, N = result.config, result.q, result.v, result.u, result.h, len(result.t)
    worst("hip_height", np.maximum(cfg.hip_height_min - q[:, idx["z_h"]], q[:, idx["z_h"]] - cfg.hip_height_max))
    worst("torso_pitch", np.abs(q[:, idx["pitch"]]) - cfg.pitch_max)
    for side in ("left", "right"):
        thigh = q[:, idx["pitch"]] + q[:, idx[f"{side}_hip"]]
        shank = thigh + q[:, idx[f"{side}_knee"]]
        worst("thigh_angle", np.abs(thigh) - cfg.limb_angle_max)
        worst("shank_angle", np.abs(shank) - cfg.limb_angle_max)
        worst("min_knee_flexion", math.radians(cfg.knee_flex) - q[:, idx[f"{side}_knee"]])
        for j in ("hip", "knee"):
            worst("joint_rate", np.abs(v[:, idx[f"{side}_{j}"]]) - cfg.joint_rate_max)
    for k, name in enumerate(result.actuator_names):
        limit = cfg.wheel_torque_max if name == WHEEL else cfg.joint_torque_max
        worst("torque", np.abs(u[:, k]) - limit)
    if WHEEL in idx:
        worst("wheel_rate", np.abs(v[:, idx[WHEEL]]) - cfg.wheel_rate_max)
    worst("time_step", max(cfg.h_min - h, h - cfg.h_max))
    worst("step_length", max(cfg.step_min - d_s, d_s - cfg.step_max))
    if cfg.speed is not None:
        worst("fixed_speed", abs(d_s / ((N - 1) * h * math.sqrt(GRAVITY * LEG_LENGTH)) - cfg.speed))
    if cfg.step_length is not None:
        worst("fixed_step_length", abs(d_s / LEG_LENGTH - cfg.step_length))


def _check_periodicity(result: GaitResult, idx: dict, worst: _Worst) -> None:
    """Waypoint N = waypoint 1 with legs swapped (x_h advances; the wheel angle is cyclic)."""
    q, v = result.q, result.v
    swap = {"left_hip": "right_hip", "right_hip": "left_hip", "left_knee": "right_knee", "right_knee": "left_knee"}
    for name, j in idx.items():
        mirrored = idx[swap.get(name, name)]
        if name not in ("x_h", WHEEL):
            worst("periodicity_q", abs(q[-1, j] - q[0, mirrored]))
        worst("periodicity_v", abs(v[-1, j] - v[0, mirrored]))


def clearance_between_points(result: GaitResult, samples: int = 4000) -> dict[str, float]:
    """The swing clearance (11) between a hybrid gait's points: the swing foot's height along the collocation
    polynomial of q (the cubic Hermite spline through the knots' q and v) against c(s) at ``samples`` times of the
    single-support phase. ``min_gap`` [m] the lowest height above the curve (negative: below it), ``at_s`` where,
    ``fraction_below`` the share of the phase more than 0.1 mm below; ``min_gap_at_points`` the same at the points."""
    if result.impact is None:
        raise ValueError("a hybrid gait (its collocation polynomials) is needed; a contact-implicit gait has its waypoints only")
    cfg = result.config
    n = 2 * cfg.N + 1  # the single-support phase's points (a double-support phase follows them)
    robot = build_model(load_description(result.urdf))
    swing = 1  # leg 2, in foot_frames order
    t, T = result.t[:n], result.t[n - 1] - result.t[0]
    spline = CubicHermiteSpline(t[0::2], result.q[:n:2], result.v[:n:2], axis=0)
    ts = np.linspace(t[0], t[-1], samples)
    height = np.array([robot.foot_positions(q)[swing, 1] for q in spline(ts)])
    gap = height - _clearance((ts - t[0]) / T, cfg.clearance_max, cfg.clearance_scale)
    at_points = np.array([robot.foot_positions(q)[swing, 1] for q in result.q[:n]]) - _clearance((t - t[0]) / T, cfg.clearance_max,
                                                                                                  cfg.clearance_scale)
    k = int(np.argmin(gap))
    return {"min_gap": float(gap[k]), "at_s": float((ts[k] - t[0]) / T), "fraction_below": float((gap < -1e-4).mean()),
            "min_gap_at_points": float(at_points.min())}
