"""Playback of a simulated walk beside its plan, through the toolkit's meshcat playback."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from ..playback import write_html
from ..playback.animation import resample, walk
from ..result import GaitResult
from .run import Walker, WalkLog

PLAYBACK_RATE = 100.0  # [frames/s] of the simulated trajectory handed to the playback


def _as_walk(gait: GaitResult, names: tuple[str, ...], t: np.ndarray, q: np.ndarray) -> GaitResult:
    """A GaitResult whose one "half step" is the whole walk (played with steps=1)."""
    n = len(t)
    return replace(gait, t=t, q=q, v=np.zeros_like(q), u=np.zeros((n, len(gait.actuator_names))),
                   lam=np.zeros((n, len(gait.contact_names))), coordinate_names=tuple(names))


def simulation_results(gait: GaitResult, walker: Walker, log: WalkLog) -> list[GaitResult]:
    """[the simulated walk, the plan repeated over as many half steps], both as one-step results."""
    names = walker.robot.coordinate_names
    t = np.asarray(log.t) - log.t[0]
    times = np.arange(0.0, t[-1], 1.0 / PLAYBACK_RATE)
    sim = _as_walk(gait, names, times, resample(t, np.asarray(log.q), times))
    steps = max(1, len(log.half_steps))
    tp, qp = walk(gait, steps)
    plan = _as_walk(gait, names, tp, qp)
    return [sim, plan]


def write_simulation_html(gait: GaitResult, walker: Walker, log: WalkLog, path: str | Path) -> Path:
    """An offline HTML page: the MuJoCo walk in the front lane, the planned gait in the lane behind."""
    results = simulation_results(gait, walker, log)
    return write_html(results, path, steps=1, labels=["simulated (MuJoCo)", "plan"])
