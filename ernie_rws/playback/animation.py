"""From a half step to a walk, and from a walk to a meshcat animation.

A gait file holds one half step: leg 1 (the left) in stance, waypoint N = waypoint 1 with the legs
swapped, x_h advanced by the step length d_s and the wheel angle advanced (it is cyclic). Step k of
a walk is that half step with the legs swapped on odd k, x_h shifted by k d_s and the wheel angle by
k times its turn per step, so that each step starts where the previous one ended.
"""

from __future__ import annotations

import math

import numpy as np
from meshcat.animation import Animation

from ..errors import PlaybackError
from ..result import GaitResult
from ..robot import WHEEL
from .scene import RobotKinematics

CYCLIC = ("x_h", WHEEL)  # coordinates that advance from step to step instead of repeating
FPS = 60  # [frames/s] of the animation clips (playback time)


def walk(result: GaitResult, steps: int, kin: RobotKinematics | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The half step repeated ``steps`` times: time (S,) [s] from 0 and q (S, nv), model order.

    S = steps (N - 1) + 1: the last waypoint of a step is the first of the next and is kept once.
    """
    if not (isinstance(steps, int) and steps >= 1):
        raise PlaybackError("steps", steps, "an integer number of half steps >= 1")
    kin = kin or RobotKinematics(result)
    q = kin.to_model_q(result.q)
    t = np.asarray(result.t, dtype=float) - float(result.t[0])
    names = kin.robot.coordinate_names
    P = kin.robot.swap_legs()
    advance = np.zeros(len(names))
    for name in CYCLIC:
        if name in names:
            i = names.index(name)
            advance[i] = q[-1, i] - q[0, i]
    times, qs = [t], [q]
    for k in range(1, steps):
        qk = (q @ P.T if k % 2 else q) + k * advance
        times.append(t[1:] + k * t[-1])
        qs.append(qk[1:])
    return np.concatenate(times), np.vstack(qs)


def resample(t: np.ndarray, q: np.ndarray, times: np.ndarray) -> np.ndarray:
    """q linearly interpolated at ``times`` (clamped to the ends), per coordinate."""
    return np.column_stack([np.interp(times, t, q[:, j]) for j in range(q.shape[1])])


def frame_times(duration: float, speed_factor: float, fps: float = FPS) -> np.ndarray:
    """Gait times [s] of the animation frames: frame i plays at i / fps and shows the gait at
    ``i * speed_factor / fps`` (speed_factor 1 is real time, 0.5 half speed)."""
    if not (isinstance(speed_factor, (int, float)) and math.isfinite(speed_factor) and speed_factor > 0):
        raise PlaybackError("speed_factor", speed_factor, "a finite playback speed > 0 (1 = real time)")
    n = math.ceil(duration / speed_factor * fps - 1e-9) + 1
    return np.minimum(np.arange(n) * speed_factor / fps, duration)


def add_walk(animation: Animation, vis, kin: RobotKinematics, result: GaitResult, steps: int, speed_factor: float) -> float:
    """Key frames of one gait's walk for the link frames under ``vis`` (a lane's ``robot`` path).

    Returns the walk's playback duration [s].
    """
    t, q = walk(result, steps, kin)
    gait_times = frame_times(float(t[-1]), speed_factor, animation.default_framerate)
    for i, qi in enumerate(resample(t, q, gait_times)):
        with animation.at_frame(vis, i) as frame:
            for link, M in kin.placements(qi).items():
                frame[link].set_transform(M)
    return float(t[-1]) / speed_factor
