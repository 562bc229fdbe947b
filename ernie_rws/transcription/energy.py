"""The electrical energy model, eqs. (12)-(14) of the paper, for numpy arrays and CasADi symbols.

Per motor with gear ratio N_r, joint-side torque u [N m] and joint rate w [rad/s]:

    P = R_a / (k_t N_r)^2 u^2 + eta(u w) u w                                   (12)

(eq. 12 writes N_v; it means N_r, and in SI units k_v = k_t, so the second term is u w).
eta is eta_pos for positive and eta_neg for negative work (13), joined over |u w| < delta by a C1
cubic. The rates use the trapezoid rule, w_i = B^T (v_{i-1} + v_i) / 2 (14), and
E = h sum_{i=2..N} sum_motors P_i.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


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


def trapezoid_rates(v: np.ndarray, B: np.ndarray) -> np.ndarray:
    """eq. (14): w_i = B^T (v_{i-1} + v_i) / 2 for i = 2..N, shape (N - 1, nu) [rad/s]."""
    return 0.5 * (v[:-1] + v[1:]) @ B


def gait_energy(u, v, h, B, resistive, eta_pos, eta_neg, delta: float | None = None) -> tuple[float, np.ndarray]:
    """Energy of a sampled gait (numpy): total [J] and per motor [J].

    ``u`` (N, nu), ``v`` (N, nv); waypoint 1's torque does not enter (the sum runs i = 2..N).
    ``eta_pos``/``eta_neg``/``resistive`` are per-motor arrays (or scalars).
    """
    u = np.asarray(u, dtype=float)
    w = trapezoid_rates(np.asarray(v, dtype=float), np.asarray(B, dtype=float))
    power = motor_power(u[1:], w, np.asarray(resistive), np.asarray(eta_pos), np.asarray(eta_neg), delta)
    per_motor = h * power.sum(axis=0)
    return float(per_motor.sum()), per_motor
