"""Gait playback in the browser with meshcat: live (a server on 127.0.0.1) or one offline HTML file.

- :func:`play_gaits`: start a loopback meshcat server, draw and animate gaits, return (vis, url).
- :func:`write_html` / :func:`gait_html`: the same scene as one self-contained HTML page.
- :func:`show_gaits`: that page as a notebook display.
- :func:`draw_gaits`: draw into any ``meshcat.Visualizer``.
"""

from ..errors import PlaybackError
from .animation import FPS, frame_times, walk
from .html import RecordingWindow, gait_html, recording_visualizer, show_gaits, write_html
from .player import SceneInfo, draw_gaits, play_gaits
from .scene import LANE_SPACING, RobotKinematics, robot_visuals
from .server import MeshcatServer, start_server

__all__ = [
    "FPS", "LANE_SPACING", "MeshcatServer", "PlaybackError", "RecordingWindow", "RobotKinematics", "SceneInfo", "draw_gaits",
    "frame_times", "gait_html", "play_gaits", "recording_visualizer", "robot_visuals", "show_gaits", "start_server", "walk",
    "write_html",
]
