"""Seeds in which the reaction wheel is actually used (a gait in which it idles is another local optimum).

The paper attributes the wheel's gains to a strong wheel torque shortly before touchdown, the
momentum being recharged earlier in the step. These seeds impose such a torque profile on the
built-in seed (or on a neighbour's result) with a wheel rate consistent with it.
"""

from __future__ import annotations

import numpy as np

from ..config import ProblemConfig
from ..model import build_model
from ..result import GaitResult
from ..robot import robot_description, wheel_axle_inertia
from ..seed import Seed, pendulum_seed, seed_from_result

KICK_CENTRE, RECHARGE_CENTRE, WIDTH = 0.85, 0.4, 0.15  # [-] fractions of the step
AMPLITUDE = 0.6  # of the torque and rate limits


def _bump(s: np.ndarray, centre: float, width: float) -> np.ndarray:
    x = np.clip((s - centre) / width, -1.0, 1.0)
    return np.cos(0.5 * np.pi * x) ** 2


def wheel_torque_profile(config: ProblemConfig, N: int, h: float, sign: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Wheel torque [N m] and relative rate [rad/s] of a kick before touchdown with an earlier recharge.

    The two bumps have equal impulse, so the wheel rate is periodic over the step.
    """
    s = np.linspace(0.0, 1.0, N)
    shape = _bump(s, KICK_CENTRE, WIDTH) - _bump(s, RECHARGE_CENTRE, WIDTH)
    shape -= shape.mean()
    inertia = wheel_axle_inertia(config.added_mass, config.wheel_radius)
    rate_shape = np.concatenate([[0.0], np.cumsum(shape[1:]) * h]) / inertia
    rate_shape -= 0.5 * (rate_shape.max() + rate_shape.min())
    scale = AMPLITUDE * min(config.wheel_torque_max / np.abs(shape).max(), config.wheel_rate_max / np.abs(rate_shape).max())
    return sign * scale * shape, sign * scale * rate_shape


def wheel_seeds(config: ProblemConfig, from_result: GaitResult | None = None) -> list[tuple[str, Seed]]:
    """Labelled seeds with the wheel kicking before touchdown, and kicking the other way."""
    if not config.has_wheel:
        return []
    robot = build_model(robot_description(config.robot, config.added_mass, config.wheel_radius))
    base = pendulum_seed(config, robot) if from_result is None else seed_from_result(from_result, config, robot)
    iw = robot.index("wheel")
    ku = robot.actuator_names.index("wheel")
    seeds = []
    for sign, label in ((1.0, "wheel-kick"), (-1.0, "wheel-kick-reversed")):
        u_w, w = wheel_torque_profile(config, config.N, base.h, sign)
        q, v, u = base.q.copy(), base.v.copy(), base.u.copy()
        v[:, iw] = w
        q[:, iw] = np.concatenate([[0.0], np.cumsum(w[1:]) * base.h])  # eq. (3)
        u[:, ku] = u_w
        full = f"{label}:{'result' if from_result is not None else 'pendulum'}"
        seeds.append((full, Seed(q, v, u, base.lam.copy(), base.h, full)))
    return seeds


def idle_wheel_seed(baseline: GaitResult, config: ProblemConfig) -> Seed:
    """The point-mass gait ``baseline`` as a wheel gait whose wheel idles (u_w = 0, no absolute spin).

    With no torque the wheel keeps its absolute angular velocity (zero here), so it exerts nothing on
    the torso and costs nothing: the point-mass optimum is a feasible wheel gait of equal cost (the
    wheel's relative rate is minus the torso's pitch rate). A wheel optimum above its point-mass
    baseline is therefore a local optimum, and this seed leads out of it.
    """
    robot = build_model(robot_description(config.robot, config.added_mass, config.wheel_radius))
    seed = seed_from_result(baseline, config, robot)
    iw, ip, ku = robot.index("wheel"), robot.index("pitch"), robot.actuator_names.index("wheel")
    seed.q[:, iw] = -(seed.q[:, ip] - seed.q[0, ip])
    seed.v[:, iw] = -seed.v[:, ip]
    seed.u[:, ku] = 0.0
    seed.label = f"idle-wheel:{baseline.config.key()}"
    return seed
