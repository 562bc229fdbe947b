"""Where a gait's energy goes (issue 20, item 5): eqs. (12)-(13) by motor, by term and by phase, under
each rate rule of eq. (14), and the wheel's rate against its limit.

The wheel's own dynamics make the two rules' accounts of its motor exact to compare. Its mass sits on
the hip axis, so with I = m_w r^2 and its absolute rate omega = (torso pitch rate p) + (its rate w relative
to the torso), backward Euler gives I (omega_i - omega_{i-1}) = h u_i. Summed over a half step (omega
periodic), the trapezoid rule books the wheel motor's mechanical energy as -h sum u_i (p_{i-1} + p_i) / 2,
whatever I is, while w_i = v_i books :func:`wheel_rule_gap` more: h^2 sum u_i^2 / (2 I) (the backward-Euler
damping of the wheel's spin) minus h sum u_i (p_i - p_{i-1}) / 2.

The phases: the touchdown interval, the one interval of the half step with the largest velocity jump
|v_i - v_{i-1}| (the transfer of support happens inside one backward-Euler interval), and the rest
(single support). Under the trapezoid rule that interval's motor rate is the mean of the rates
before and after the jump; under w_i = v_i it is the rate the dynamics move the joints at.
"""

from __future__ import annotations

import numpy as np

from ..config import RATE_RULES
from ..model import ErnieModel
from ..result import GaitResult
from ..transcription.energy import WHEEL_JOINT_NAME, motor_constants, motor_rates

TERMS = ("resistive", "positive", "negative")  # R u^2, eta_pos max(u w, 0), eta_neg min(u w, 0) [J]


def touchdown_interval(result: GaitResult) -> int:
    """Index i (1..N-1) of the interval (waypoints i-1, i) with the largest velocity jump (joints and torso)."""
    dv = np.linalg.norm(np.diff(result.v, axis=0), axis=1)
    return int(np.argmax(dv)) + 1


def energy_breakdown(result: GaitResult, robot: ErnieModel) -> dict:
    """E [J] by rate rule, motor, term (:data:`TERMS`) and phase (``"touchdown"``, ``"single support"``).

    ``{"touchdown_interval": i, rule: {motor: {term: {phase: E}}}}``; the sum over everything of one rule
    is the gait's energy under that rule (``result.energy_by_rule``).
    """
    m = motor_constants(result.config, robot)
    u = np.asarray(result.u, dtype=float)[1:]
    i_td = touchdown_interval(result)
    phase = np.full(len(u), "single support", dtype=object)
    phase[i_td - 1] = "touchdown"
    out: dict = {"touchdown_interval": i_td}
    for rule in RATE_RULES:
        mech = u * motor_rates(result.v, robot.B, rule)
        terms = {"resistive": m.resistive * u * u, "positive": m.eta_pos * np.maximum(mech, 0.0),
                 "negative": m.eta_neg * np.minimum(mech, 0.0)}
        out[rule] = {motor: {term: {ph: float(result.h * values[phase == ph, k].sum()) for ph in ("touchdown", "single support")}
                             for term, values in terms.items()}
                     for k, motor in enumerate(robot.actuator_names)}
    return out


def wheel_rate_peak(result: GaitResult, robot: ErnieModel) -> dict:
    """The wheel's largest |rate| relative to the torso, against its limit: at the waypoints (what the
    bound constrains) and as each rule's motor rate [rad/s], and the fraction of the limit [-]."""
    k = list(robot.actuator_names).index(WHEEL_JOINT_NAME)
    limit = float(result.config.wheel_rate_max)
    waypoints = float(np.abs(np.asarray(result.v) @ robot.B[:, k]).max())
    out = {"limit": limit, "waypoints": waypoints, "fraction": waypoints / limit}
    for rule in RATE_RULES:
        out[rule] = float(np.abs(motor_rates(result.v, robot.B, rule)[:, k]).max())
    return out


def wheel_rule_gap(result: GaitResult, robot: ErnieModel) -> dict[str, float]:
    """The wheel motor's mechanical energy under w_i = v_i minus under the trapezoid rule [J], and its two parts:
    ``"inertia"`` h^2 sum u_i^2 / (2 m_w r^2) and ``"torso"`` -h sum u_i (p_i - p_{i-1}) / 2 (p: torso pitch rate)."""
    k = list(robot.actuator_names).index(WHEEL_JOINT_NAME)
    u, h = np.asarray(result.u, dtype=float)[1:, k], float(result.h)
    pitch = np.asarray(result.v, dtype=float)[:, robot.index("pitch")]
    inertia = result.config.added_mass * result.config.wheel_radius ** 2
    mech = {rule: float(h * np.sum(u * motor_rates(result.v, robot.B, rule)[:, k])) for rule in RATE_RULES}
    return {"gap": mech["backward-euler"] - mech["trapezoid"], "inertia": float(h * h * np.sum(u * u) / (2.0 * inertia)),
            "torso": float(-h * np.sum(u * np.diff(pitch)) / 2.0)}
