"""The Pinocchio model of a robot description, with a planar floating base at the hip.

Coordinates are *minimal*: one number per degree of freedom, in Pinocchio's velocity order, so
``q`` and ``v`` have the same length ``nv`` and ``dq/dt = v``. They are

    x_h, z_h, pitch, left_hip, left_knee, right_hip, right_knee[, wheel]

with x forward, z up and every angle a rotation about +y (a positive angle tips a link's distal
end backwards; knee flexion is positive). Pinocchio itself stores the continuous wheel joint as
(cos, sin); :meth:`ErnieModel.to_pinocchio_q` converts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import ConfigError
from .robot import FOOT_FRAMES, LEGS, WHEEL, RobotDescription, load_description, robot_description, with_motors

BASE_COORDINATES = ("x_h", "z_h", "pitch")
BASE_JOINT = "base"
GRAVITY = 9.81  # [m/s^2] Pinocchio's default, used throughout
LEG_LENGTH = 0.72  # [m] thigh + shank


def cost_of_transport(energy: float, mass: float, distance: float) -> float:
    """The specific cost of transport c_et = E / (m g d) [-]: energy E [J] spent by a robot of total mass
    m [kg] to travel d [m] (the paper's eq. for c_et; d is the step length d_s for one half step)."""
    return energy / (mass * GRAVITY * distance)


def froude_speed(distance: float, duration: float) -> float:
    """The normalized speed v* = d / (T sqrt(g l)) [-] of distance d [m] covered in T [s]."""
    return distance / (duration * math.sqrt(GRAVITY * LEG_LENGTH))


def planar_root_joint() -> pin.JointModelComposite:
    """Planar floating base at the hip: x forward (PX), z up (PZ), pitch about y (RY)."""
    root = pin.JointModelComposite(3)
    root.addJoint(pin.JointModelPX())
    root.addJoint(pin.JointModelPZ())
    root.addJoint(pin.JointModelRY())
    return root


@dataclass(eq=False)
class ErnieModel:
    """A robot description and the Pinocchio model built from it.

    ``B`` maps the actuator torques ``u`` (joint side, [N m], in ``actuator_names`` order) to
    generalized forces; ``reductions`` are the gear ratios N_r of those motors.
    """

    description: RobotDescription
    model: pin.Model
    coordinate_names: tuple[str, ...]
    actuator_names: tuple[str, ...]
    reductions: np.ndarray
    B: np.ndarray
    foot_frames: tuple[str, ...] = FOOT_FRAMES
    _data: pin.Data = field(init=False, repr=False)

    def __post_init__(self):
        self._data = self.model.createData()

    # sizes and indices -------------------------------------------------------------------
    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def nu(self) -> int:
        return len(self.actuator_names)

    @property
    def has_wheel(self) -> bool:
        return WHEEL in self.coordinate_names  # coordinate names drop the "_joint" suffix

    @property
    def total_mass(self) -> float:
        """[kg]"""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    def index(self, name: str) -> int:
        """Index of a coordinate (or velocity) by name."""
        try:
            return self.coordinate_names.index(name)
        except ValueError:
            raise ConfigError("coordinate", name, f"one of {list(self.coordinate_names)}") from None

    def foot_frame_id(self, foot: str) -> int:
        return self.model.getFrameId(foot)

    @property
    def leg_segments(self) -> tuple[float, float]:
        """(thigh, shank) lengths [m] of the left leg, from the model's joint and foot placements (the URDF)."""
        knee = self.model.getJointId(f"{LEGS[0]}_knee")
        foot = self.model.frames[self.foot_frame_id(self.foot_frames[0])]
        thigh = float(np.linalg.norm(self.model.jointPlacements[knee].translation))
        shank = float(np.linalg.norm(foot.placement.translation))
        return thigh, shank

    def swap_legs(self) -> np.ndarray:
        """Permutation matrix P with P q = q with the left and right legs exchanged."""
        perm = np.eye(self.nv)
        i = [self.index(f"{LEGS[0]}_{j}") for j in ("hip", "knee")]
        k = [self.index(f"{LEGS[1]}_{j}") for j in ("hip", "knee")]
        for a, b in zip(i, k):
            perm[[a, b]] = perm[[b, a]]
        return perm

    # coordinates -------------------------------------------------------------------------
    def to_pinocchio_q(self, q: np.ndarray) -> np.ndarray:
        """Minimal coordinates (length nv) to Pinocchio's configuration vector (length nq)."""
        q = np.asarray(q, dtype=float)
        out = np.empty(self.model.nq)
        for j in self.model.joints[1:]:
            if j.nq == j.nv:
                out[j.idx_q : j.idx_q + j.nq] = q[j.idx_v : j.idx_v + j.nv]
            else:  # revolute unbounded: (cos, sin)
                out[j.idx_q], out[j.idx_q + 1] = np.cos(q[j.idx_v]), np.sin(q[j.idx_v])
        return out

    def neutral(self) -> np.ndarray:
        """q = 0: torso upright, both legs straight down, hip at the origin."""
        return np.zeros(self.nv)

    # numeric Pinocchio (the reference the CasADi dynamics are tested against) ---------------
    def foot_positions(self, q: np.ndarray) -> np.ndarray:
        """World (x, z) of each foot, shape (2, 2), feet in ``foot_frames`` order [m]."""
        pin.framesForwardKinematics(self.model, self._data, self.to_pinocchio_q(q))
        return np.array([self._data.oMf[self.foot_frame_id(f)].translation[[0, 2]] for f in self.foot_frames])


def model_of(config) -> ErnieModel:
    """The model of a :class:`~ernie_rws.config.ProblemConfig`'s robot variant (kind, added mass, wheel radius,
    and the motors' rotor inertia, reflected through each gear ratio)."""
    return build_model(config_description(config, config.added_mass))


def config_description(config, mass: float) -> RobotDescription:
    """The description of ``config``'s robot variant with ``mass`` [kg] added: its kind and wheel radius, and
    every motor's rotor inertia ``config.rotor_inertia`` (the wheel's reduction ``config.wheel_reduction``)."""
    description = robot_description(config.robot, mass, config.wheel_radius)
    return with_motors(description, config.rotor_inertia, config.wheel_reduction)


def build_model(robot: RobotDescription | str | Path | None = None, *, kind: str = "base", mass: float = 10.0) -> ErnieModel:
    """Build the Pinocchio model of a description (or of the variant ``kind``/``mass``)."""
    if robot is None:
        robot = robot_description(kind, mass)
    elif not isinstance(robot, RobotDescription):
        robot = load_description(robot)
    model = pin.buildModelFromXML(robot.text, planar_root_joint(), BASE_JOINT)
    names: list[str] = [""] * model.nv
    for jid in range(1, model.njoints):
        joint, name = model.joints[jid], model.names[jid]
        if name == BASE_JOINT:
            names[joint.idx_v : joint.idx_v + 3] = BASE_COORDINATES
        else:
            names[joint.idx_v] = name.replace("_joint", "")
    actuator_names = tuple(a.joint.replace("_joint", "") for a in robot.actuators)
    B = np.zeros((model.nv, len(actuator_names)))
    armature = np.zeros(model.nv)
    for k, (name, actuator) in enumerate(zip(actuator_names, robot.actuators)):
        B[names.index(name), k] = 1.0
        armature[names.index(name)] = actuator.reflected_inertia
    model.armature = armature  # the rotors' reflected inertia: Pinocchio's crba, rnea and aba add it on the diagonal
    return ErnieModel(
        description=robot,
        model=model,
        coordinate_names=tuple(names),
        actuator_names=actuator_names,
        reductions=np.array([a.reduction for a in robot.actuators]),
        B=B,
    )
