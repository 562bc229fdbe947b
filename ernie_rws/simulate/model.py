"""The robot in MuJoCo, built from the same URDF text as the optimiser's Pinocchio model.

:func:`build_mujoco` takes a :class:`~ernie_rws.robot.RobotDescription` (the one source of the
robot) and adds only what MuJoCo needs and the URDF does not say:

- ``<mujoco><compiler fusestatic="false"/></mujoco>`` in the URDF text: MuJoCo's URDF import fuses
  jointless bodies by default (the torso into the world, the massless foot links into the shanks);
- a planar root on the torso, added with :class:`mujoco.MjSpec`: slide x, slide z, hinge y, in that
  order, at the hip (the torso frame's origin) - Pinocchio's PX, PZ, RY composite;
- a small sphere at each foot frame (the point feet), the only collision geoms, against a floor
  plane lowered by the sphere's radius so that a resting foot point is at z = 0 as in the plan;
- torque actuators on every transmission of the URDF, saturating at Table I's limits;
- the knee hardstops of the URDF (``lower="0"``) as joint limits;
- contact parameters as documented defaults in :class:`SimOptions`.

With these, M(q), the bias C(q, v) v + G(q) and the foot positions equal Pinocchio's to rounding
(``tests/test_simulate_model.py``). Coordinates are addressed by name through :class:`MujocoRobot`, in
the toolkit's order (``ErnieModel.coordinate_names``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from lxml import etree

from ..errors import ConfigError
from ..model import BASE_COORDINATES, ErnieModel, build_model
from ..robot import FOOT_FRAMES, WHEEL_JOINT, RobotDescription

ROOT_JOINTS = (("x_h", mujoco.mjtJoint.mjJNT_SLIDE, (1.0, 0.0, 0.0)),
               ("z_h", mujoco.mjtJoint.mjJNT_SLIDE, (0.0, 0.0, 1.0)),
               ("pitch", mujoco.mjtJoint.mjJNT_HINGE, (0.0, 1.0, 0.0)))
FLOOR, TERRAIN = "floor", "terrain"
TERRAIN_HALF_SIZE = (50.0, 1.0, 0.5)  # [m] half sizes of the terrain box


@dataclass(frozen=True)
class SimOptions:
    """MuJoCo settings of the simulation (units in brackets).

    timestep [s]: 2e-4 (the impacts are resolved over tens of steps).
    foot_radius [m]: radius of the foot spheres (point feet; the floor is lowered by it).
    mu [-]: foot-floor sliding friction (the configuration's mu, 0.9, by default).
    impratio [-]: 10; with MuJoCo's default 1 the stance foot creeps at impact.
    cone: ``"elliptic"`` friction cones; integrator: ``"implicitfast"``.
    solref: contact (time constant [s], damping ratio [-]); MuJoCo's default (0.02, 1) is soft for a
        2e-4 s step, a 5 ms constant keeps penetration under 1 mm.
    torso_mass_error [kg]: added to the torso's mass in the plant only (robustness study), at the
        torso's centre of mass.
    """

    timestep: float = 2e-4
    foot_radius: float = 0.005
    mu: float = 0.9
    impratio: float = 10.0
    cone: str = "elliptic"
    integrator: str = "implicitfast"
    solref: tuple[float, float] = (0.002, 1.0)
    solimp: tuple[float, ...] = (0.95, 0.99, 0.0005, 0.5, 2.0)
    torso_mass_error: float = 0.0

    def __post_init__(self):
        for name in ("timestep", "foot_radius", "mu", "impratio"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ConfigError(f"SimOptions.{name}", value, "a finite number > 0")
        if self.cone not in ("elliptic", "pyramidal"):
            raise ConfigError("SimOptions.cone", self.cone, "'elliptic' or 'pyramidal'")
        if self.integrator not in ("implicitfast", "implicit", "Euler", "RK4"):
            raise ConfigError("SimOptions.integrator", self.integrator, "one of implicitfast, implicit, Euler, RK4")


def mujoco_urdf_text(urdf_text: str) -> str:
    """The URDF text with ``<mujoco><compiler fusestatic="false" .../></mujoco>`` inserted."""
    root = etree.fromstring(urdf_text.encode(), parser=etree.XMLParser(remove_blank_text=True, resolve_entities=False,
                                                                         no_network=True))
    for old in root.findall("mujoco"):
        root.remove(old)
    mj = etree.SubElement(root, "mujoco")
    etree.SubElement(mj, "compiler", fusestatic="false", discardvisual="true", balanceinertia="false", autolimits="true")
    return etree.tostring(root).decode()


@dataclass(eq=False)
class MujocoRobot:
    """A compiled MuJoCo model of a robot description, with name-based index maps.

    ``qpos_index[k]``, ``dof_index[k]``: MuJoCo addresses of coordinate k of ``robot.coordinate_names``
    (the toolkit's order); ``actuator_index[k]``: MuJoCo actuator of ``robot.actuator_names[k]``;
    ``foot_geoms``: geom ids of the foot spheres in ``FOOT_FRAMES`` order. ``limits``: torque limit of
    each actuator [N m].
    """

    robot: ErnieModel
    model: mujoco.MjModel
    options: SimOptions
    qpos_index: np.ndarray
    dof_index: np.ndarray
    actuator_index: np.ndarray
    foot_geoms: tuple[int, ...]
    foot_bodies: tuple[int, ...]
    floor_geom: int
    terrain_geom: int
    limits: np.ndarray
    data: mujoco.MjData = field(init=False, repr=False)

    def __post_init__(self):
        self.data = mujoco.MjData(self.model)

    # state in the toolkit's coordinates ------------------------------------------------------
    def set_state(self, q: np.ndarray, v: np.ndarray, data: mujoco.MjData | None = None) -> None:
        """Write q [m, rad] and v [m/s, rad/s] (toolkit order) into ``data`` and run forward kinematics."""
        d = self.data if data is None else data
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        d.qpos[self.qpos_index] = q
        d.qvel[self.dof_index] = v
        mujoco.mj_forward(self.model, d)

    def q(self, data: mujoco.MjData | None = None) -> np.ndarray:
        d = self.data if data is None else data
        return np.array(d.qpos[self.qpos_index])

    def v(self, data: mujoco.MjData | None = None) -> np.ndarray:
        d = self.data if data is None else data
        return np.array(d.qvel[self.dof_index])

    # dynamics in the toolkit's coordinates (for the tests against Pinocchio) --------------------
    def mass_matrix(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """M(q) [kg, kg m, kg m^2] at the state in ``data`` (after ``mj_forward``), toolkit order."""
        d = self.data if data is None else data
        M = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, d, M)
        return M[np.ix_(self.dof_index, self.dof_index)]

    def bias(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """C(q, v) v + G(q) [N, N m] (MuJoCo's qfrc_bias), toolkit order."""
        d = self.data if data is None else data
        return np.array(d.qfrc_bias[self.dof_index])

    def foot_positions(self, data: mujoco.MjData | None = None) -> np.ndarray:
        """World (x, z) of each foot point (the sphere centres), shape (2, 2) [m]."""
        d = self.data if data is None else data
        return np.array([d.xpos[b][[0, 2]] for b in self.foot_bodies])

    def set_terrain(self, edge: float, height: float) -> None:
        """Ground at z = 0 for x < ``edge`` [m] and at z = ``height`` [m] beyond it (a step up or down)."""
        r, (hx, _, hz) = self.options.foot_radius, TERRAIN_HALF_SIZE
        if height >= 0:  # the floor stays; a box rises beyond the edge
            self.model.geom_pos[self.floor_geom] = [0.0, 0.0, -r]
            self.model.geom_pos[self.terrain_geom] = [edge + hx, 0.0, -r + height - hz]
        else:  # the floor drops; a box keeps the ground before the edge
            self.model.geom_pos[self.floor_geom] = [0.0, 0.0, -r + height]
            self.model.geom_pos[self.terrain_geom] = [edge - hx, 0.0, -r - hz]

    @property
    def total_mass(self) -> float:
        """[kg]"""
        return float(self.model.body_mass.sum())


def build_mujoco(robot: ErnieModel | RobotDescription | str, options: SimOptions | None = None) -> MujocoRobot:
    """Compile the MuJoCo model of a robot (an :class:`ErnieModel`, a description or URDF text)."""
    options = options or SimOptions()
    if not isinstance(robot, ErnieModel):
        robot = build_model(robot)
    spec = mujoco.MjSpec.from_string(mujoco_urdf_text(robot.description.text))
    spec.option.timestep = options.timestep
    spec.option.impratio = options.impratio
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if options.cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{options.integrator.upper()}")
    spec.option.gravity = [0.0, 0.0, -9.81]  # GRAVITY of ernie_rws.model

    torso = spec.body("torso")
    for name, kind, axis in ROOT_JOINTS:
        torso.add_joint(name=name, type=kind, axis=axis, pos=[0.0, 0.0, 0.0], limited=mujoco.mjtLimited.mjLIMITED_FALSE)
    if options.torso_mass_error:
        torso.mass = torso.mass + options.torso_mass_error
        if torso.mass <= 0:
            raise ConfigError("SimOptions.torso_mass_error", options.torso_mass_error, f"a torso mass > 0 kg (nominal {torso.mass:.3g})")
    world = spec.worldbody
    world.add_geom(name=FLOOR, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0], pos=[0.0, 0.0, -options.foot_radius],
                   friction=[options.mu, 0.0, 0.0], condim=3, solref=list(options.solref), solimp=list(options.solimp), contype=1, conaffinity=1)
    # a box for the step-down / step-up study (``set_terrain``), parked far below the floor until used
    world.add_geom(name=TERRAIN, type=mujoco.mjtGeom.mjGEOM_BOX, size=list(TERRAIN_HALF_SIZE), pos=[0.0, 0.0, -100.0],
                   friction=[options.mu, 0.0, 0.0], condim=3, solref=list(options.solref), solimp=list(options.solimp), contype=1, conaffinity=1)
    for foot in FOOT_FRAMES:
        spec.body(foot).add_geom(name=f"{foot}_sphere", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[options.foot_radius, 0, 0],
                                 friction=[options.mu, 0.0, 0.0], condim=3, solref=list(options.solref), solimp=list(options.solimp), contype=2, conaffinity=1,
                                 mass=0.0, density=0.0)
    limits = []
    for name in robot.actuator_names:
        joint = WHEEL_JOINT if name == "wheel" else name
        limit = float(spec.joint(joint).actfrcrange[1]) if spec.joint(joint).actfrclimited == mujoco.mjtLimited.mjLIMITED_TRUE else None
        urdf_effort = _urdf_effort(robot.description.text, joint)
        limit = urdf_effort if limit is None else limit
        limits.append(limit)
        spec.add_actuator(name=f"{name}_motor", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE, ctrlrange=[-limit, limit], gear=[1, 0, 0, 0, 0, 0])
    model = spec.compile()

    jnames = [model.joint(j).name for j in range(model.njnt)]
    qpos_index, dof_index = [], []
    for name in robot.coordinate_names:
        joint = WHEEL_JOINT if name == "wheel" else name
        if joint not in jnames:
            raise ConfigError("MuJoCo joint", joint, f"one of {jnames}")
        j = model.joint(joint)
        qpos_index.append(int(j.qposadr[0]))
        dof_index.append(int(j.dofadr[0]))
    assert tuple(robot.coordinate_names[:3]) == BASE_COORDINATES
    actuator_index = [model.actuator(f"{name}_motor").id for name in robot.actuator_names]
    return MujocoRobot(
        robot=robot, model=model, options=options, qpos_index=np.array(qpos_index), dof_index=np.array(dof_index),
        actuator_index=np.array(actuator_index), foot_geoms=tuple(model.geom(f"{f}_sphere").id for f in FOOT_FRAMES),
        foot_bodies=tuple(model.body(f).id for f in FOOT_FRAMES), floor_geom=model.geom(FLOOR).id,
        terrain_geom=model.geom(TERRAIN).id, limits=np.array(limits),
    )


def _urdf_effort(text: str, joint: str) -> float:
    """The ``<limit effort>`` of a URDF joint [N m] (Table I's torque limit)."""
    root = etree.fromstring(text.encode(), parser=etree.XMLParser(resolve_entities=False, no_network=True))
    for j in root.findall("joint"):
        if j.get("name") == joint and j.find("limit") is not None and j.find("limit").get("effort") is not None:
            return float(j.find("limit").get("effort"))
    raise ConfigError(f"URDF joint '{joint}' <limit effort>", None, "a torque limit [N m] on every actuated joint")
