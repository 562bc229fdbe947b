"""The constraints of the transcription, eqs. (3)-(11) and Table I, one function each.

Each function takes CasADi symbols of one or two waypoints and returns an expression; the
problem assembly (:mod:`ernie_rws.transcription.problem`) gives each its bounds and a name.
Contact variables per waypoint, in order: lam_x and lam_z of the left and right foot [N], then the
hardstop torque of the left and right knee [N m].
"""

from __future__ import annotations

import casadi as ca
import numpy as np

CONTACT_NAMES = ("left_foot_x", "left_foot_z", "right_foot_x", "right_foot_z", "left_knee_stop", "right_knee_stop")
# the contact variables with the legs swapped (left <-> right foot and knee): (2, 3, 0, 1, 5, 4)
SWAP_CONTACTS = tuple(CONTACT_NAMES.index(n.replace("left", "@").replace("right", "left").replace("@", "right")) for n in CONTACT_NAMES)


def clearance(s, c_max: float, k: float):
    """eq. (11)'s clipped and scaled parabola c(s) = min(C_max, k 4 C_max s (1 - s)) [m], s = t/T."""
    return np.minimum(c_max, k * 4.0 * c_max * np.asarray(s) * (1.0 - np.asarray(s)))


def contact_jacobian_T(J_feet, knee_idx: tuple[int, int], nv: int):
    """R^T of eq. (1): maps (foot forces, knee hardstop torques) to generalized forces."""
    knees = ca.DM.zeros(2, nv)
    knees[0, knee_idx[0]] = 1.0
    knees[1, knee_idx[1]] = 1.0
    return ca.vertcat(J_feet, knees).T


def backward_euler_position(q, q_prev, v, h):
    """eq. (3): q_i - q_{i-1} - h v_i = 0 [m, rad]."""
    return q - q_prev - h * v


def backward_euler_momentum(M, bias, v, v_prev, h, B, u, RT, lam):
    """eq. (4): M_i (v_i - v_{i-1}) + h (C_i v_i + G_i - B u_i - R_i^T lam_i) = 0 [N m s]."""
    return M @ (v - v_prev) + h * (bias - B @ u - RT @ lam)


def friction_cone(lam_x, lam_z, mu: float):
    """eq. (6), both sides: mu lam_z - lam_x >= 0 and mu lam_z + lam_x >= 0 [N]."""
    return ca.vertcat(mu * lam_z - lam_x, mu * lam_z + lam_x)


def foot_displacement_rate(p, p_prev, h):
    """Foot velocity of eq. (10) as the discrete displacement (p(q_i) - p(q_{i-1})) / h [m/s]."""
    return (p - p_prev) / h
