"""The meshcat scene of one or more gaits: the ground, each robot's URDF visuals, labels, the camera.

Geometry comes from the visual elements of each result's own URDF (parsed with yourdfpy: boxes,
cylinders, spheres and their colours); link placements from Pinocchio's forward kinematics
(``oMf`` of each link's body frame). Meshes are refused: the ERNIE descriptions have none.

Scene paths, under meshcat's root ``/meshcat`` (itself shifted so that the camera's target is at
the origin, see :func:`set_camera`)::

    ground                          the walking surface, top face at z = 0
    gaits/<k>                       lane k, translated sideways by ``-k * spacing`` (y)
    gaits/<k>/label                 the lane's text label
    gaits/<k>/robot/<link>          a link frame (the animation moves these)
    gaits/<k>/robot/<link>/<visual> a visual, fixed in its link frame (the URDF's visual origin)
"""

from __future__ import annotations

from dataclasses import dataclass

import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from ..errors import PlaybackError
from ..model import ErnieModel, build_model
from ..result import GaitResult

LANE_SPACING = 0.6  # [m] sideways distance between gaits shown together
GROUND_THICKNESS = 0.02  # [m]
GROUND_COLOR = 0x9A9A9A
STRIPE_COLOR = 0x5A5A5A
STRIPE_SPACING = 0.25  # [m]
LABEL_SIZE = 0.9  # [m] side of the square label plane
LABEL_HEIGHT = 0.35  # [m] of the label's centre above the ground
_Y_UP = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # meshcat cylinders: axis y -> URDF z


@dataclass(frozen=True)
class Visual:
    """One URDF visual: its link, geometry, material and origin in the link frame (4x4)."""

    link: str
    name: str
    geometry: mg.Geometry
    material: mg.Material
    origin: np.ndarray


class TextTexture(mg.Texture):
    """meshcat's ``_text`` texture: ``text`` drawn on a 256 px canvas, shrunk to fit its width."""

    def __init__(self, text: str, font_size: int = 36, font_face: str = "sans-serif"):
        super().__init__()
        self.text, self.font_size, self.font_face = text, font_size, font_face

    def lower(self, object_data):
        return {"uuid": self.uuid, "type": "_text", "text": self.text, "font_size": self.font_size, "font_face": self.font_face}


class Plane(mg.Geometry):
    """three.js PlaneGeometry: ``width`` along x, ``height`` along y, normal +z [m]."""

    def __init__(self, width: float, height: float):
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data):
        return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width, "height": self.height,
                "widthSegments": 1, "heightSegments": 1}


def _hex(rgba) -> tuple[int, float]:
    r, g, b, a = (float(c) for c in rgba)
    return (round(255 * r) << 16) | (round(255 * g) << 8) | round(255 * b), a


def robot_visuals(model: ErnieModel) -> list[Visual]:
    """The visual elements of a model's URDF, with colours resolved from the named materials."""
    robot = model.description.urdf.robot
    colours = {m.name: m.color.rgba for m in robot.materials if m.color is not None}
    visuals = []
    for link in robot.links:
        for k, vis in enumerate(link.visuals):
            name = vis.name or f"visual_{k}"
            g = vis.geometry
            origin = np.eye(4) if vis.origin is None else np.asarray(vis.origin, dtype=float)
            if g.box is not None:
                geometry = mg.Box([float(s) for s in g.box.size])
            elif g.sphere is not None:
                geometry = mg.Sphere(float(g.sphere.radius))
            elif g.cylinder is not None:
                geometry = mg.Cylinder(float(g.cylinder.length), float(g.cylinder.radius))
                origin = origin @ _Y_UP
            else:
                raise PlaybackError(f"link '{link.name}' visual '{name}' geometry", "mesh or empty", "box, cylinder or sphere")
            rgba = (0.7, 0.7, 0.7, 1.0)
            if vis.material is not None:
                if vis.material.color is not None:
                    rgba = vis.material.color.rgba
                elif vis.material.name in colours:
                    rgba = colours[vis.material.name]
            color, opacity = _hex(rgba)
            visuals.append(Visual(link.name, name, geometry, mg.MeshLambertMaterial(color=color, opacity=opacity), origin))
    return visuals


class RobotKinematics:
    """Link placements of one gait's robot: Pinocchio forward kinematics of its own URDF."""

    def __init__(self, result: GaitResult):
        self.robot = build_model(result.urdf)
        names = self.robot.coordinate_names
        if set(names) != set(result.coordinate_names):
            raise PlaybackError("gait coordinate_names", list(result.coordinate_names), f"the URDF's coordinates {list(names)}")
        self.order = [result.coordinate_names.index(n) for n in names]  # gait column of each model coordinate
        self.visuals = robot_visuals(self.robot)
        self.links = sorted({v.link for v in self.visuals}, key=[v.link for v in self.visuals].index)
        model = self.robot.model
        self.frame_ids = {}
        for link in self.links:
            fid = model.getFrameId(link)
            if fid >= model.nframes:
                raise PlaybackError("visual link", link, f"a body frame of the model {[f.name for f in model.frames]}")
            self.frame_ids[link] = fid
        self._data = model.createData()

    def to_model_q(self, q: np.ndarray) -> np.ndarray:
        """Gait columns (``result.coordinate_names`` order) to the model's coordinate order."""
        return np.asarray(q, dtype=float)[..., self.order]

    def placements(self, q_model: np.ndarray) -> dict[str, np.ndarray]:
        """World placement (4x4) of each link with visuals at minimal coordinates ``q_model``."""
        pin.framesForwardKinematics(self.robot.model, self._data, self.robot.to_pinocchio_q(q_model))
        return {link: self._data.oMf[fid].homogeneous.copy() for link, fid in self.frame_ids.items()}


def translation(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def default_label(result: GaitResult) -> str:
    """``wheel 10 kg, hybrid, c_et 0.079``: the robot, its added mass, the transcription the gait comes from
    (``hybrid`` or ``contact-implicit``: two gaits of one robot side by side are told apart) and its c_et."""
    cfg = result.config
    name = cfg.robot if cfg.robot == "base" else f"{cfg.robot} {cfg.extra_mass:g} kg"
    return f"{name}, {cfg.transcription}, c_et {result.cost_of_transport:.3f}"


def draw_ground(vis, x_range: tuple[float, float], y_range: tuple[float, float]) -> None:
    """A thin box whose top face is the ground z = 0, covering ``x_range`` x ``y_range`` [m], with a
    stripe across it every ``STRIPE_SPACING`` so that forward motion is seen; meshcat's own grid
    and axes are hidden."""
    (x0, x1), (y0, y1) = x_range, y_range
    vis["ground"].set_object(mg.Box([x1 - x0, y1 - y0, GROUND_THICKNESS]), mg.MeshLambertMaterial(color=GROUND_COLOR))
    vis["ground"].set_transform(translation((x0 + x1) / 2, (y0 + y1) / 2, -GROUND_THICKNESS / 2 - 1e-3))
    stripe = mg.Box([0.01, y1 - y0, 1e-3])
    for k, x in enumerate(np.arange(np.ceil(x0 / STRIPE_SPACING), np.floor(x1 / STRIPE_SPACING) + 1) * STRIPE_SPACING):
        vis["ground"]["stripes"][str(k)].set_object(stripe, mg.MeshLambertMaterial(color=STRIPE_COLOR))
        vis["ground"]["stripes"][str(k)].set_transform(translation(x - (x0 + x1) / 2, 0.0, GROUND_THICKNESS / 2 + 5e-4))
    for name in ("/Grid", "/Axes"):
        vis[name].set_property("visible", False)


def draw_robot(vis, kin: RobotKinematics) -> None:
    """Every visual of the robot under ``vis`` (a lane's ``robot`` path), fixed in its link frame."""
    for v in kin.visuals:
        node = vis[v.link][v.name]
        node.set_object(v.geometry, v.material)
        node.set_transform(v.origin)


def draw_label(vis, text: str, x: float, z: float = LABEL_HEIGHT) -> None:
    """A text plane centred at (``x``, 0, ``z``), facing the camera (normal +y, text along -x)."""
    material = mg.MeshBasicMaterial(map=TextTexture(text), transparent=True, side=2)
    vis["label"].set_object(Plane(LABEL_SIZE, LABEL_SIZE), material)
    facing = np.array([[-1.0, 0, 0, x], [0, 0, 1, 0], [0, 1, 0, z], [0, 0, 0, 1]])  # plane x -> -x, normal z -> +y
    vis["label"].set_transform(facing)


def set_camera(vis, target: np.ndarray, offset: np.ndarray) -> None:
    """Look at ``target`` from ``target + offset`` (world, z up) [m].

    meshcat's orbit controls always look at the scene origin, so the content under ``vis`` is
    shifted by -target instead of moving the camera's target.
    """
    vis.set_transform(translation(*(-np.asarray(target, dtype=float))))
    # the camera's own frame is three.js's (y up): world (x, y, z) is (x, z, -y) there
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])
