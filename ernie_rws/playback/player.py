"""Gaits drawn into a meshcat visualizer and animated, side by side; the live player.

:func:`draw_gaits` works on any ``meshcat.Visualizer``: one connected to a live server
(:func:`play_gaits`) or one recording into a self-contained HTML file (:mod:`.html`).
"""

from __future__ import annotations

import math
import webbrowser
from collections.abc import Sequence
from dataclasses import dataclass

import meshcat
import numpy as np
from meshcat.animation import Animation
from meshcat.visualizer import ViewerWindow

from ..errors import PlaybackError
from ..result import GaitResult
from .animation import FPS, add_walk, walk
from .scene import LANE_SPACING, RobotKinematics, default_label, draw_ground, draw_label, draw_robot, set_camera
from .server import MeshcatServer, start_server


class ServerWindow(ViewerWindow):
    """meshcat's connection to a :class:`MeshcatServer` (which already told its URLs).

    Unlike ``ViewerWindow(zmq_url)`` it opens one ZeroMQ socket, not two, and :meth:`close` closes
    it and stops the server.
    """

    def __init__(self, server: MeshcatServer):
        self.server = server
        self.server_proc, self.zmq_url, self.web_url = server.process, server.zmq_url, server.web_url
        self.connect_zmq()

    def close(self) -> None:
        self.zmq_socket.close(linger=0)
        self.server.close()


@dataclass(frozen=True)
class SceneInfo:
    """What :func:`draw_gaits` drew: lane offsets y [m], labels, walk extent in x [m] and the
    animation's playback duration [s] (the longest walk)."""

    lanes: tuple[float, ...]
    labels: tuple[str, ...]
    x_range: tuple[float, float]
    duration: float


def _as_results(results) -> list[GaitResult]:
    results = [results] if isinstance(results, GaitResult) else list(results)
    if not results:
        raise PlaybackError("results", results, "one or more GaitResult")
    for k, r in enumerate(results):
        if not isinstance(r, GaitResult):
            raise PlaybackError(f"results[{k}]", type(r).__name__, "a GaitResult (load a gait file with load_gait)")
    return results


def draw_gaits(vis: meshcat.Visualizer, results: GaitResult | Sequence[GaitResult], *, steps: int = 4, speed_factor: float = 1.0,
               labels: Sequence[str] | None = None, spacing: float = LANE_SPACING, show_robots: bool = True,
               repetitions: int = 1, fps: float = FPS) -> SceneInfo:
    """Draw the ground and each gait's robot walking ``steps`` half steps, and start the animation.

    Gait k walks in lane y = -k * spacing [m], labelled ``labels[k]`` (default: robot, added mass
    and c_et). speed_factor: playback speed, 1 = real time. ``show_robots=False`` draws only the
    ground (with the same extent and camera), the reference of an empty scene.
    """
    results = _as_results(results)
    labels = [default_label(r) for r in results] if labels is None else list(labels)
    if len(labels) != len(results):
        raise PlaybackError("labels", labels, f"one label per gait ({len(results)})")
    if not (isinstance(repetitions, int) and repetitions >= 1):
        raise PlaybackError("repetitions", repetitions, "an integer >= 1")
    kins = [RobotKinematics(r) for r in results]
    x_ends = []
    for r, kin in zip(results, kins):
        _, q = walk(r, steps, kin)
        x = q[:, kin.robot.coordinate_names.index("x_h")]
        x_ends.append((float(x.min()), float(x.max())))
    x0, x1 = min(a for a, _ in x_ends), max(b for _, b in x_ends)
    lanes = tuple(-k * spacing for k in range(len(results)))  # lane 0 nearest the camera
    draw_ground(vis, (x0 - 1.25, x1 + 1.0), (lanes[-1] - 0.5, 0.5))

    animation = Animation(default_framerate=fps)
    duration = 0.0
    for k, (r, kin, label) in enumerate(zip(results, kins, labels)):
        lane = vis["gaits"][str(k)]
        lane.set_transform(np.array([[1.0, 0, 0, 0], [0, 1, 0, lanes[k]], [0, 0, 1, 0], [0, 0, 0, 1]]))
        if not show_robots:
            continue
        draw_label(lane, label, x_ends[k][0] - 0.75)
        robot = lane["robot"]
        draw_robot(robot, kin)
        for link, M in kin.placements(kin.to_model_q(r.q[0])).items():
            robot[link].set_transform(M)
        duration = max(duration, add_walk(animation, robot, kin, r, steps, speed_factor))
    if show_robots:
        vis.set_animation(animation, play=True, repetitions=repetitions)

    # camera: beside the walk on the robots' left (the wheel's side), a little above; meshcat's
    # 75 deg vertical field of view sees about 2 m across per metre of distance
    span = max(x1 - x0, 0.0)
    distance = max(1.6, 0.75 * span + 1.0) + 0.5 * abs(lanes[-1])
    target = np.array([(x0 + x1) / 2, lanes[-1] / 2, 0.4])
    direction = np.array([0.0, 1.0, 0.45]) / math.sqrt(1 + 0.45**2)
    set_camera(vis, target, distance * direction)
    return SceneInfo(lanes=lanes, labels=tuple(labels), x_range=(x0, x1), duration=duration)


def play_gaits(results: GaitResult | Sequence[GaitResult], steps: int = 4, speed_factor: float = 1.0,
               labels: Sequence[str] | None = None, open: bool = False, server: MeshcatServer | None = None,
               repetitions: int = 1) -> tuple[meshcat.Visualizer, str]:
    """Play gaits live: a meshcat server on 127.0.0.1 (started unless ``server`` is given), the
    gaits drawn and animated in it; prints and returns the URL to open.

    The server lives until ``vis.close()`` (which also stops it) or the end of the Python
    process. In a notebook, ``vis.jupyter_cell()`` shows the live viewer, or
    :func:`ernie_rws.playback.show_gaits` a self-contained one.
    """
    results = _as_results(results)
    vis = meshcat.Visualizer(window=ServerWindow(server or start_server()))
    draw_gaits(vis, results, steps=steps, speed_factor=speed_factor, labels=labels, repetitions=repetitions)
    url = vis.url()
    print(f"meshcat: {url}", flush=True)
    if open:
        webbrowser.open(url, new=2)
    return vis, url
