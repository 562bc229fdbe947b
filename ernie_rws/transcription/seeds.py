"""Initial guesses: a built-in inverted-pendulum walk, and warm starts from earlier results.

The built-in seed (PROBLEM.md, "known to matter"): the hip vaults over the stance foot on the arc of
the stance leg held at the minimum knee flexion, timed like an inverted pendulum (slow at the top,
fast at the ends) so that gravity rather than the motors does most of the work; the swing foot
follows the clearance curve plus a margin; both legs by two-link inverse kinematics. Torques and
the stance foot's force are fitted to eq. (4) by least squares at waypoints 2..N; waypoint 1 takes
them from waypoint N through the leg swap (periodicity), so that at waypoint 1 the trailing foot
carries the load and the leading foot has just touched down (the transfer of support).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..config import ProblemConfig
from ..model import GRAVITY, LEG_LENGTH, ErnieModel
from .constraints import CONTACT_NAMES, SWAP_CONTACTS, clearance
from .energy import motor_constants

if TYPE_CHECKING:
    from ..result import GaitResult

DEFAULT_STEP = 0.45  # [m] step length of the seed when the problem leaves it free
DEFAULT_SPEED = 0.2  # [-] normalized speed of the seed when the problem leaves it free
SWING_MARGIN = 0.02  # [m] above the clearance curve
STANCE_MARGIN = 2.0  # [deg] stance knee flexion above K_flex (the optimum holds it at K_flex)


class Start(str, Enum):
    """Where a solve starts from, which picks its plan (``Seed.start``; the transcription's ``HOMOTOPY``)."""

    COLD = "cold"  # a constructed guess
    NEIGHBOUR = "neighbour"  # a neighbouring optimum
    # a neighbouring optimum that satisfies this problem's constraints as it is (another regeneration or
    # rate rule, a point mass with the wheel idling)
    FEASIBLE = "feasible"
    DUAL = "dual"  # a neighbouring optimum with its IPOPT multipliers (the solver's choice, not a seed's)
    DUAL_FEASIBLE = "dual-feasible"  # a feasible point with its multipliers


COLD, NEIGHBOUR, FEASIBLE = Start.COLD, Start.NEIGHBOUR, Start.FEASIBLE


@dataclass
class Seed:
    """An initial guess; ``label`` says where it came from (recorded in the result).

    ``start`` picks the solver's plan: ``"cold"`` for a constructed guess (the full homotopy from a
    wide relaxation), ``"neighbour"`` for a neighbouring optimum (another speed, step length, mass
    or variant), which starts near the end of the homotopy, or ``"feasible"`` for a point that already
    satisfies this problem's constraints (only the cost differs), which starts at the final relaxation
    so that the solve cannot leave its basin through a wider one. ``duals``, when the neighbour shares
    the problem's layout, are IPOPT's multipliers at its optimum (bounds, constraints) for a
    primal-dual warm start.
    """

    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    lam: np.ndarray
    h: float
    label: str
    start: Start = COLD
    duals: tuple[np.ndarray, np.ndarray] | None = None
    # the hybrid transcription's further variables: accelerations at the points, the velocity after the
    # impact and the touchdown impulse (None for the contact-implicit one)
    a: np.ndarray | None = None
    v_plus: np.ndarray | None = None
    impulse: np.ndarray | None = None
    pin_slack: np.ndarray | None = None  # (N, 4) the pin's slacks by interval [m/s] (None: zero)
    # with a double-support phase (its points follow the single-support phase's in q, v, a, u; lam has the touched-down
    # foot's force as columns 2-3 and the impulse the stance foot's as entries 2-3): its interval's duration [s] and its
    # pin's slacks (N_d, 8)
    h_double: float | None = None
    pin_slack_double: np.ndarray | None = None


def _leg_ik(dx: np.ndarray, dz: np.ndarray, min_flex: float, segments: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Absolute thigh angle and knee flexion placing the foot at (dx, dz) from the hip (dz < 0).

    Angles about +y: a positive thigh angle swings the foot backwards; the knee bends forwards.
    """
    thigh, shank = segments  # [m]
    r = np.sqrt(dx**2 + dz**2)
    r = np.minimum(r, (thigh + shank) * math.cos(min_flex / 2))
    cos_k = (r**2 - thigh**2 - shank**2) / (2 * thigh * shank)
    flex = np.arccos(np.clip(cos_k, -1.0, 1.0))
    # direction of the hip-to-foot line, measured like the joints (0 = straight down, + = backwards)
    line = np.arctan2(-dx, -dz)
    # the thigh leans forward of that line by the interior angle at the hip
    alpha = np.arcsin(np.clip(shank * np.sin(flex) / r, -1.0, 1.0))
    return line - alpha, flex


def _fit_controls(robot: ErnieModel, q, v, h, config: ProblemConfig) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares u and stance-foot force from eq. (4) at waypoints 2..N; waypoint 1 by periodicity."""
    model, data = robot.model, robot.model.createData()
    N, nu = q.shape[0], robot.nu
    u = np.zeros((N, nu))
    lam = np.zeros((N, len(CONTACT_NAMES)))
    fid = robot.foot_frame_id(robot.foot_frames[0])
    for i in range(1, N):
        qp = robot.to_pinocchio_q(q[i])
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.nonLinearEffects(model, data, qp, v[i])
        pin.computeJointJacobians(model, data, qp)
        pin.framesForwardKinematics(model, data, qp)
        J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[[0, 2], :]
        # M (v_i - v_{i-1}) / h + b = B u + J^T lam
        A = np.hstack([robot.B, J.T])
        sol, *_ = np.linalg.lstsq(A, M @ (v[i] - v[i - 1]) / h + b, rcond=None)
        u[i] = sol[:nu]
        lam[i, 0:2] = sol[nu:]
    umax = motor_constants(config, robot).torque_max
    u = np.clip(u, -0.9 * umax, 0.9 * umax)
    lam[:, 1] = np.maximum(lam[:, 1], config.lambda_min + 5.0)
    lam[:, 0] = np.clip(lam[:, 0], -0.8 * config.mu * lam[:, 1], 0.8 * config.mu * lam[:, 1])
    # waypoint 1 is waypoint N with the legs swapped: the trailing (right) foot still carries the
    # load, the leading foot has just touched down without force; eq. (4) does not involve it
    u[0] = robot.B.T @ robot.swap_legs() @ robot.B @ u[-1]
    lam[0] = lam[-1, list(SWAP_CONTACTS)]
    return u, lam


def _pendulum_angles(theta0: float, radius: float, duration: float, N: int) -> np.ndarray:
    """Leg angle theta(t) at N even times of an inverted pendulum theta'' = (g / r) sin(theta)
    that vaults from -theta0 to +theta0 in ``duration``, symmetric about the top [rad]."""
    theta = np.linspace(-theta0, theta0, 2001)
    k = 2.0 * GRAVITY / radius

    def times(rate_top):
        dt = 1.0 / np.sqrt(rate_top**2 + k * (1.0 - np.cos(theta)))
        return np.concatenate([[0.0], np.cumsum(0.5 * (dt[1:] + dt[:-1]) * np.diff(theta))])

    lo, hi = 1e-6, 1e3  # [rad/s] angular rate at the top: bisection for the step's duration
    if times(hi)[-1] > duration or theta0 <= 0.0:
        return np.linspace(-theta0, theta0, N)
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if times(mid)[-1] > duration else (lo, mid)
    t = times(math.sqrt(lo * hi))
    return np.interp(np.linspace(0.0, t[-1], N), t, theta)


def pendulum_seed(config: ProblemConfig, robot: ErnieModel, step: float | None = None, speed: float | None = None, *,
                  hip_drop: float = 0.0, pitch: float = 0.0, timing: float = 0.0) -> Seed:
    """The built-in seed: an inverted-pendulum walk at the problem's speed or step length.

    ``step`` [m] and ``speed`` [-] replace the seed's defaults where the problem leaves them free.
    The perturbations of a multi-start search (all zero: the built-in seed, bit for bit):
    ``hip_drop`` [m] lowers the hip path by up to this much at mid-step (a bump 4 s (1 - s)), the
    legs following by inverse kinematics; ``pitch`` [rad] tilts the torso by a constant angle (the
    hip joints, relative to the torso, compensate so that the thighs keep their absolute angles);
    ``timing`` [-] in (-1, 1) warps the phase, s -> s + timing s (1 - s): positive values move
    mid-stance earlier (and the swing foot's progression with it).
    """
    N = config.N
    vel_scale = math.sqrt(GRAVITY * LEG_LENGTH)
    if config.step_length is not None:
        d_s = config.step_length * LEG_LENGTH
    else:
        d_s = DEFAULT_STEP if step is None else step
    vstar = config.speed if config.speed is not None else (DEFAULT_SPEED if speed is None else speed)
    h = float(np.clip(d_s / (vstar * vel_scale) / (N - 1), config.h_min, config.h_max))
    k_stance = math.radians(config.knee_flex + STANCE_MARGIN)
    reach = sum(robot.leg_segments) * math.cos(k_stance / 2)  # hip to foot with the knee at k_stance

    s = np.linspace(0.0, 1.0, N)
    stance_x = d_s / 2  # the hip goes from x = 0 to d_s over the stance foot at d_s / 2 ...
    theta = _pendulum_angles(math.asin(min(stance_x / reach, 0.99)), reach, (N - 1) * h, N)
    if timing:
        s = s + timing * s * (1.0 - s)  # monotone for |timing| < 1; the ends stay put
        theta = np.interp(s, np.linspace(0.0, 1.0, N), theta)
    x_h = stance_x + reach * np.sin(theta)
    z_h = reach * np.cos(theta)
    if hip_drop:
        z_h = z_h - hip_drop * 4 * s * (1 - s)
    z_h = np.clip(z_h, config.hip_height_min + 0.005, config.hip_height_max - 0.005)
    smooth = s * s * (3 - 2 * s)
    swing_x = -d_s / 2 + smooth * 2 * d_s  # ... while the swing foot goes from -d_s/2 to 3 d_s/2
    lift = clearance(s, config.clearance_max, config.clearance_scale) if config.clearance else 0.05 * 4 * s * (1 - s)
    swing_z = lift + SWING_MARGIN * 4 * s * (1 - s)

    th1, k1 = _leg_ik(stance_x - x_h, -z_h, 0.999 * k_stance, robot.leg_segments)
    th2, k2 = _leg_ik(swing_x - x_h, swing_z - z_h, 0.999 * k_stance, robot.leg_segments)
    q = np.zeros((N, robot.nv))
    q[:, robot.index("x_h")] = x_h
    q[:, robot.index("z_h")] = z_h
    q[:, robot.index("left_hip")] = th1
    q[:, robot.index("left_knee")] = np.maximum(k1, k_stance)
    q[:, robot.index("right_hip")] = th2
    q[:, robot.index("right_knee")] = np.maximum(k2, k_stance)
    if pitch:
        q[:, robot.index("pitch")] = pitch
        q[:, robot.index("left_hip")] -= pitch
        q[:, robot.index("right_hip")] -= pitch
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
    duals = None
    if result.duals is not None and result.N == N and tuple(result.actuator_names) == tuple(robot.actuator_names):
        duals = result.duals
    if config.speed is not None:
        h_new = d_s / (config.speed * math.sqrt(GRAVITY * LEG_LENGTH)) / (N - 1)
        v *= h / h_new
        h = h_new
    h = float(np.clip(h, config.h_min, config.h_max))
    return Seed(q, v, u, lam, h, f"result:{result.config.key()}", NEIGHBOUR, duals)
