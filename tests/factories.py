"""Shared test gaits, built by factory functions (no optimiser needed).

:func:`synthetic_gait` is kinematically plausible, not optimal: the stance foot (leg 1, the left)
stays on the ground at x = 0 while the hip passes over it, the swing foot travels from one step
behind to one step ahead on a lifted arc, the torso stays upright and the wheel spins. Waypoint N
is waypoint 1 with the legs swapped, x_h advanced by the step length and the wheel angle advanced,
as in an optimised half step.
"""

from __future__ import annotations

import math

import numpy as np

from ernie_rws.config import ProblemConfig
from ernie_rws.model import build_model
from ernie_rws.result import GaitResult
from ernie_rws.robot import robot_description
from ernie_rws.transcription.energy import gait_energy

# (x, z) force of each foot [N], then the knee hardstop torques [N m], in the optimiser's order
CONTACT_NAMES = ("left_foot_x", "left_foot_z", "right_foot_x", "right_foot_z", "left_knee_stop", "right_knee_stop")
THIGH = SHANK = 0.36  # [m]


def leg_angles(foot_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two-link inverse kinematics, knee bent forward: absolute thigh angle and knee flexion [rad].

    ``foot_rel`` (n, 2) is the foot's (x, z) relative to the hip [m]; angles about +y, so a
    positive thigh angle puts the knee behind the hip.
    """
    x, z = foot_rel[:, 0], foot_rel[:, 1]
    r = np.hypot(x, z)
    cos_inner = (THIGH**2 + SHANK**2 - r**2) / (2 * THIGH * SHANK)
    knee = math.pi - np.arccos(np.clip(cos_inner, -1.0, 1.0))
    phi = np.arctan2(-x, -z)  # direction of the hip-to-foot line
    beta = np.arctan2(SHANK * np.sin(knee), THIGH + SHANK * np.cos(knee))
    return phi - beta, knee


def synthetic_gait(robot: str = "wheel", *, N: int = 20, step_length: float = 0.3, duration: float = 0.45,
                   hip_height: float = 0.64, lift: float = 0.06, wheel_rate: float = 12.0) -> GaitResult:
    """A plausible half step of ``robot`` ("base", "point-mass" or "wheel").

    step_length d_s [m], duration T [s], hip_height [m] at the ends of the step (it rises by 1 cm
    mid-step), lift: swing-foot apex [m], wheel_rate: mean wheel rate relative to the torso [rad/s].
    """
    config = ProblemConfig(robot=robot, N=N)
    model = build_model(robot_description(robot, config.added_mass, config.wheel_radius))
    names = model.coordinate_names
    t = np.linspace(0.0, duration, N)
    s = t / duration
    d = step_length
    x_h = -d / 2 + d * s
    z_h = hip_height + 0.01 * np.sin(np.pi * s)
    hip = np.column_stack([x_h, z_h])
    stance = np.zeros((N, 2))
    swing = np.column_stack([-d + 2 * d * s, lift * np.sin(np.pi * s)])
    q = np.zeros((N, model.nv))
    q[:, names.index("x_h")], q[:, names.index("z_h")] = x_h, z_h
    for leg, foot in (("left", stance), ("right", swing)):
        thigh, knee = leg_angles(foot - hip)
        q[:, names.index(f"{leg}_hip")] = thigh  # upright torso: absolute = relative angle
        q[:, names.index(f"{leg}_knee")] = knee
    if "wheel" in names:  # (ErnieModel.has_wheel looks for "wheel_joint", which the names drop)
        # a rate that swings about its mean and ends where it began (only the rate is periodic)
        w = names.index("wheel")
        q[:, w] = wheel_rate * t + (wheel_rate * duration / (2 * np.pi)) * np.sin(2 * np.pi * s)
    v = np.gradient(q, t, axis=0)

    nu = model.nu
    u = np.zeros((N, nu))
    for k, name in enumerate(model.actuator_names):
        amp = 5.0 if name == "wheel" else (15.0 if name.endswith("hip") else 8.0)
        u[:, k] = amp * np.sin(2 * np.pi * s + 0.7 * k)
    weight = model.total_mass * 9.81
    lam = np.zeros((N, len(CONTACT_NAMES)))
    lam[:, CONTACT_NAMES.index("left_foot_z")] = weight * (1.0 + 0.15 * np.cos(2 * np.pi * s))
    lam[:, CONTACT_NAMES.index("left_foot_x")] = 0.2 * weight * np.cos(np.pi * s)

    resistive = config.ra_over_kt2 / model.reductions**2
    eta_neg = np.array([config.eta_neg_wheel if a == "wheel" else config.eta_neg_limbs for a in model.actuator_names])
    h = float(t[1] - t[0])
    energy, per_motor = gait_energy(u, v, h, model.B, resistive, config.eta_pos, eta_neg)
    smooth, _ = gait_energy(u, v, h, model.B, resistive, config.eta_pos, eta_neg, config.eta_band)
    mgd = model.total_mass * 9.81 * d
    return GaitResult(
        config=config, t=t, q=q, v=v, u=u, lam=lam,
        coordinate_names=names, actuator_names=model.actuator_names, contact_names=CONTACT_NAMES,
        foot_frames=model.foot_frames, urdf=model.description.text, total_mass=model.total_mass,
        success=False, status="synthetic", iterations=0, solve_time=0.0,
        complementarity_residual=float("nan"), violations={},
        energy=energy, energy_per_motor=per_motor,
        cost_of_transport=energy / mgd, cost_of_transport_smooth=smooth / mgd,
        seed="synthetic",
    )
