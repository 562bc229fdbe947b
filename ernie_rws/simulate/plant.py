"""The robot in MuJoCo, built from the same URDF text as the optimiser's Pinocchio model.

:func:`build_mujoco` takes a :class:`~ernie_rws.robot.RobotDescription` (the one source of the
robot) and adds only what MuJoCo needs and the URDF does not say:

- ``<mujoco><compiler fusestatic="false"/></mujoco>`` in the URDF text: MuJoCo's URDF import fuses
  jointless bodies by default (the torso into the world, the massless foot links into the shanks);
- a planar root on the torso, added with :class:`mujoco.MjSpec`: slide x, slide z, hinge y, in that
  order, at the hip (the torso frame's origin) - Pinocchio's PX, PZ, RY composite;
- a small sphere at each foot frame (the point feet), the only collision geoms, against a floor
  plane lowered by the sphere's radius so that a resting foot point is at z = 0 as in the plan;
- the ground as mocap bodies (the floor plane and ``GROUND_TILES`` boxes), moved through
  ``MjData.mocap_pos`` (:meth:`MujocoRobot.set_ground_ahead`). Not world geoms moved through
  ``model.geom_pos``: MuJoCo's midphase tests the world body's bounding volume as compiled, so a
  world box compiled far below and then raised is not collided with until the foot has sunk to
  the floor (a 5 cm ball rests at 0.0506 m on a box raised to 0.03 m). A mocap body's bounding box is
  in its own frame and follows it (``tests/test_simulate_terrain.py``);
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
from ..model import BASE_COORDINATES, GRAVITY, ErnieModel, build_model
from ..robot import FOOT_FRAMES, WHEEL_JOINT, RobotDescription

ROOT_JOINTS = (("x_h", mujoco.mjtJoint.mjJNT_SLIDE, (1.0, 0.0, 0.0)),
               ("z_h", mujoco.mjtJoint.mjJNT_SLIDE, (0.0, 0.0, 1.0)),
               ("pitch", mujoco.mjtJoint.mjJNT_HINGE, (0.0, 1.0, 0.0)))
FLOOR, TILE = "floor", "ground_tile"
GROUND_TILES = 2  # boxes in the ring: the one under the stance foot, and the next foothold's
TILE_HALF_SIZE = (25.0, 1.0, 0.5)  # [m] half sizes of a ground tile (50 m long: longer than any walk)
PARKED = -100.0  # [m] z of an unused tile (and of the floor plane under a tiled ground)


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
    com_offset [m]: every link's centre of mass moved by this distance along its link axis (away from
        its proximal joint for > 0), in the plant only (robustness study).
    tolerance [-]: MuJoCo's solver tolerance (its default 1e-8; the Floquet analysis uses 1e-12 so
        that the stride map is resolved below its Newton tolerance).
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
    com_offset: float = 0.0
    tolerance: float = 1e-8


    def __post_init__(self):
        for name in ("timestep", "foot_radius", "mu", "impratio", "tolerance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ConfigError(f"SimOptions.{name}", value, "a finite number > 0")
        if self.cone not in ("elliptic", "pyramidal"):
            raise ConfigError("SimOptions.cone", self.cone, "'elliptic' or 'pyramidal'")
        if not (isinstance(self.com_offset, (int, float)) and abs(self.com_offset) <= 0.05):
            raise ConfigError("SimOptions.com_offset", self.com_offset, "a distance in [-0.05, 0.05] m")
        if not (isinstance(self.torso_mass_error, (int, float)) and np.isfinite(self.torso_mass_error)):
            raise ConfigError("SimOptions.torso_mass_error", self.torso_mass_error, "a finite mass [kg]")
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
    ground: Ground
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

    def reset_ground(self, data: mujoco.MjData | None = None) -> None:
        """Flat ground at z = 0 (see :class:`Ground`)."""
        self.ground.reset(self.data if data is None else data)

    def ground_at(self, x: float, data: mujoco.MjData | None = None) -> float:
        """Height [m] at which a foot point rests on the ground at world x [m] (see :class:`Ground`)."""
        return self.ground.height_at(x, self.data if data is None else data)

    def set_ground_ahead(self, edge: float, height: float, data: mujoco.MjData | None = None) -> None:
        """The ground beyond ``edge`` [m] at z = ``height`` [m] (see :class:`Ground`)."""
        self.ground.set_ahead(edge, height, self.data if data is None else data)

    @property
    def total_mass(self) -> float:
        """[kg] (the robot's bodies; the ground's mocap bodies are massless)"""
        return float(self.model.body_mass[self.model.body_mocapid < 0].sum())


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
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.option.tolerance = options.tolerance

    torso = spec.body("torso")
    for name, kind, axis in ROOT_JOINTS:
        torso.add_joint(name=name, type=kind, axis=axis, pos=[0.0, 0.0, 0.0], limited=mujoco.mjtLimited.mjLIMITED_FALSE)
    if options.torso_mass_error:
        torso.mass = torso.mass + options.torso_mass_error
        if torso.mass <= 0:
            raise ConfigError("SimOptions.torso_mass_error", options.torso_mass_error, f"a torso mass > 0 kg (nominal {torso.mass:.3g})")
    if options.com_offset:
        _offset_link_coms(spec, options.com_offset)
    add_ground(spec, options)
    for foot in FOOT_FRAMES:
        spec.body(foot).add_geom(name=f"{foot}_sphere", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[options.foot_radius, 0, 0],
                                 friction=[options.mu, 0.0, 0.0], condim=3, solref=list(options.solref), solimp=list(options.solimp), contype=2, conaffinity=1,
                                 mass=0.0, density=0.0)
    limits = []
    for name, actuator in zip(robot.actuator_names, robot.description.actuators):
        joint = WHEEL_JOINT if name == "wheel" else name
        spec.joint(joint).armature = actuator.reflected_inertia  # the rotor's J N_r^2, as the optimiser's model has it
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
        foot_bodies=tuple(model.body(f).id for f in FOOT_FRAMES), ground=Ground.of(model, options.foot_radius),
        limits=np.array(limits),
    )


def add_ground(spec: mujoco.MjSpec, options: SimOptions) -> None:
    """The ground's mocap bodies in ``spec``: the floor plane (lowered by the foot radius) and ``GROUND_TILES``
    parked boxes. They collide with the feet only (contype 1, conaffinity 0: never ground with ground)."""
    world = spec.worldbody
    contact = dict(friction=[options.mu, 0.0, 0.0], condim=3, solref=list(options.solref), solimp=list(options.solimp))
    floor = world.add_body(name=FLOOR, mocap=True, pos=[0.0, 0.0, -options.foot_radius])
    floor.add_geom(name=FLOOR, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0], contype=1, conaffinity=0, **contact)
    for k in range(GROUND_TILES):
        tile = world.add_body(name=f"{TILE}_{k}", mocap=True, pos=[0.0, 0.0, PARKED])
        tile.add_geom(name=f"{TILE}_{k}", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(TILE_HALF_SIZE), contype=1, conaffinity=0,
                      mass=0.0, density=0.0, **contact)


@dataclass(eq=False)
class Ground:
    """The ground of a compiled model with :func:`add_ground`, laid through ``MjData.mocap_pos``: flat
    (``reset``), or changed beyond an edge (``set_ahead``). ``radius`` [m]: the foot spheres' (a foot point
    rests this far above the surface). Which tile is under the current ground is kept here, per data."""

    floor_mocap: int
    tile_mocaps: tuple[int, ...]
    radius: float
    geoms: tuple[int, ...]
    current: dict = field(default_factory=dict)

    @classmethod
    def of(cls, model: mujoco.MjModel, radius: float) -> Ground:
        tiles = [model.body(f"{TILE}_{k}").id for k in range(GROUND_TILES)]
        return cls(int(model.body_mocapid[model.body(FLOOR).id]), tuple(int(model.body_mocapid[b]) for b in tiles), float(radius),
                   (model.geom(FLOOR).id,) + tuple(model.geom(f"{TILE}_{k}").id for k in range(GROUND_TILES)))

    def reset(self, d: mujoco.MjData) -> None:
        """Flat ground at z = 0 (the floor plane; every tile parked)."""
        d.mocap_pos[self.floor_mocap] = [0.0, 0.0, -self.radius]
        for m in self.tile_mocaps:
            d.mocap_pos[m] = [0.0, 0.0, PARKED]
        self.current[id(d)] = None

    def height_at(self, x: float, d: mujoco.MjData) -> float:
        """Height [m] at which a foot point (the sphere's centre) rests on the ground at world x [m]."""
        hx, _, hz = TILE_HALF_SIZE
        top = float(d.mocap_pos[self.floor_mocap][2])
        if self.current.get(id(d)) is None:  # flat: the plane alone
            return top + self.radius
        for m in self.tile_mocaps:
            cx, _, cz = d.mocap_pos[m]
            if abs(x - cx) <= hx:
                top = max(top, float(cz) + hz)
        return top + self.radius

    def set_ahead(self, edge: float, height: float, d: mujoco.MjData) -> None:
        """The ground beyond ``edge`` [m] at z = ``height`` [m]; the ground before it up to ``edge`` unchanged.

        The tile under the current ground ends at ``edge`` (it keeps covering 50 m behind it), the
        other tile of the ring starts there. Ground behind the previous edge is not kept: it lies
        behind both feet when this is called (at mid-stance, for the next foothold).
        """
        if not (isinstance(height, (int, float)) and abs(height) < 1.0):
            raise ConfigError("ground height", height, "a height in (-1, 1) m")
        r, (hx, _, hz) = self.radius, TILE_HALF_SIZE
        here = self.current.get(id(d))
        if here is None:  # flat floor so far: a tile takes over the ground before the edge, the plane is parked
            here = 0
            d.mocap_pos[self.tile_mocaps[here]] = [edge - hx, 0.0, -r - hz]
            d.mocap_pos[self.floor_mocap] = [0.0, 0.0, PARKED]
        else:
            d.mocap_pos[self.tile_mocaps[here]] = [edge - hx, 0.0, float(d.mocap_pos[self.tile_mocaps[here]][2])]
        nxt = (here + 1) % len(self.tile_mocaps)
        d.mocap_pos[self.tile_mocaps[nxt]] = [edge + hx, 0.0, -r + height - hz]
        self.current[id(d)] = nxt


def _offset_link_coms(spec: mujoco.MjSpec, offset: float) -> None:
    """Move each limb link's centre of mass by ``offset`` [m] along the link, away from its proximal joint,
    and the torso's up (model error of the robustness study; inertias about the centre of mass unchanged)."""
    for body in spec.bodies:
        if body.name in ("world",) or body.mass <= 0.0:
            continue
        name = body.name
        if "thigh" in name or "shank" in name:
            body.ipos = [body.ipos[0], body.ipos[1], body.ipos[2] - offset]  # the links hang along -z of their frames
        elif name == "torso":
            body.ipos = [body.ipos[0], body.ipos[1], body.ipos[2] + offset]


def _urdf_effort(text: str, joint: str) -> float:
    """The ``<limit effort>`` of a URDF joint [N m] (Table I's torque limit)."""
    root = etree.fromstring(text.encode(), parser=etree.XMLParser(resolve_entities=False, no_network=True))
    for j in root.findall("joint"):
        if j.get("name") == joint and j.find("limit") is not None and j.find("limit").get("effort") is not None:
            return float(j.find("limit").get("effort"))
    raise ConfigError(f"URDF joint '{joint}' <limit effort>", None, "a torque limit [N m] on every actuated joint")
