"""The electrical energy model, eqs. (12)-(14) of the paper, for numpy arrays and CasADi symbols.

Per motor with gear ratio N_r, joint-side torque u [N m] and joint rate w [rad/s]:

    P = R_a / (k_t N_r)^2 u^2 + eta(u w) u w                                   (12)

(eq. 12 writes N_v; it means N_r, and in SI units k_v = k_t, so the second term is u w).
eta is eta_pos for positive and eta_neg for negative work (13). In the NLP the switch enters either
exactly, through a slack s >= max(u w, 0) (:func:`split_power`, the default), or as the paper's C1
cubic blend over |u w| < delta (:func:`eta_blend`). The rates use the trapezoid rule,
w_i = B^T (v_{i-1} + v_i) / 2 (14), or, as a variant consistent with backward Euler, w_i = B^T v_i;
E = h sum_{i=2..N} sum_motors P_i.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ConfigError
from ..robot import WHEEL

WHEEL_JOINT_NAME = WHEEL  # the wheel motor's name among the actuators (coordinate names drop '_joint')


def _is_symbolic(x) -> bool:
    return isinstance(x, (ca.SX, ca.MX, ca.DM))


def eta_blend(power, eta_pos, eta_neg, delta: float):
    """eq. (13) smoothed: eta_neg below -delta, eta_pos above +delta, a C1 cubic between [-]."""
    s = (power + delta) / (2.0 * delta)
    if _is_symbolic(power):
        s = ca.fmin(ca.fmax(s, 0.0), 1.0)
    else:
        s = np.clip(s, 0.0, 1.0)
    return eta_neg + (eta_pos - eta_neg) * s * s * (3.0 - 2.0 * s)


def eta_sharp(power, eta_pos, eta_neg):
    """eq. (13) as written: eta_pos for u w > 0, eta_neg for u w < 0 [-]."""
    return np.where(np.asarray(power) > 0.0, eta_pos, eta_neg)


def motor_power(u, w, resistive, eta_pos, eta_neg, delta: float | None):
    """eq. (12) elementwise [W]: ``resistive`` = R_a / (k_t N_r)^2 [W/(N m)^2] per motor.

    ``delta=None`` evaluates the sharp switch (numpy only).
    """
    mech = u * w
    eta = eta_sharp(mech, eta_pos, eta_neg) if delta is None else eta_blend(mech, eta_pos, eta_neg, delta)
    return resistive * u * u + eta * mech


def split_power(u, w, s, resistive, eta_pos, eta_neg):
    """eq. (12)-(13) with the exact split [W]: R u^2 + eta_neg u w + (eta_pos - eta_neg) s.

    With s >= 0 and s >= u w (constraints of the NLP) and eta_pos >= eta_neg, the minimum over s is
    at s = max(u w, 0), where this equals eq. (12) with the sharp switch of (13).
    """
    return resistive * u * u + eta_neg * u * w + (eta_pos - eta_neg) * s


def trapezoid_rates(v: np.ndarray, B: np.ndarray) -> np.ndarray:
    """eq. (14): w_i = B^T (v_{i-1} + v_i) / 2 for i = 2..N, shape (N - 1, nu) [rad/s]."""
    return 0.5 * (v[:-1] + v[1:]) @ B


def motor_rates(v, B, rule: str = "trapezoid"):
    """Motor rates w_i, i = 2..N, shape (N - 1, nu) [rad/s]: eq. (14)'s ``"trapezoid"`` rule or
    ``"backward-euler"`` (w_i = B^T v_i, the rate backward Euler moves the joints at over interval i)."""
    v, B = np.asarray(v, dtype=float), np.asarray(B, dtype=float)
    if rule == "trapezoid":
        return trapezoid_rates(v, B)
    if rule == "backward-euler":
        return v[1:] @ B
    raise ConfigError("rate_rule", rule, "one of ['trapezoid', 'backward-euler']")


def gait_energy(u, v, h, B, resistive, eta_pos, eta_neg, delta: float | None = None,
                rule: str = "trapezoid") -> tuple[float, np.ndarray]:
    """Energy of a sampled gait (numpy): total [J] and per motor [J].

    ``u`` (N, nu), ``v`` (N, nv); waypoint 1's torque does not enter (the sum runs i = 2..N).
    ``eta_pos``/``eta_neg``/``resistive`` are per-motor arrays (or scalars); ``rule`` the rate rule.
    """
    u = np.asarray(u, dtype=float)
    w = motor_rates(v, B, rule)
    power = motor_power(u[1:], w, np.asarray(resistive), np.asarray(eta_pos), np.asarray(eta_neg), delta)
    per_motor = h * power.sum(axis=0)
    return float(per_motor.sum()), per_motor


@dataclass(frozen=True)
class MotorConstants:
    """Per motor, in the robot's actuator order: the constants of eqs. (12)-(13) and Table I's limit."""

    resistive: np.ndarray  # R_a / (k_t N_r)^2 [W/(N m)^2]
    eta_pos: float  # efficiency of positive work [-]
    eta_neg: np.ndarray  # regenerative efficiency [-]
    torque_max: np.ndarray  # [N m]


def motor_reductions(config, robot) -> np.ndarray:
    """Gear ratio N_r of each motor of ``robot`` [-]: the robot description's, but the wheel motor's
    replaced by ``config.wheel_reduction`` when that is set (eq. (14) as printed: 91 on every motor)."""
    reductions = np.asarray(robot.reductions, dtype=float).copy()
    if config.wheel_reduction is not None:
        wheel = np.array([name == WHEEL_JOINT_NAME for name in robot.actuator_names])
        reductions[wheel] = float(config.wheel_reduction)
    return reductions


def motor_constants(config, robot) -> MotorConstants:
    """The motors of ``robot`` under ``config``: the wheel motor has the wheel's eta_neg and torque
    limit, every limb motor the limbs'; the gear ratios from :func:`motor_reductions`."""
    wheel = np.array([name == WHEEL_JOINT_NAME for name in robot.actuator_names])
    return MotorConstants(
        resistive=config.ra_over_kt2 / motor_reductions(config, robot) ** 2,
        eta_pos=float(config.eta_pos),
        eta_neg=np.where(wheel, config.eta_neg_wheel, config.eta_neg_limbs).astype(float),
        torque_max=np.where(wheel, config.wheel_torque_max, config.joint_torque_max).astype(float),
    )
